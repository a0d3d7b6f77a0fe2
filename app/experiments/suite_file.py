"""A suite file read: assets/suites/NAME.yaml or any YAML file of that form, every field
checked and located (SuiteError names the file, line and field)."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any

from symnav.agents.network import KINDS
from symnav.app.experiments.suite import (
    _NAME,
    DEFAULT,
    MAX_RUNS,
    MAX_SUITE_SEEDS,
    Claim,
    Experiment,
    Reading,
    Setting,
    Suite,
    SuiteError,
)
from symnav.app.experiments.verdicts import RuleError, check_rule
from symnav.app.setup.config import (
    MAX_CONFIG_BYTES,
    ConfigError,
    builtin_configs,
    check_item,
    config_from_text,
    resolve_config,
)
from symnav.app.setup.sections import Config
from symnav.tracks.infra import located_yaml
from symnav.tracks.infra.located_yaml import FieldPath, LocatedDocument, SourceError, shown
from symnav.tracks.infra.source_file import read_text
from symnav.tracks.infra.suggest import did_you_mean
from symnav.tracks.infra.typed_reader import TypedReader


def _suites() -> Path:
    """The folder of the built-in suites (`paper`, `quick`), package data."""
    return Path(str(resources.files("symnav.assets.suites")))


MAX_SUITE_BYTES = 1_000_000


def resolve(name_or_path: str | Path) -> Path:
    """A built-in suite's file (`paper`, `quick`) or the path given."""
    builtin = _suites() / f"{name_or_path}.yaml"
    if "/" not in str(name_or_path) and builtin.is_file():
        return builtin
    return Path(name_or_path)


def load_suite(name_or_path: str | Path) -> Suite:
    """Read and check a suite (SuiteError, located, for anything wrong)."""
    path = resolve(name_or_path)
    given = str(name_or_path)
    plain = "/" not in given and not given.lower().endswith((".yaml", ".yml"))
    if plain and not os.path.lexists(path):
        shipped = sorted(p.stem for p in _suites().glob("*.yaml"))
        raise SuiteError(
            given, 0, 0, (),
            f"no shipped suite or file named {given!r}{did_you_mean(given, shipped)} (shipped: "
            f"{', '.join(shipped)})",
        )  # fmt: skip
    text = read_text(path, MAX_SUITE_BYTES, SuiteError)
    return parse_suite(text, str(path))


class _Reader(TypedReader):
    """The typed checks of one suite file, each failure a SuiteError located in it, and the
    config every run of the suite starts from."""

    def __init__(self, doc: LocatedDocument):
        super().__init__(
            lambda path, message: doc.error(path, message, SuiteError),
            lambda path, message: doc.key_error(path, message, SuiteError),
        )
        self.base: tuple[str, str] | None = None  # (text, source) of the suite's `config`

    def config(self, items: tuple[str, ...]) -> Config:
        """The config every run starts from (the suite's `config`, or the defaults), then
        `items`; ConfigError when they do not make one."""
        text_, source = self.base or (None, None)
        return config_from_text(text_, source, items)

    def name(self, path: FieldPath, value: Any) -> str:
        """A name of an experiment, setting or reading (a folder's name: `_NAME`)."""
        value = self.string(path, value)
        if not _NAME.fullmatch(value):
            raise self.fail(
                path, f"expected a name of letters, digits, '_', '.', '-' (got {shown(value)})"
            )
        return value

    def kinds(self, path: FieldPath, value: Any, *, empty: bool = False) -> tuple[str, ...]:
        """A list of network kinds (KINDS); at least one unless `empty`."""
        kinds = self.strings(path, value)
        if not kinds and not empty:
            raise self.fail(path, f"expected at least one kind of {', '.join(KINDS)} (got [])")
        for k, kind in enumerate(kinds):
            self.choice((*path, k), kind, KINDS)
        return kinds


def parse_suite(text: str, source: str) -> Suite:
    """A suite from its YAML text (read from `source`, named in errors)."""
    doc = located_yaml.parse(text, source, error=SuiteError)
    r = _Reader(doc)
    top = r.mapping((), doc.value, ("suite", "seeds", "experiments"),
                    ("title", "set", "readings", "config", "generations"))  # fmt: skip
    name = r.name(("suite",), top["suite"])
    config = None
    if "config" in top:
        config = r.string(("config",), top["config"])
        if config not in builtin_configs():
            known = ", ".join(builtin_configs())
            raise r.fail(
                ("config",),
                f"expected a shipped config's name: {known} (got {config!r}); a suite's own "
                "settings go in its set: items",
            )
        try:
            path = resolve_config(config)
            r.base = (read_text(path, MAX_CONFIG_BYTES, ConfigError), str(path))
            r.config(())
        except (ConfigError, SourceError) as exc:
            raise r.fail(("config",), str(exc)) from None
    if "generations" in top:
        generations = r.whole(("generations",), top["generations"], minimum=1, maximum=1_000_000)
    elif config is not None:
        generations = r.config(()).run.generations  # the config's own limit
    else:
        raise r.fail(("generations",), "missing (required without a config:, whose limit it is)")
    title = r.string(("title",), top.get("title", name))
    seeds = r.whole(("seeds",), top["seeds"], minimum=1, maximum=MAX_SUITE_SEEDS)
    shared = r.strings(("set",), top.get("set", []))
    _check_items(r, ("set",), shared, ())
    readings = _readings(r, top.get("readings", []), shared)
    items = r.sequence(("experiments",), top["experiments"], "experiments", non_empty=True)
    experiments = []
    for i, item in enumerate(items):
        experiments.append(_experiment(r, ("experiments", i), item, shared, readings))
    ids = [e.id for e in experiments]
    for i, id_ in enumerate(ids):
        if id_ in ids[:i]:
            raise r.fail(("experiments", i, "id"), f"a second experiment {id_!r}")
    _check_scopes(r, readings, experiments)
    suite = Suite(
        name, title, tuple(range(seeds)), generations, shared, tuple(experiments), source,
        tuple(readings.values()), config=config,
    )  # fmt: skip
    if len(suite.runs()) > MAX_RUNS:
        raise r.fail(("experiments",), f"at most {MAX_RUNS} runs (got {len(suite.runs())})")
    return suite


def _readings(r: _Reader, value: Any, shared: tuple[str, ...]) -> dict[str, Reading]:
    """The suite's `readings`, by id, each `set` item checked after the suite's."""
    found: dict[str, Reading] = {}
    for i, item in enumerate(r.sequence(("readings",), value, "readings")):
        where = ("readings", i)
        body = r.mapping(where, item, ("id", "title", "quote", "set"),
                         ("literal", "settings", "kinds"))  # fmt: skip
        id_ = r.name((*where, "id"), body["id"])
        if id_ == DEFAULT or id_ == "all":
            raise r.fail((*where, "id"), f"{id_!r} is reserved (the suite's own settings, or all)")
        if id_ in found:
            raise r.fail((*where, "id"), f"a second reading {id_!r}")
        literal = r.boolean((*where, "literal"), body.get("literal", False))
        overrides = r.strings((*where, "set"), body["set"])
        r.sequence((*where, "set"), overrides, "--set items", non_empty=True)
        for k, item in enumerate(overrides):  # alone; with each run's settings in _experiment
            try:
                check_item(item)
            except ConfigError as exc:
                field_ = ".".join(str(p) for p in exc.path)
                message = f"{field_}: {exc.message}" if field_ else f"{exc.message} (got {item!r})"
                raise r.fail((*where, "set", k), message) from None
        kinds = r.kinds((*where, "kinds"), body.get("kinds", []), empty=True)  # []: every kind
        found[id_] = Reading(
            id_,
            r.string((*where, "title"), body["title"]),
            r.string((*where, "quote"), body["quote"]),
            overrides,
            literal,
            tuple(r.name((*where, "settings", k), v)
                  for k, v in enumerate(r.strings((*where, "settings"), body.get("settings", [])))),
            kinds,
        )  # fmt: skip
    return found


def _check_scopes(r: _Reader, readings: dict[str, Reading], experiments: list[Experiment]) -> None:
    """Every setting and kind a reading names is one of an experiment that runs it (a reading
    no experiment runs, as in a suite cut down with --only, names nothing to check)."""
    ids = list(readings)
    for id_, reading in readings.items():
        users = [e for e in experiments if id_ in e.readings]
        where = ("readings", ids.index(id_))
        if not users:
            continue
        names = {s.name for e in users for s in e.settings}
        for k, setting in enumerate(reading.settings):
            if setting not in names:
                have = ", ".join(sorted(names))
                raise r.fail((*where, "settings", k), f"no experiment that runs {id_!r} has a "
                             f"setting {setting!r} (they have {have})")  # fmt: skip
        kinds = {k for e in users for k in e.kinds}
        for k, kind in enumerate(reading.kinds):
            if kind not in kinds:
                raise r.fail((*where, "kinds", k), f"no experiment that runs {id_!r} trains the "
                             f"kind {kind!r}")  # fmt: skip


def _experiment(
    r: _Reader, path: FieldPath, value: Any, shared: tuple[str, ...], readings: dict[str, Reading]
) -> Experiment:
    """One entry of `experiments`, every field checked (and every run it makes a config)."""
    body = r.mapping(path, value, ("id", "title", "kinds", "settings", "claims"),
                     ("section", "evaluate", "set", "readings", "curve"))  # fmt: skip
    id_ = r.name((*path, "id"), body["id"])
    own = r.strings((*path, "set"), body.get("set", []))
    _check_items(r, (*path, "set"), own, shared)
    shared = (*shared, *own)
    listed = _listed_readings(r, (*path, "readings"), body.get("readings", []), readings)
    kinds = r.kinds((*path, "kinds"), body["kinds"])
    settings = _settings(r, path, body["settings"], shared, [readings[i] for i in listed], kinds)
    claims = _claims(r, path, body, [s.name for s in settings], kinds)
    evaluate = r.strings((*path, "evaluate"), body.get("evaluate", []))
    for k, entry in enumerate(evaluate):
        _check_entry(r, (*path, "evaluate", k), entry)
    curve = r.string((*path, "curve"), body["curve"]) if "curve" in body else ""
    _check_abscissas(r, path, settings)
    _check_budget(r, path, shared, settings, claims)
    _check_curve(r, path, settings, curve, bool(body.get("evaluate")))
    return Experiment(
        id_,
        r.string((*path, "title"), body["title"]),
        r.string((*path, "section"), body.get("section", "-")),
        kinds,
        tuple(settings),
        tuple(claims),
        evaluate,
        own,
        listed,
        curve,
    )


def _listed_readings(
    r: _Reader, path: FieldPath, value: Any, readings: dict[str, Reading]
) -> tuple[str, ...]:
    """An experiment's `readings`: each one of the suite's, none listed twice."""
    listed = r.strings(path, value)
    for k, reading in enumerate(listed):
        if reading not in readings:
            known = ", ".join(readings) or "none"
            raise r.fail(
                (*path, k),
                f"no reading {reading!r}{did_you_mean(reading, readings)} (the suite's: {known})",
            )
        if reading in listed[:k]:
            raise r.fail((*path, k), f"{reading!r} is listed twice")
    return listed


def _settings(
    r: _Reader,
    path: FieldPath,
    value: Any,
    shared: tuple[str, ...],
    readings: list[Reading],
    kinds: tuple[str, ...],
) -> list[Setting]:
    """An experiment's `settings`, each a valid config after `shared`, alone and with each
    of the experiment's `readings` that changes it, for each of its `kinds`."""
    settings: list[Setting] = []
    for s, item in enumerate(r.sequence((*path, "settings"), value, "settings", non_empty=True)):
        where = (*path, "settings", s)
        entry = r.mapping(where, item, ("name",), ("set", "x"))
        x = entry.get("x")
        setting = Setting(r.name((*where, "name"), entry["name"]),
                          r.strings((*where, "set"), entry.get("set", [])),
                          None if x is None else r.number((*where, "x"), x))  # fmt: skip
        if setting.name in [x.name for x in settings]:
            raise r.fail((*where, "name"), f"a second setting {setting.name!r}")
        _check_items(r, (*where, "set"), setting.overrides, shared)
        for reading in readings:  # each run of the reading is a valid config
            for kind in kinds:
                if reading.changes(setting.name, kind):
                    items = (*setting.overrides, *reading.overrides, f"network.kind={kind}")
                    _check_items(r, (*where, "set"), items, shared,
                                 f"with the reading {reading.id!r}, {kind}")  # fmt: skip
        settings.append(setting)
    return settings


def _claims(
    r: _Reader, path: FieldPath, body: dict, names: list[str], kinds: tuple[str, ...]
) -> list[Claim]:
    """An experiment's `claims`, each rule checked against its settings `names` and `kinds`,
    and every track a rule drives among the experiment's `evaluate` entries."""
    claims = []
    evaluated = body.get("evaluate", [])
    for c, item in enumerate(r.sequence((*path, "claims"), body["claims"], "claims")):
        where = (*path, "claims", c)
        entry = r.mapping(where, item, ("quote", "paper", "rule"), ("section",))
        rule = entry["rule"]
        try:
            check_rule(rule, names, kinds)
        except RuleError as exc:
            raise r.fail((*where, "rule"), str(exc)) from None
        for track in rule.get("tracks", []) if isinstance(rule, dict) else []:
            if track not in evaluated:
                raise r.fail(
                    (*where, "rule", "tracks"),
                    f"{track!r} is not among the experiment's evaluate entries "
                    f"({', '.join(map(str, evaluated)) or 'none'})",
                )
        claims.append(
            Claim(
                r.string((*where, "section"), entry.get("section", body.get("section", "-"))),
                r.string((*where, "quote"), entry["quote"]),
                r.string((*where, "paper"), str(entry["paper"])),
                rule,
            )
        )
    return claims


def _check_abscissas(r: _Reader, path: FieldPath, settings: list[Setting]) -> None:
    """No two settings at the same x."""
    xs = [setting.x for setting in settings]
    for s, x in enumerate(xs):
        if x is not None and x in xs[:s]:
            raise r.fail((*path, "settings", s, "x"), f"a second setting at x = {x:g}")


def _check_budget(
    r: _Reader,
    path: FieldPath,
    shared: tuple[str, ...],
    settings: list[Setting],
    claims: list[Claim],
) -> None:
    """Runs a car-tick budget stops are judged by success rate only."""
    budget = any(r.config((*shared, *st.overrides)).run.car_tick_budget for st in settings)
    for c, claim in enumerate(claims):
        if budget and claim.rule.get("test") != "success_rate_at_least":
            raise r.fail(
                (*path, "claims", c, "rule"),
                "runs a car-tick budget ends stop at different generations: judge them with "
                "success_rate_at_least",
            )


def _check_curve(
    r: _Reader, path: FieldPath, settings: list[Setting], curve: str, evaluates: bool
) -> None:
    """A curve experiment gives every setting an x and evaluates; no other gives an x."""
    for s, setting in enumerate(settings):
        if curve and setting.x is None:
            raise r.fail((*path, "settings", s), "a curve experiment's settings each need an x")
        if not curve and setting.x is not None:
            raise r.fail((*path, "settings", s, "x"), "x is drawn only by a curve: experiment")
    if curve and not evaluates:
        raise r.fail((*path, "curve"), "a curve draws held-out success: give evaluate entries")


def _check_entry(r: _Reader, path: FieldPath, entry: str) -> None:
    """An `evaluate` entry names something to drive on: a well-formed generated:N set, a
    built-in track, a shipped set or an existing file or folder; checked before any run
    trains."""
    from symnav.app.setup.track_sets import TrackSetError, check_entry

    try:
        check_entry(entry)
    except TrackSetError as exc:
        raise r.fail(path, exc.message) from None


def _check_items(
    r: _Reader, path: FieldPath, items: tuple[str, ...], shared: tuple[str, ...], context: str = ""
) -> None:
    """Each item at `path` is a valid `--set` on its own, and after `shared` they make a valid
    config; the error names the item's place (or the list's, for a rule two items break).
    With a `context` (a reading's items added to a setting's) only the whole is checked."""
    after = f" ({context})" if context else ""
    for i, item in enumerate(() if context else items):
        try:
            r.config((*shared, item))
        except ConfigError as exc:
            field_ = ".".join(str(p) for p in exc.path)
            message = f"{field_}: {exc.message}" if field_ else f"{exc.message} (got {item!r})"
            raise r.fail((*path, i), message) from None
    try:
        config = r.config((*shared, *items))
    except ConfigError as exc:
        field_ = ".".join(str(p) for p in exc.path)
        raise r.fail(path, f"{field_}: {exc.message}{after}") from None
    _check_tracks(r, path, config, after)


def _check_tracks(r: _Reader, path: FieldPath, config: Config, after: str) -> None:
    """The tracks a run of `config` trains on exist (track.names' entries, else track.name):
    refused when the suite is read, not after its other runs have trained."""
    from symnav.app.setup.track_sets import TrackSetError, check_entry

    key, entries = (
        ("names", config.track.names) if config.track.names else ("name", [config.track.name])
    )
    for entry in entries:
        try:
            check_entry(entry)
        except TrackSetError as exc:
            raise r.fail(path, f"track.{key}: {exc.message}{after}") from None
