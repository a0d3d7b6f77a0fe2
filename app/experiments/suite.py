"""An experiment suite, as data: `assets/suites/NAME.yaml` or any YAML file of that form.

A suite names its seeds and generation limit, `--set` items every run shares, and a list of
experiments. Each experiment is a list of settings (a name and `--set` items), the network
kinds it trains, optionally tracks to drive each run's best on afterwards (`evaluate`), and
the paper's claims it tests, each with the rule (app/experiments/verdicts.py) that gives its
verdict::

    suite: quick
    title: symnav reproduction, quick suite
    seeds: 2                      # seeds 0..N-1
    generations: 20               # at most this many generations a run (default: config's)
    config: all-terrain           # optional: the config file (or shipped one) runs start from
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

Where the paper is ambiguous, a suite names each plausible reading of it, and an experiment
lists the readings it also runs (docs/method.md, "Readings")::

    readings:
      - id: straight_distance
        title: distance from the start in a straight line
        quote: "distance is measured from the track's starting point"   # the paper's words
        literal: true            # closer to the paper's words than the suite's own settings
        set: [episode.progress=straight]
        kinds: [unconstrained]   # optional: only these kinds change (others: default's runs)
        settings: [map6]         # optional: only these settings change
    experiments:
      - id: exp1
        readings: [straight_distance]

An experiment always runs the suite's own settings too: the reading `default`.

An experiment with `curve: LABEL` draws, in the report, each `evaluate` entry's held-out
success against its settings' `x` (a number each setting then gives, such as the size of the
training set), one line per entry and kind::

      - id: generalisation
        curve: training tracks
        evaluate: ["generated:20", "generated:20,lane_widths=69-72"]
        settings:
          - {name: n1, x: 1, set: ["track.names=[generated:1]"]}

Every run is one folder, `runs/EXPERIMENT/READING/SETTING/KIND/seed-S`, trained with the
suite's `set`, then the experiment's, the setting's and the reading's, then `network.kind`,
`run.seed`, `run.generations`, one worker and no recording. A setting or kind a reading
leaves alone (outside its `settings` and `kinds`) is not trained again: the reading's verdicts
use the default's runs there. A suite is checked whole before any run starts: every key,
every `--set` item (each run's config is built), every rule, every reading.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

from symnav.app.setup.config import (
    load_config,
)
from symnav.tracks.infra.located_yaml import SourceError
from symnav.tracks.infra.suggest import did_you_mean

MAX_SUITE_SEEDS = 100  # seeds of a suite, and `reproduce --seeds` (compare's: MAX_COMPARE_SEEDS)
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
    x: float | None = None  # where a curve experiment draws it (e.g. the training set's size)


DEFAULT = "default"
"""The reading of a suite's own settings, which every experiment runs."""


@dataclass(frozen=True)
class Reading:
    """One plausible reading of the paper where it is ambiguous: the `--set` items that make
    it, and which settings and kinds it changes (empty: all)."""

    id: str
    title: str
    quote: str  # the paper's ambiguous words
    overrides: tuple[str, ...]
    literal: bool = False  # closer to the paper's words than the suite's own settings
    settings: tuple[str, ...] = ()
    kinds: tuple[str, ...] = ()

    def changes(self, setting: str, kind: str) -> bool:
        """True when this reading trains (setting, kind) anew; else its default's runs count."""
        return (not self.settings or setting in self.settings) and (
            not self.kinds or kind in self.kinds
        )


DEFAULT_READING = Reading(DEFAULT, "the suite's own settings", "", ())


@dataclass(frozen=True)
class Experiment:
    id: str
    title: str
    section: str
    kinds: tuple[str, ...]
    settings: tuple[Setting, ...]
    claims: tuple[Claim, ...]
    evaluate: tuple[str, ...] = ()  # tracks (or sets) each run's best drives after training
    overrides: tuple[str, ...] = ()  # every run of the experiment, after the suite's
    readings: tuple[str, ...] = ()  # the readings it runs besides `default`
    curve: str = ""  # the x axis' label: held-out success drawn against each setting's x


@dataclass(frozen=True)
class RunSpec:
    """One training run of a suite: where it lives and the `--set` items that make it."""

    experiment: str
    setting: str
    kind: str
    seed: int
    folder: str  # relative to the suite's output folder
    overrides: tuple[str, ...]
    reading: str = DEFAULT
    config: str | None = None  # the suite's config, which the overrides follow

    def load(self):
        """The run's config: the suite's config file (or the defaults), then its overrides."""
        return load_config(self.config, self.overrides)


def run_folder(experiment: str, reading: str, setting: str, kind: str, seed: int) -> str:
    """A run's folder, relative to the suite's output folder."""
    return f"runs/{experiment}/{reading}/{setting}/{kind}/seed-{seed}"


@dataclass(frozen=True)
class Suite:
    name: str
    title: str
    seeds: tuple[int, ...]
    generations: int
    overrides: tuple[str, ...]
    experiments: tuple[Experiment, ...]
    source: str
    readings: tuple[Reading, ...] = ()  # every reading the suite defines (not `default`)
    chosen: tuple[str, ...] | None = None  # the readings to run; None: all
    config: str | None = None  # the config file (or shipped name) every run starts from

    def reading(self, id_: str) -> Reading:
        if id_ == DEFAULT:
            return DEFAULT_READING
        return next(r for r in self.readings if r.id == id_)

    def readings_of(self, exp: Experiment) -> list[Reading]:
        """The readings `exp` runs, `default` first, as chosen (`with_readings`)."""
        ids = [i for i in exp.readings if self.chosen is None or i in self.chosen]
        return [DEFAULT_READING, *(self.reading(i) for i in ids)]

    def runs(self) -> list[RunSpec]:
        """Every run, experiment by experiment, reading by reading (`default` first), setting
        by setting, kind by kind, seed by seed."""
        specs = []
        for exp in self.experiments:
            for reading in self.readings_of(exp):
                for setting in exp.settings:
                    for kind in exp.kinds:
                        if not reading.changes(setting.name, kind):
                            continue
                        for seed in self.seeds:
                            specs.append(
                                RunSpec(
                                    exp.id,
                                    setting.name,
                                    kind,
                                    seed,
                                    run_folder(exp.id, reading.id, setting.name, kind, seed),
                                    run_overrides(self, exp, setting, kind, seed, reading),
                                    reading.id,
                                    self.config,
                                )
                            )
        return specs

    def experiment(self, id_: str) -> Experiment:
        return next(e for e in self.experiments if e.id == id_)

    def with_readings(self, choice: str) -> Suite:
        """The suite running the readings `choice` names: `default` (the suite's own settings
        alone), `all`, or a comma-separated list of reading ids (with `default`, always run);
        SuiteError naming an unknown id."""
        if choice == "all":
            return dataclasses.replace(self, chosen=None)
        ids = [i.strip() for i in choice.split(",")]
        known = [DEFAULT, *(r.id for r in self.readings)]
        for id_ in ids:
            if id_ not in known:
                raise SuiteError(
                    self.source, 0, 0, ("readings",),
                    f"no reading {id_!r}{did_you_mean(id_, [*known, 'all'])} (the suite has "
                    f"{', '.join(known)}, or all)",
                )  # fmt: skip
        return dataclasses.replace(self, chosen=tuple(i for i in ids if i != DEFAULT))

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
        return dataclasses.replace(self, experiments=kept)

    def with_seeds(self, n: int) -> Suite:
        return dataclasses.replace(self, seeds=tuple(range(n)))


def run_overrides(
    suite: Suite,
    exp: Experiment,
    setting: Setting,
    kind: str,
    seed: int,
    reading: Reading = DEFAULT_READING,
) -> tuple[str, ...]:
    """The `--set` items of one run: the suite's, the experiment's, the setting's, the
    reading's, then what the run is."""
    return (
        *suite.overrides,
        *exp.overrides,
        *setting.overrides,
        *reading.overrides,
        f"network.kind={kind}",
        f"run.seed={seed}",
        f"run.generations={suite.generations}",
        "run.workers=1",
        "run.record=false",
    )
