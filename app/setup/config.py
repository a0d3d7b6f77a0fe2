"""The run configuration: typed, frozen, validated once, with units beside every number.

Sources, later ones win: the defaults, a YAML file (`--config`), then `--set
section.key=value` overrides. Every error names the file, line, column and field:
`FILE:LINE:COLUMN: ga.population: must be >= 2 (got 1)`.

Defaults and rules have one home, the domain objects (VehicleParams, physics.sensors,
agents.network, GAParams, EpisodeParams): the sections read their defaults, and this module
parses each value into its kind (number, whole number, boolean, choice, list), then builds
the domain objects (the builders below, which app/training/train.py uses too) and locates their
ParamError. Only fields no domain object checks carry bounds here (track, episode, run), and
vehicle.speed, which a run needs > 0 where VehicleParams allows a parked car.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from symnav.agents.cmaes import CMAESParams
from symnav.agents.episode import EpisodeParams
from symnav.agents.ga import MAX_POPULATION, GAParams
from symnav.agents.network import NetworkSpec
from symnav.agents.optimizer import Optimizer, make_optimizer
from symnav.agents.success import SuccessRule
from symnav.app.setup.sections import MAX_LIST, SECTIONS, Config
from symnav.physics.sensors import (
    BEARING_BEFORE,
    SensorSpec,
)
from symnav.physics.vehicle import VehicleParams
from symnav.tracks.infra.located_yaml import FieldPath, LocatedDocument, SourceError, parse, shown
from symnav.tracks.infra.source_file import read_text
from symnav.tracks.infra.suggest import did_you_mean
from symnav.tracks.infra.typed_reader import TypedReader
from symnav.tracks.model import DEFAULT_LANE_WIDTH, ParamError


class ConfigError(SourceError):
    """An invalid configuration value, located in its file or on the command line."""


MAX_CONFIG_BYTES = 1_000_000  # bound of a config file


def _check(r: TypedReader, path: FieldPath, value: Any, meta: dict) -> Any:
    """`value` (at `path`) coerced to its field's kind and checked against its rules."""
    kind = meta["kind"]
    if value is None and meta.get("optional"):
        return None
    bounds = {"minimum": meta.get("min"), "maximum": meta.get("max")}
    if kind == "float":
        return r.number(path, value, above=meta.get("above"), **bounds)
    if kind == "int":
        return r.whole(path, value, **bounds)
    if kind == "bool":
        return r.boolean(path, value)
    if kind == "str":
        return r.string(path, value)
    if kind == "choice":
        return r.choice(path, value, meta["choices"])
    if kind == "str_list":
        return r.strings(path, value, max_items=MAX_LIST)
    if kind == "int_list":
        items = r.sequence(path, value, "whole numbers", max_items=MAX_LIST)
        return tuple(r.whole((*path, i), v, minimum=meta.get("min")) for i, v in enumerate(items))
    raise AssertionError(f"unknown field kind {kind}")


def _field_meta(section: str, key: str) -> dict | None:
    for f in dataclasses.fields(SECTIONS[section]):
        if f.name == key:
            return dict(f.metadata)
    return None


def _apply(values: dict[str, dict[str, Any]], r: TypedReader, section: Any, key: Any, value: Any):
    """values[section][key] = `value` checked, or the error of an unknown section or key."""
    if section not in SECTIONS:
        hint = did_you_mean(section, SECTIONS) if isinstance(section, str) else ""
        raise r.key_fail((section,), f"unknown section (allowed: {', '.join(SECTIONS)}){hint}")
    meta = _field_meta(section, key)
    if meta is None:
        names = [f.name for f in dataclasses.fields(SECTIONS[section])]
        hint = did_you_mean(key, names) if isinstance(key, str) else ""
        raise r.key_fail((section, key), f"unknown key (allowed: {', '.join(names)}){hint}")
    values.setdefault(section, {})[key] = _check(r, (section, key), value, meta)


def _apply_document(values: dict, doc: LocatedDocument) -> None:
    if doc.value is None:
        return
    r = TypedReader.of(doc, ConfigError)
    if not isinstance(doc.value, dict):
        raise r.fail((), f"expected a mapping of sections (got {shown(doc.value)})")
    for section, body in doc.value.items():
        if section not in SECTIONS:
            _apply(values, r, section, None, None)  # (raises: an unknown section)
        for key, value in r.mapping((section,), body, closed=False).items():
            _apply(values, r, section, key, value)


@dataclass(frozen=True)
class Override:
    """One typed change of a config: `section.key` becomes `value` (plain YAML values: a
    number, a string, a list...), checked as a config file's value is. `source` is what an
    error names: `--set ga.population=5`, or the flag that stands for the key (`--track`)."""

    section: str
    key: str
    value: Any
    source: str

    def reader(self) -> TypedReader:
        return TypedReader(lambda path, message: ConfigError(self.source, 0, 0, path, message))


def set_source(item: str) -> str:
    """`--set ITEM` as an error names it, cut to 80 characters."""
    text_ = f"--set {item}"
    return text_ if len(text_) <= 80 else text_[:77] + "..."


def parse_override(text_: str) -> Override:
    """`ga.population=50` -> Override('ga', 'population', 50, '--set ga.population=50'); the
    value is read as YAML."""
    source = set_source(text_)
    name, sep, raw = text_.partition("=")
    section, dot, key = name.strip().partition(".")
    if not sep or not dot or not section or not key:
        raise ConfigError(source, 0, 0, (), "expected SECTION.KEY=VALUE")
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(source, 0, 0, (section, key), f"longer than {MAX_CONFIG_BYTES} bytes")
    try:
        value = parse(raw, source, error=ConfigError).value if raw.strip() else None
    except ConfigError as exc:
        message = f"cannot read the value: {exc.message}"
        raise ConfigError(source, 0, 0, (section, key), message) from None
    return Override(section, key, value, source)


def as_override(item: str | Override) -> Override:
    """`item` typed: an `Override` as it is, a `section.key=value` text parsed."""
    if isinstance(item, Override):
        return item
    if not isinstance(item, str):
        raise TypeError(f"overrides must be 'section.key=value' strings (got {item!r})")
    return parse_override(item)


def check_item(item: str) -> None:
    """ConfigError for a `--set` item whose key is unknown or whose value is not of its
    field's kind; the rules between fields (checked when a whole config is built) are not."""
    change = parse_override(item)
    _apply({}, change.reader(), change.section, change.key, change.value)


REPLAY_KEYS = (
    "sensor.model",
    "sensor.fov_deg",
    "sensor.max_range",
    "sensor.noise_std",
    "sensor.noise_form",
    "sensor.noise_mean",
    "sensor.backend",
    "episode.max_ticks",
    "episode.tick_cap_factor",
    "episode.stall_ticks",
    "episode.progress",
    "track.progress_cell",
)
"""What `--set` may change when a saved controller is replayed (evaluate, record, plot, view):
the sensor and the episode's rules, not what the chromosome's layout depends on."""


def parse_replay_overrides(overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """`--set` items of REPLAY_KEYS, each read and checked as in a config: {"section.key":
    value}; a later item wins. ConfigError for any other key or a bad value."""
    values: dict[str, dict[str, Any]] = {}
    result: dict[str, Any] = {}
    for item in overrides:
        change = parse_override(item)
        name = f"{change.section}.{change.key}"
        if name not in REPLAY_KEYS:
            raise change.reader().fail(
                (change.section, change.key),
                f"cannot change when replaying a saved controller (only {', '.join(REPLAY_KEYS)})",
            )
        _apply(values, change.reader(), change.section, change.key, change.value)
        result[name] = values[change.section][change.key]
    return result


def vehicle_params(config: Config) -> VehicleParams:
    """The car a config describes."""
    return VehicleParams(**dataclasses.asdict(config.vehicle))


def sensor_spec(config: Config, lane_width: float) -> SensorSpec:
    """The rangefinder a config describes, on a track of `lane_width` [px]."""
    s = config.sensor
    return SensorSpec.from_model(
        s.model,
        lane_width,
        beams=s.beams,
        fov_deg=s.fov_deg,
        max_range=s.max_range,
        noise_std=s.noise_std,
        goal_bearing=s.goal_bearing,
        noise_form=s.noise_form,
        noise_mean=s.noise_mean,
        bearing=s.bearing,
        bearing_gain=s.bearing_gain,
    )


def network_spec(config: Config) -> NetworkSpec:
    """The network a config describes: one input a beam (and the goal bearing, an odd input,
    when on), two steering outputs."""
    net, bearing = config.network, int(config.sensor.goal_bearing)
    return NetworkSpec(
        (config.sensor.beams + bearing, *net.hidden, 2), net.kind, net.bias, odd_inputs=bearing
    )


def ga_params(config: Config) -> GAParams:
    """The GA hyperparameters a config describes. With optimizer.kind cmaes, whose population
    is ga.population alone, the GA's own settings are checked each on its own, never against
    that population (a GA-only setting does not bind CMA-ES: tournament_size 10 and a
    population of 3 are a valid CMA-ES config)."""
    values = dataclasses.asdict(config.ga)
    if config.optimizer.kind == "cmaes":
        values["population"] = MAX_POPULATION
    return GAParams(**values)


def cmaes_params(config: Config) -> CMAESParams:
    """CMA-ES's settings a config describes: ga.population, optimizer.sigma0, and the initial
    mean's range ga.gene_low..ga.gene_high."""
    g = config.ga
    return CMAESParams(g.population, config.optimizer.sigma0, g.gene_low, g.gene_high)


def optimizer_of(config: Config) -> Optimizer:
    """The optimiser a config names (optimizer.kind), with its settings."""
    kind = config.optimizer.kind
    cmaes = cmaes_params(config) if kind == "cmaes" else CMAESParams()
    return make_optimizer(kind, ga_params(config), cmaes)


def success_rule(config: Config) -> SuccessRule:
    """When a generation of a config succeeds (agents/success.py)."""
    return SuccessRule(config.run.success_noise_seeds, config.run.success_rate)


def episode_params(config: Config) -> EpisodeParams:
    """When an episode of a config ends (track.progress_cell included)."""
    e = config.episode
    return EpisodeParams(
        e.max_ticks, e.stall_ticks, e.progress, config.track.progress_cell, e.tick_cap_factor
    )


Locate = Callable[[tuple[tuple[str, str], ...], str], ConfigError]

# The domain objects a config describes, built in this order to validate it: (section, builder,
# where a domain field lives when not in that section under its own name).
_DOMAIN: tuple[tuple[str, Callable[[Config], object], dict[str, tuple[str, str]]], ...] = (
    ("vehicle", vehicle_params, {}),
    # The track's lane width is not known yet; no rule depends on it.
    ("sensor", lambda c: sensor_spec(c, DEFAULT_LANE_WIDTH), {}),
    ("network", network_spec, {"layers": ("network", "hidden")}),
    ("ga", ga_params, {}),
    (
        "optimizer",
        # (a GA run's optimizer.sigma0 is checked too, alone)
        lambda c: (
            cmaes_params(c)
            if c.optimizer.kind == "cmaes"
            else CMAESParams(sigma0=c.optimizer.sigma0)
        ),
        {
            "population": ("ga", "population"),
            "mean_low": ("ga", "gene_low"),
            "mean_high": ("ga", "gene_high"),
        },
    ),
    # the chromosome length the optimiser takes (population x genes for the GA, genes for
    # CMA-ES: agents/ga.py MAX_POPULATION_GENES, agents/cmaes.py MAX_CMAES_GENES)
    (
        "optimizer",
        lambda c: optimizer_of(c).check(network_spec(c).n_genes),
        {"n_genes": ("network", "hidden"), "population": ("ga", "population")},
    ),
    ("episode", episode_params, {"progress_cell": ("track", "progress_cell")}),
    (
        "run",
        success_rule,
        {"noise_seeds": ("run", "success_noise_seeds"), "rate": ("run", "success_rate")},
    ),
    ("track", lambda c: training_set_of(c), {"tracks": ("track", "names")}),
    ("track", lambda c: validation_set_of(c), {"tracks": ("track", "validation")}),
)


def training_set_of(config: Config):
    """The TrainingSet (app/setup/track_sets.py) of `config`'s track.names, or None without one;
    its ParamError names what is wrong (a malformed generated:N, too many tracks)."""
    from symnav.app.setup.track_sets import TrainingSet

    t = config.track
    if not t.names:
        if t.resample_every:
            raise ParamError(
                "resample_every", "needs track.names with a generated:N entry (got none)"
            )
        return None
    return TrainingSet(t.names, config.run.seed, t.resample_every)


def validation_set_of(config: Config):
    """The ValidationSet (app/setup/track_sets.py) of `config`'s track.validation, or None
    without one; its ParamError names what is wrong."""
    from symnav.app.setup.track_sets import ValidationSet

    specs = config.track.validation
    return ValidationSet(specs, config.run.seed) if specs else None


def _domain_checks(config: Config, locate: Locate) -> None:
    """Build every domain object once, so that its rules judge the values; a ParamError
    becomes a ConfigError through `locate(fields, message)`, which names the first field and
    points at whichever of them the user wrote."""
    for section, build, homes in _DOMAIN:
        try:
            build(config)
        except ParamError as exc:
            fields = tuple(homes.get(n, (section, n)) for n in (exc.name, *exc.related))
            raise locate(fields, exc.message) from None


def builtin_configs() -> list[str]:
    """Names of the configs shipped in assets/configs/ (`--config all-terrain`)."""
    return sorted(p.stem for p in _configs().glob("*.yaml"))


def _configs() -> Path:
    from importlib import resources

    return Path(str(resources.files("symnav.assets.configs")))


def resolve_config(path: str | Path) -> Path:
    """A shipped config's file for a bare name that is no file here (no folder part, no
    .yaml suffix), else the path as given."""
    text_ = str(path)
    plain = "/" not in text_ and not text_.lower().endswith((".yaml", ".yml"))
    if plain and not os.path.lexists(text_):
        shipped = builtin_configs()
        if text_ in shipped:
            return _configs() / f"{text_}.yaml"
        raise ConfigError(
            text_, 0, 0, (),
            f"no shipped config or file named {text_!r}{did_you_mean(text_, shipped)} (shipped: "
            f"{', '.join(shipped)})",
        )  # fmt: skip
    return Path(path)


def overrides_list(overrides: object) -> tuple:
    """`overrides` as given to the API: a list or tuple (a str would be read letter by letter,
    a dict by its keys); TypeError naming it otherwise."""
    if not isinstance(overrides, (list, tuple)):
        raise TypeError(
            f"overrides must be a list of 'section.key=value' strings (got {shown(overrides)})"
        )
    return tuple(overrides)


def load_config(path: str | Path | None = None, overrides: Sequence[str | Override] = ()) -> Config:
    """Defaults, then the YAML file at `path` (or the shipped config of that name, see
    `resolve_config`), then `--set` overrides; validated once."""
    if path is not None and not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or a Path (got {type(path).__name__})")
    overrides = overrides_list(overrides)
    if path is not None:
        path = resolve_config(path)
    text_ = None if path is None else read_text(path, MAX_CONFIG_BYTES, ConfigError)
    return config_from_text(text_, str(path) if path is not None else None, overrides)


def load_run_config(path: str | Path, overrides: Sequence[str | Override] = ()) -> Config:
    """A run folder's config.yaml (`run_config_from_text`), then `overrides`."""
    return run_config_from_text(
        read_text(path, MAX_CONFIG_BYTES, ConfigError), str(path), overrides
    )


def run_config_from_text(
    text_: str, source: str, overrides: Sequence[str | Override] = ()
) -> Config:
    """The config a run was trained with, from the text its symnav version wrote (its
    config.yaml, or its checkpoint's copy): a field that version did not write yet takes the
    value the run trained with (sensor.bearing and bearing_gain: BEARING_BEFORE), not
    today's default."""
    doc = parse(text_, source, error=ConfigError)
    sensor = doc.value.get("sensor") if isinstance(doc.value, dict) else None
    before = tuple(
        Override("sensor", key, value, source)
        for key, value in BEARING_BEFORE.items()
        if isinstance(sensor, dict) and key not in sensor
    )
    return config_from_text(text_, source, (*before, *overrides))


def config_from_text(
    text_: str | None, source: str | None, overrides: Sequence[str | Override] = ()
) -> Config:
    """`load_config` of YAML text read from `source` (None: the defaults alone)."""
    values: dict[str, dict[str, Any]] = {}
    doc: LocatedDocument | None = None
    if text_ is not None:
        doc = parse(text_, str(source), error=ConfigError)
        _apply_document(values, doc)
    return _built(values, doc, str(source) if source else "<defaults>", overrides)


def with_overrides(config: Config, overrides: Sequence[Override]) -> Config:
    """`config` with `overrides` applied, each checked as a config's value is, and the whole
    validated again (what `api.train` does with its keywords)."""
    values = {name: dataclasses.asdict(getattr(config, name)) for name in SECTIONS}
    return _built(values, None, "<config>", overrides)


def _built(
    values: dict[str, dict[str, Any]],
    doc: LocatedDocument | None,
    source: str,
    overrides: Sequence[str | Override],
) -> Config:
    """The Config of checked `values` (from `doc`, read from `source`) after `overrides`,
    validated by its domain objects; an error names the override or the file's line."""
    origin: dict[tuple, str] = {}
    for item in overrides:
        change = as_override(item)
        _apply(values, change.reader(), change.section, change.key, change.value)
        origin[(change.section, change.key)] = change.source
    config = Config(**{name: SECTIONS[name](**values.get(name, {})) for name in SECTIONS})

    def locate(fields: tuple[tuple[str, str], ...], message: str) -> ConfigError:
        named = fields[0]
        for field_path in fields:
            if field_path in origin:
                return ConfigError(origin[field_path], 0, 0, named, message)
            if doc is not None and field_path in doc.locations:
                line, column = doc.locations[field_path]
                return ConfigError(doc.source, line, column, named, message)
        return ConfigError(source, 0, 0, named, message)

    _domain_checks(config, locate)
    return config


def yaml_scalar(value: Any) -> str:
    if isinstance(value, tuple):
        value = list(value)
    return (
        yaml.safe_dump(value, default_flow_style=True, width=1000)
        .strip()
        .removesuffix("\n...")
        .removesuffix("...")
        .strip()
    )


def dumps_config(config: Config) -> str:
    """The resolved config as commented YAML that `load_config` reads back identically."""
    lines = ["# symnav configuration: every number with its unit in the comment"]
    for name in SECTIONS:
        lines.append(f"{name}:")
        section = getattr(config, name)
        for f in dataclasses.fields(section):
            meta = f.metadata
            unit = f"[{meta['unit']}] " if meta.get("unit") else ""
            choices = f" ({' | '.join(meta['choices'])})" if "choices" in meta else ""
            value = yaml_scalar(getattr(section, f.name))
            lines.append(f"  {f.name}: {value}  # {unit}{meta['doc']}{choices}")
    return "\n".join(lines) + "\n"
