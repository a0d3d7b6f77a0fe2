"""An experiment suite, as data: `assets/suites/NAME.yaml` or any YAML file of that form.

A suite names its seeds and generation limit, `--set` items every run shares, and a list of
experiments. Each experiment is a list of settings (a name and `--set` items), the network
kinds it trains, optionally tracks to drive each run's best on afterwards (`evaluate`), and
the paper's claims it tests, each with the rule (app/verdicts.py) that gives its verdict::

    suite: quick
    title: symnav reproduction, quick suite
    seeds: 2                      # seeds 0..N-1
    generations: 20               # at most this many generations a run
    set: [sensor.backend=batched] # every run
    experiments:
      - id: exp1
        title: Symmetric against unconstrained
        section: "§5.1"
        kinds: [symmetric, unconstrained]
        settings:
          - {name: map1, set: [track.name=map1]}
        claims:
          - section: "§5.1"
            quote: the symmetric network succeeds within 8 generations on all ten maps
            paper: "<= 8 everywhere, usually < 5"
            rule: {test: median_at_most, kind: symmetric, value: 8}

Every run is one folder, `runs/EXPERIMENT/SETTING/KIND/seed-S`, trained with the suite's
`set`, then the setting's, then `network.kind`, `run.seed`, `run.generations`, one worker and
no recording. A suite is checked whole before any run starts: every key, every `--set` item
(each setting's config is built), every rule.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from symnav.agents.network import KINDS
from symnav.app.config import ConfigError, config_from_text
from symnav.app.verdicts import RuleError, check_rule
from symnav.tracks import located_yaml
from symnav.tracks.located_yaml import LocatedDocument, SourceError, shown
from symnav.tracks.source_file import read_text


def _suites() -> Path:
    """The folder of the built-in suites (`paper`, `quick`), package data."""
    return Path(str(resources.files("symnav.assets.suites")))


MAX_SUITE_BYTES = 1_000_000
MAX_SEEDS = 100
MAX_RUNS = 10_000
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")  # experiment and setting names: folders


class SuiteError(SourceError):
    """A suite file that cannot be used: `FILE:LINE:COLUMN: field: what is wrong (got ...)`."""


@dataclass(frozen=True)
class Claim:
    section: str
    quote: str
    paper: str
    rule: dict


@dataclass(frozen=True)
class Setting:
    name: str
    overrides: tuple[str, ...]


@dataclass(frozen=True)
class Experiment:
    id: str
    title: str
    section: str
    kinds: tuple[str, ...]
    settings: tuple[Setting, ...]
    claims: tuple[Claim, ...]
    evaluate: tuple[str, ...] = ()  # tracks (or sets) each run's best drives after training


@dataclass(frozen=True)
class RunSpec:
    """One training run of a suite: where it lives and the `--set` items that make it."""

    experiment: str
    setting: str
    kind: str
    seed: int
    folder: str  # relative to the suite's output folder
    overrides: tuple[str, ...]


@dataclass(frozen=True)
class Suite:
    name: str
    title: str
    seeds: tuple[int, ...]
    generations: int
    overrides: tuple[str, ...]
    experiments: tuple[Experiment, ...]
    source: str

    def runs(self) -> list[RunSpec]:
        """Every run, experiment by experiment, setting by setting, kind by kind, seed by seed."""
        specs = []
        for exp in self.experiments:
            for setting in exp.settings:
                for kind in exp.kinds:
                    for seed in self.seeds:
                        specs.append(
                            RunSpec(
                                exp.id,
                                setting.name,
                                kind,
                                seed,
                                f"runs/{exp.id}/{setting.name}/{kind}/seed-{seed}",
                                run_overrides(self, setting, kind, seed),
                            )
                        )
        return specs

    def experiment(self, id_: str) -> Experiment:
        return next(e for e in self.experiments if e.id == id_)

    def only(self, ids: list[str]) -> Suite:
        """The suite with only the experiments `ids` (SuiteError naming an unknown one)."""
        known = [e.id for e in self.experiments]
        for id_ in ids:
            if id_ not in known:
                raise SuiteError(
                    self.source, 0, 0, ("experiments",),
                    f"no experiment {id_!r} (the suite has {', '.join(known)})",
                )  # fmt: skip
        kept = tuple(e for e in self.experiments if e.id in ids)
        return Suite(
            self.name, self.title, self.seeds, self.generations, self.overrides, kept, self.source
        )

    def with_seeds(self, n: int) -> Suite:
        return Suite(
            self.name,
            self.title,
            tuple(range(n)),
            self.generations,
            self.overrides,
            self.experiments,
            self.source,
        )


def run_overrides(suite: Suite, setting: Setting, kind: str, seed: int) -> tuple[str, ...]:
    """The `--set` items of one run: the suite's, the setting's, then what the run is."""
    return (
        *suite.overrides,
        *setting.overrides,
        f"network.kind={kind}",
        f"run.seed={seed}",
        f"run.generations={suite.generations}",
        "run.workers=1",
        "run.record=false",
    )


def resolve(name_or_path: str | Path) -> Path:
    """A built-in suite's file (`paper`, `quick`) or the path given."""
    builtin = _suites() / f"{name_or_path}.yaml"
    if "/" not in str(name_or_path) and builtin.is_file():
        return builtin
    return Path(name_or_path)


def builtin_names() -> list[str]:
    return sorted(p.stem for p in _suites().glob("*.yaml"))


def load_suite(name_or_path: str | Path) -> Suite:
    """Read and check a suite (SuiteError, located, for anything wrong)."""
    path = resolve(name_or_path)
    text = read_text(path, MAX_SUITE_BYTES, SuiteError)
    return parse_suite(text, str(path))


class _Reader:
    def __init__(self, doc: LocatedDocument):
        self.doc = doc

    def fail(self, path: tuple, message: str) -> SuiteError:
        return self.doc.error(path, message, SuiteError)

    def mapping(self, path: tuple, value: Any, required: tuple, optional: tuple = ()) -> dict:
        return self.doc.mapping(path, value, required, optional, SuiteError)

    def text(self, path: tuple, value: Any) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(path, f"expected a non-empty string (got {shown(value)})")
        return value

    def name(self, path: tuple, value: Any) -> str:
        value = self.text(path, value)
        if not _NAME.fullmatch(value):
            raise self.fail(
                path, f"expected a name of letters, digits, '_', '.', '-' (got {shown(value)})"
            )
        return value

    def whole(self, path: tuple, value: Any, low: int, high: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise self.fail(
                path, f"expected a whole number from {low} to {high} (got {shown(value)})"
            )
        return value

    def strings(self, path: tuple, value: Any) -> tuple[str, ...]:
        if not isinstance(value, list):
            raise self.fail(path, f"expected a list of strings (got {shown(value)})")
        return tuple(self.text((*path, i), v) for i, v in enumerate(value))


def parse_suite(text: str, source: str) -> Suite:
    """A suite from its YAML text (read from `source`, named in errors)."""
    doc = located_yaml.parse(text, source, error=SuiteError)
    r = _Reader(doc)
    top = r.mapping((), doc.value, ("suite", "seeds", "generations", "experiments"),
                    ("title", "set"))  # fmt: skip
    name = r.name(("suite",), top["suite"])
    seeds = r.whole(("seeds",), top["seeds"], 1, MAX_SEEDS)
    generations = r.whole(("generations",), top["generations"], 1, 1_000_000)
    shared = r.strings(("set",), top.get("set", []))
    _check_items(r, ("set",), shared, ())
    items = top["experiments"]
    if not isinstance(items, list) or not items:
        raise r.fail(("experiments",), f"expected a non-empty list (got {shown(items)})")
    experiments = []
    for i, item in enumerate(items):
        experiments.append(_experiment(r, ("experiments", i), item, shared))
    ids = [e.id for e in experiments]
    for i, id_ in enumerate(ids):
        if id_ in ids[:i]:
            raise r.fail(("experiments", i, "id"), f"a second experiment {id_!r}")
    suite = Suite(
        name, top.get("title", name), tuple(range(seeds)), generations, shared,
        tuple(experiments), source,
    )  # fmt: skip
    if len(suite.runs()) > MAX_RUNS:
        raise r.fail(("experiments",), f"at most {MAX_RUNS} runs (got {len(suite.runs())})")
    return suite


def _experiment(r: _Reader, path: tuple, value: Any, shared: tuple[str, ...]) -> Experiment:
    body = r.mapping(path, value, ("id", "title", "kinds", "settings", "claims"),
                     ("section", "evaluate"))  # fmt: skip
    id_ = r.name((*path, "id"), body["id"])
    kinds = r.strings((*path, "kinds"), body["kinds"])
    for k, kind in enumerate(kinds):
        if kind not in KINDS:
            raise r.fail((*path, "kinds", k), f"must be one of {', '.join(KINDS)} (got {kind!r})")
    raw = body["settings"]
    if not isinstance(raw, list) or not raw:
        raise r.fail((*path, "settings"), f"expected a non-empty list (got {shown(raw)})")
    settings = []
    for s, item in enumerate(raw):
        where = (*path, "settings", s)
        entry = r.mapping(where, item, ("name",), ("set",))
        setting = Setting(r.name((*where, "name"), entry["name"]),
                          r.strings((*where, "set"), entry.get("set", [])))  # fmt: skip
        if setting.name in [x.name for x in settings]:
            raise r.fail((*where, "name"), f"a second setting {setting.name!r}")
        _check_items(r, (*where, "set"), setting.overrides, shared)
        settings.append(setting)
    claims = []
    names = [s.name for s in settings]
    for c, item in enumerate(_list(r, (*path, "claims"), body["claims"])):
        where = (*path, "claims", c)
        entry = r.mapping(where, item, ("quote", "paper", "rule"), ("section",))
        rule = entry["rule"]
        try:
            check_rule(rule, names, kinds)
        except RuleError as exc:
            raise r.fail((*where, "rule"), str(exc)) from None
        evaluated = body.get("evaluate", [])
        for track in rule.get("tracks", []) if isinstance(rule, dict) else []:
            if track not in evaluated:
                raise r.fail(
                    (*where, "rule", "tracks"),
                    f"{track!r} is not among the experiment's evaluate entries "
                    f"({', '.join(map(str, evaluated)) or 'none'})",
                )
        claims.append(
            Claim(
                r.text((*where, "section"), entry.get("section", body.get("section", "-"))),
                r.text((*where, "quote"), entry["quote"]),
                r.text((*where, "paper"), str(entry["paper"])),
                rule,
            )
        )
    return Experiment(
        id_,
        r.text((*path, "title"), body["title"]),
        r.text((*path, "section"), body.get("section", "-")),
        kinds,
        tuple(settings),
        tuple(claims),
        r.strings((*path, "evaluate"), body.get("evaluate", [])),
    )


def _check_items(r: _Reader, path: tuple, items: tuple[str, ...], shared: tuple[str, ...]) -> None:
    """Each item at `path` is a valid `--set` on its own, and after `shared` they make a valid
    config; the error names the item's place (or the list's, for a rule two items break)."""
    for i, item in enumerate(items):
        try:
            config_from_text(None, None, (*shared, item))
        except ConfigError as exc:
            field_ = ".".join(str(p) for p in exc.path)
            message = f"{field_}: {exc.message}" if field_ else f"{exc.message} (got {item!r})"
            raise r.fail((*path, i), message) from None
    try:
        config_from_text(None, None, (*shared, *items))
    except ConfigError as exc:
        field_ = ".".join(str(p) for p in exc.path)
        raise r.fail(path, f"{field_}: {exc.message}") from None


def _list(r: _Reader, path: tuple, value: Any) -> list:
    if not isinstance(value, list):
        raise r.fail(path, f"expected a list (got {shown(value)})")
    return value
