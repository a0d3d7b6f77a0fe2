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
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from symnav.agents.cmaes import CMAESParams
from symnav.agents.episode import PROGRESS_KINDS, EpisodeParams
from symnav.agents.ga import MAX_POPULATION, SELECTIONS, GAParams
from symnav.agents.network import DEFAULT_HIDDEN, KINDS, NetworkSpec
from symnav.agents.optimizer import OPTIMIZERS, Optimizer, make_optimizer
from symnav.agents.seeding import MAX_SEED
from symnav.agents.set_fitness import AGGREGATES
from symnav.agents.success import SuccessRule
from symnav.physics.sensors import BACKENDS as SENSOR_BACKENDS
from symnav.physics.sensors import (
    BEARING_BEFORE,
    BEARINGS,
    DEFAULT_BEAMS,
    DEFAULT_MODEL,
    MODELS,
    NOISE_FORMS,
    SensorSpec,
)
from symnav.physics.vehicle import VehicleParams
from symnav.tracks.builtin import DEFAULT_TRACK
from symnav.tracks.infra.located_yaml import LocatedDocument, SourceError, parse, shown
from symnav.tracks.infra.source_file import read_text
from symnav.tracks.model import DEFAULT_LANE_WIDTH, ParamError


class ConfigError(SourceError):
    """An invalid configuration value, located in its file or on the command line."""


def _field(default: Any, kind: str, doc: str, unit: str = "", **rules: Any):
    return field(default=default, metadata={"kind": kind, "doc": doc, "unit": unit, **rules})


def num(default: float | None, unit: str, doc: str, **rules: Any):
    """A real number [unit]; rules: min, max, above (exclusive min), optional."""
    return _field(default, "float", doc, unit, **rules)


def integer(default: int | None, unit: str, doc: str, **rules: Any):
    """An integer [unit]; rules: min, max."""
    return _field(default, "int", doc, unit, **rules)


def choice(default: str, choices: tuple[str, ...], doc: str):
    return _field(default, "choice", doc, choices=choices)


def flag(default: bool, doc: str):
    return _field(default, "bool", doc)


def text(default: str, doc: str):
    return _field(default, "str", doc)


def text_list(default: tuple[str, ...], doc: str):
    return _field(default, "str_list", doc)


def int_list(default: tuple[int, ...], unit: str, doc: str, **rules: Any):
    return _field(default, "int_list", doc, unit, **rules)


SENSOR_MODELS = tuple(MODELS)
MAX_TEXT = 4096  # [characters] bound of a string value (a track path)
MAX_CONFIG_BYTES = 1_000_000  # bound of a config file
MAX_LIST = 10_000  # [entries] bound of a list value (track.names)
MAX_GENERATIONS = 1_000_000
MAX_WORKERS = 1024  # [processes]


@dataclass(frozen=True)
class TrackSection:
    name: str = text(DEFAULT_TRACK, "built-in track name or path to a track YAML file")
    names: tuple[str, ...] = text_list(
        (),
        "a training set, replacing name when not empty: built-in names, track files, folders, "
        "list files, generated:N[:SEED][,OPTION...] (docs/generalisation.md)",
    )
    resample_every: int = integer(
        0,
        "generations",
        "draw the generated:N entries of names afresh every K generations; 0 = never",
        min=0,
        max=MAX_GENERATIONS,
    )
    validation: tuple[str, ...] = text_list(
        (),
        "tracks the run's final driver is chosen on: when not empty, every generation's best "
        "drives them once the run ends and the one that drives most becomes best.yaml (ties: "
        "the later); entries as names' (docs/generalisation.md)",
    )
    progress_cell: float = num(
        EpisodeParams.progress_cell, "px", "grid cell of the geodesic progress field"
    )


@dataclass(frozen=True)
class VehicleSection:
    length: float = num(VehicleParams.length, "px", "car body length")
    width: float = num(VehicleParams.width, "px", "car body width")
    lf: float = num(VehicleParams.lf, "px", "centre of gravity to front axle")
    lr: float = num(VehicleParams.lr, "px", "centre of gravity to rear axle")
    # Stricter than VehicleParams (which allows a parked car): a run needs a moving one.
    speed: float = num(VehicleParams.speed, "px/tick", "constant forward speed", above=0)
    dt: float = num(VehicleParams.dt, "tick", "integration step")
    max_steer_deg: float = num(VehicleParams.max_steer_deg, "deg", "steering angle limit")


@dataclass(frozen=True)
class SensorSection:
    model: str = choice(DEFAULT_MODEL, SENSOR_MODELS, "rangefinder model (docs/method.md, Sensors)")
    beams: int = integer(DEFAULT_BEAMS, "beams", "number of beams over the field of view")
    fov_deg: float | None = num(None, "deg", "field of view; null = the model's", optional=True)
    max_range: float | None = num(
        None, "px", "beam length; null = the model's multiple of the lane width", optional=True
    )
    noise_std: float | None = num(
        None, "1", "noise standard deviation; null = the model's", optional=True
    )
    noise_form: str | None = _field(
        None,
        "choice",
        "noise on a beam's reading r: factor, r * N(mean, std); additive, "
        "r + std * max_range * N(mean, 1); null = the model's (docs/method.md, Sensors)",
        choices=NOISE_FORMS,
        optional=True,
    )
    noise_mean: float | None = num(
        None,
        "1",
        "noise mean: of the factor, or of the additive variate; null = the model's",
        optional=True,
    )
    backend: str = choice("pymunk", SENSOR_BACKENDS, "ray casting implementation")
    goal_bearing: bool = flag(
        False,
        "one more network input: the bearing to a target along the route to the goal "
        "(sensor.bearing; an odd input: a symmetric network stays symmetric)",
    )
    bearing: str = choice(
        SensorSpec.bearing,
        BEARINGS,
        "with goal_bearing (unused without): gradient, the geodesic distance's local gradient "
        "(eight directions); route, the angle to a target ~100 px along the route, keeping "
        "the car's half width + 8 px from walls where it can",
    )
    bearing_gain: float = num(
        SensorSpec.bearing_gain,
        "1",
        "with goal_bearing: the network sees bearing_gain x bearing / pi (not clipped, so the "
        "input stays odd)",
    )


@dataclass(frozen=True)
class NetworkSection:
    kind: str = choice(NetworkSpec.kind, KINDS, "weight constraint")
    hidden: tuple[int, ...] = int_list(
        DEFAULT_HIDDEN, "neurons", "hidden layer sizes, input to output"
    )
    bias: bool = flag(NetworkSpec.bias, "neuron biases (unconstrained only: a bias breaks oddness)")


@dataclass(frozen=True)
class OptimizerSection:
    kind: str = choice(
        "ga", OPTIMIZERS, "ga: the paper's genetic algorithm; cmaes: CMA-ES (symnav[cmaes])"
    )
    sigma0: float = num(
        CMAESParams.sigma0,
        "gene units",
        "cmaes: initial step size (its mean starts in U(ga.gene_low, ga.gene_high))",
    )


@dataclass(frozen=True)
class GASection:
    population: int = integer(
        GAParams.population, "chromosomes", "population size (of either optimizer)"
    )
    crossover_probability: float = num(
        GAParams.crossover_probability, "1", "probability a pair is crossed"
    )
    mutation_probability: float = num(
        GAParams.mutation_probability, "1", "per-gene replacement probability"
    )
    selection: str = choice(GAParams.selection, SELECTIONS, "selection scheme (paper §5.5)")
    tournament_size: int = integer(
        GAParams.tournament_size, "chromosomes", "candidates per tournament"
    )
    elite_count: int = integer(
        GAParams.elite_count, "chromosomes", "fittest kept or bred by top_random and elitism"
    )
    elite_children: int | None = integer(
        GAParams.elite_children,
        "chromosomes",
        "children elitism breeds of its elite, the rest of the population random newcomers; "
        "null = elite_count",
        optional=True,
    )
    crossover_cut_mean: float = num(
        GAParams.crossover_cut_mean, "1", "mean cut position, fraction of the chromosome"
    )
    crossover_cut_std: float = num(
        GAParams.crossover_cut_std, "1", "cut position standard deviation"
    )
    gene_low: float = num(GAParams.gene_low, "1", "lower bound of initial and mutated genes")
    gene_high: float = num(GAParams.gene_high, "1", "upper bound of initial and mutated genes")


@dataclass(frozen=True)
class EpisodeSection:
    max_ticks: int | None = integer(
        EpisodeParams.max_ticks,
        "ticks",
        "tick cap of one episode; null = tick_cap_factor x the shortest path's ticks",
        optional=True,
    )
    tick_cap_factor: float = num(
        EpisodeParams.tick_cap_factor,
        "1",
        "with max_ticks null: the cap is this many times the ticks the shortest path takes",
    )
    stall_ticks: int = integer(
        EpisodeParams.stall_ticks, "ticks", "end when progress has not grown for this long"
    )
    progress: str = choice(EpisodeParams.progress, PROGRESS_KINDS, "distance term of the fitness")
    aggregate: str = choice(
        "mean", AGGREGATES, "fitness on a track set: of each track's fitness / its best possible"
    )


@dataclass(frozen=True)
class RunSection:
    seed: int = integer(0, "", "root seed of the run's SeedSequence", min=0, max=MAX_SEED)
    generations: int = integer(
        100, "generations", "stop after this many generations", min=1, max=MAX_GENERATIONS
    )
    stop_on_success: bool = flag(True, "stop at the first generation whose best reaches the goal")
    car_tick_budget: int = integer(
        0,
        "car-ticks",
        "also stop after the generation at which the run's car-ticks (every chromosome's ticks "
        "on every track, summed) reach this; 0 = no budget (docs/generalisation.md)",
        min=0,
        max=10**15,
    )
    workers: int = integer(
        0, "processes", "evaluation processes; 0 = all cores", min=0, max=MAX_WORKERS
    )
    success_noise_seeds: int = integer(
        SuccessRule.noise_seeds,
        "draws",
        "with a noisy sensor, a generation succeeds only when its fittest chromosome, driven "
        "again on this many fresh noise draws, reaches the goal on success_rate of them (on "
        "every track); 0 = the one training draw decides",
    )
    success_rate: float = num(
        SuccessRule.rate, "1", "share of the success_noise_seeds drives that must reach the goal"
    )
    record: bool = flag(True, "record best.mp4 and plots when the run ends")
    record_every: int = integer(
        0,
        "generations",
        "also film the best of every K generations into progress.mp4; 0 = off",
        min=0,
        max=MAX_GENERATIONS,
    )


@dataclass(frozen=True)
class Config:
    track: TrackSection = field(default_factory=TrackSection)
    vehicle: VehicleSection = field(default_factory=VehicleSection)
    sensor: SensorSection = field(default_factory=SensorSection)
    network: NetworkSection = field(default_factory=NetworkSection)
    optimizer: OptimizerSection = field(default_factory=OptimizerSection)
    ga: GASection = field(default_factory=GASection)
    episode: EpisodeSection = field(default_factory=EpisodeSection)
    run: RunSection = field(default_factory=RunSection)


SECTIONS: dict[str, type] = {f.name: f.default_factory for f in dataclasses.fields(Config)}


def _check(value: Any, meta: dict, fail) -> Any:
    """Coerce and check one value against its field's rules; `fail(msg)` builds the error."""
    kind = meta["kind"]
    if value is None and meta.get("optional"):
        return None
    if kind in ("float", "int"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise fail(f"expected a number (got {shown(value)})")
        if isinstance(value, float) and not math.isfinite(value):
            raise fail(f"expected a finite number (got {value!r})")
        if kind == "int" and not (isinstance(value, int) or value.is_integer()):
            raise fail(f"expected a whole number (got {value!r})")
        if kind == "float" and isinstance(value, int) and abs(value) > 1e300:
            raise fail(f"expected a finite number (got {shown(value)})")
        value = int(value) if kind == "int" else float(value)
        if "min" in meta and value < meta["min"]:
            raise fail(f"must be >= {meta['min']} (got {shown(value)})")
        if "above" in meta and value <= meta["above"]:
            raise fail(f"must be > {meta['above']} (got {shown(value)})")
        if "max" in meta and value > meta["max"]:
            raise fail(f"must be <= {meta['max']} (got {shown(value)})")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise fail(f"expected true or false (got {shown(value)})")
        return value
    if kind == "str":
        if not isinstance(value, str) or not value:
            raise fail(f"expected a non-empty string (got {shown(value)})")
        if len(value) > MAX_TEXT:
            raise fail(f"must be at most {MAX_TEXT} characters (got {len(value)})")
        return value
    if kind == "choice":
        if not isinstance(value, str) or value not in meta["choices"]:
            raise fail(f"must be one of {', '.join(meta['choices'])} (got {shown(value)})")
        return value
    if kind == "str_list":
        items = value if isinstance(value, list | tuple) else None
        if items is None or any(not isinstance(v, str) or not v for v in items):
            raise fail(f"expected a list of non-empty strings (got {shown(value)})")
        if any(len(v) > MAX_TEXT for v in items):
            raise fail(f"every entry must be at most {MAX_TEXT} characters")
        if len(items) > MAX_LIST:
            raise fail(f"at most {MAX_LIST} entries (got {len(items)})")
        return tuple(items)
    if kind == "int_list":
        items = value if isinstance(value, list | tuple) else None
        if items is None or any(isinstance(v, bool) or not isinstance(v, int) for v in items):
            raise fail(f"expected a list of whole numbers (got {shown(value)})")
        if any(v < meta.get("min", -math.inf) for v in items):
            raise fail(f"every entry must be >= {meta['min']} (got {shown(value)})")
        return tuple(items)
    raise AssertionError(f"unknown field kind {kind}")


def _field_meta(section: str, key: str) -> dict | None:
    for f in dataclasses.fields(SECTIONS[section]):
        if f.name == key:
            return dict(f.metadata)
    return None


def _apply(values: dict[str, dict[str, Any]], section: str, key: str, value: Any, fail) -> None:
    if section not in SECTIONS:
        raise fail(f"unknown section (allowed: {', '.join(SECTIONS)})", (section,), True)
    meta = _field_meta(section, key)
    if meta is None:
        names = ", ".join(f.name for f in dataclasses.fields(SECTIONS[section]))
        raise fail(f"unknown key (allowed: {names})", (section, key), True)
    values.setdefault(section, {})[key] = _check(value, meta, lambda m: fail(m, (section, key)))


def _apply_document(values: dict, doc: LocatedDocument) -> None:
    def fail(message: str, path: tuple, at_key: bool = False) -> ConfigError:
        return (doc.key_error if at_key else doc.error)(path, message, ConfigError)

    if doc.value is None:
        return
    if not isinstance(doc.value, dict):
        raise fail(f"expected a mapping of sections (got {doc.value!r})", ())
    for section, body in doc.value.items():
        if section not in SECTIONS:
            raise fail(f"unknown section (allowed: {', '.join(SECTIONS)})", (section,), True)
        if not isinstance(body, dict):
            raise fail(f"expected a mapping (got {body!r})", (section,))
        for key, value in body.items():
            _apply(values, section, key, value, fail)


def set_source(item: str) -> str:
    """`--set ITEM` as an error names it, cut to 80 characters."""
    text_ = f"--set {item}"
    return text_ if len(text_) <= 80 else text_[:77] + "..."


def parse_override(text_: str) -> tuple[str, str, Any]:
    """`ga.population=50` -> ('ga', 'population', 50); the value is read as YAML."""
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
    return section, key, value


def check_item(item: str) -> None:
    """ConfigError for a `--set` item whose key is unknown or whose value is not of its
    field's kind; the rules between fields (checked when a whole config is built) are not."""
    section, key, value = parse_override(item)

    def fail(message: str, field_path: tuple, at_key: bool = False) -> ConfigError:
        return ConfigError(set_source(item), 0, 0, field_path, message)

    _apply({}, section, key, value, fail)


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
        section, key, value = parse_override(item)

        def fail(message: str, field_path: tuple, at_key: bool = False, item=item) -> ConfigError:
            return ConfigError(set_source(item), 0, 0, field_path, message)

        if f"{section}.{key}" not in REPLAY_KEYS:
            raise fail(
                f"cannot change when replaying a saved controller (only {', '.join(REPLAY_KEYS)})",
                (section, key),
            )
        _apply(values, section, key, value, fail)
        result[f"{section}.{key}"] = values[section][key]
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
    if plain and not Path(text_).exists() and text_ in builtin_configs():
        return _configs() / f"{text_}.yaml"
    return Path(path)


def load_config(
    path: str | Path | None = None, overrides: list[str] | tuple[str, ...] = ()
) -> Config:
    """Defaults, then the YAML file at `path` (or the shipped config of that name, see
    `resolve_config`), then `--set` overrides; validated once."""
    if path is not None and not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or a Path (got {type(path).__name__})")
    if path is not None:
        path = resolve_config(path)
    text_ = None if path is None else read_text(path, MAX_CONFIG_BYTES, ConfigError)
    return config_from_text(text_, str(path) if path is not None else None, overrides)


def load_run_config(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """A run folder's config.yaml (`run_config_from_text`), then `overrides`."""
    return run_config_from_text(
        read_text(path, MAX_CONFIG_BYTES, ConfigError), str(path), overrides
    )


def run_config_from_text(
    text_: str, source: str, overrides: list[str] | tuple[str, ...] = ()
) -> Config:
    """The config a run was trained with, from the text its symnav version wrote (its
    config.yaml, or its checkpoint's copy): a field that version did not write yet takes the
    value the run trained with (sensor.bearing and bearing_gain: BEARING_BEFORE), not
    today's default."""
    doc = parse(text_, source, error=ConfigError)
    sensor = doc.value.get("sensor") if isinstance(doc.value, dict) else None
    before = tuple(
        f"sensor.{key}={value}"
        for key, value in BEARING_BEFORE.items()
        if isinstance(sensor, dict) and key not in sensor
    )
    return config_from_text(text_, source, (*before, *overrides))


def config_from_text(
    text_: str | None, source: str | None, overrides: list[str] | tuple[str, ...] = ()
) -> Config:
    """`load_config` of YAML text read from `source` (None: the defaults alone)."""
    path = source
    values: dict[str, dict[str, Any]] = {}
    doc: LocatedDocument | None = None
    origin: dict[tuple, str] = {}
    if text_ is not None:
        doc = parse(text_, str(source), error=ConfigError)
        _apply_document(values, doc)
    for item in overrides:
        if not isinstance(item, str):
            raise TypeError(f"overrides must be 'section.key=value' strings (got {item!r})")
        section, key, value = parse_override(item)

        def fail(message: str, field_path: tuple, at_key: bool = False, item=item) -> ConfigError:
            return ConfigError(set_source(item), 0, 0, field_path, message)

        _apply(values, section, key, value, fail)
        origin[(section, key)] = item
    config = Config(**{name: SECTIONS[name](**values.get(name, {})) for name in SECTIONS})

    def locate(fields: tuple[tuple[str, str], ...], message: str) -> ConfigError:
        named = fields[0]
        for field_path in fields:
            if field_path in origin:
                return ConfigError(set_source(origin[field_path]), 0, 0, named, message)
            if doc is not None and field_path in doc.locations:
                line, column = doc.locations[field_path]
                return ConfigError(doc.source, line, column, named, message)
        return ConfigError(str(path) if path else "<defaults>", 0, 0, named, message)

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
