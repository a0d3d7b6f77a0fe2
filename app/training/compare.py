"""`symnav compare`: generations to success over seeds, for several optimisers and network kinds.

The paper's y-axis ("generations to success", Figs. 7, 8, 18-20 and 25): each (optimiser, kind,
seed) is one full training run in its own folder under OUT (`KIND-seedS` for the GA, as before
optimisers were compared; `OPTIMIZER-KIND-seedS` for another); the table lists the generation
of the first success, or `>N` when a run never succeeded within N generations, and what the
generations up to it cost: training seconds (history.csv's `seconds`, start-up and recording
left out) and car-ticks (its `car_ticks`).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

from symnav.app.runs import crash_report, history
from symnav.app.runs.history import read_history
from symnav.app.runs.run_folder import CONFIG, HISTORY
from symnav.app.setup.config import load_config, load_run_config
from symnav.app.setup.sections import Config
from symnav.app.training.folders import (
    RESUMABLE,
    continue_run,
    lock_run_folder,
    run_track,
    start_run,
    with_absolute_track,
)
from symnav.app.training.reporter import Reporter
from symnav.app.training.train import Trainer, TrainingError
from symnav.tracks import builtin
from symnav.tracks.infra.atomic_file import leftover_temporaries, write_text_atomic

MAX_COMPARE_SEEDS = 10_000  # seeds one `symnav compare` runs (a suite's have MAX_SUITE_SEEDS)


def parse_seeds(text: str) -> list[int]:
    """`5` -> 0..4; `3-7` -> 3..7; `1,4,9` -> those. Raises ValueError with the rule broken."""
    rule = f"expected N (seeds 0..N-1), A-B or a comma list of seeds >= 0 (got {text!r})"
    try:
        if "," in text:
            seeds = [int(t) for t in text.split(",")]
        elif "-" in text.strip().lstrip("-"):
            lo, hi = (int(t) for t in text.split("-"))
            if hi < lo:
                raise ValueError(rule)
            seeds = list(range(lo, min(hi, lo + MAX_COMPARE_SEEDS) + 1))
        else:
            seeds = list(range(min(int(text), MAX_COMPARE_SEEDS + 1)))
    except ValueError:
        raise ValueError(rule) from None
    if not seeds or min(seeds) < 0:
        raise ValueError(rule)
    if len(seeds) > MAX_COMPARE_SEEDS:
        raise ValueError(f"at most {MAX_COMPARE_SEEDS} seeds (got {text!r})")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"each seed at most once (got {text!r})")
    return seeds


def first_success(folder: Path) -> int | None:
    """The first successful generation of the run in `folder` (history.first_success)."""
    return history.first_success(read_history(folder / HISTORY))


@dataclass(frozen=True)
class Result:
    """One run's row of compare.csv: generations to success (None: none within `ran`), and
    the training seconds and car-ticks of generations 1..success (of all `ran` without one;
    car-ticks None when an older symnav wrote part of the history)."""

    track: str
    optimizer: str
    kind: str
    seed: int
    found: int | None
    ran: int
    seconds: float
    car_ticks: int | None

    @classmethod
    def of(cls, folder: Path, track: str, optimizer: str, kind: str, seed: int) -> Result:
        rows = read_history(folder / HISTORY)
        found = history.first_success(rows)
        spent = rows[: found or len(rows)]
        ticks = [r.car_ticks for r in spent]
        return cls(
            track,
            optimizer,
            kind,
            seed,
            found,
            len(rows),
            sum(r.seconds for r in spent),
            None if None in ticks else sum(t for t in ticks if t is not None),
        )

    def as_csv(self) -> list[object]:
        return [
            self.track,
            self.optimizer,
            self.kind,
            self.seed,
            self.found or "",
            self.ran,
            f"{self.seconds:.3f}",
            "" if self.car_ticks is None else self.car_ticks,
        ]


CSV_HEADER = (
    "track",
    "optimizer",
    "kind",
    "seed",
    "generations_to_success",
    "generations_run",
    "seconds",
    "car_ticks",
)


def track_label(config: Config) -> str:
    """The tracks a config trains on, short: built-in names as they are, files by name."""
    names = config.track.names or (config.track.name,)
    return ", ".join(n if builtin.is_builtin(n) else Path(n).name for n in names)


def run_folder_name(optimizer: str, kind: str, seed: int) -> str:
    """`KIND-seedS` for the GA (the names before optimisers were compared), else
    `OPTIMIZER-KIND-seedS`."""
    return f"{kind}-seed{seed}" if optimizer == "ga" else f"{optimizer}-{kind}-seed{seed}"


def _without_ignored(config: Config, saved: Config) -> Config:
    """`config` with `saved`'s values of the settings neither run reads, so that the folder's
    run is the same experiment: the optimizer's when both train with the GA (optimizer.sigma0
    is CMA-ES's), the bearing's when neither sees the goal bearing (sensor.bearing and
    bearing_gain, whose defaults changed)."""
    if config.optimizer.kind == saved.optimizer.kind == "ga":
        config = dataclasses.replace(config, optimizer=saved.optimizer)
    if not (config.sensor.goal_bearing or saved.sensor.goal_bearing):
        sensor = dataclasses.replace(
            config.sensor, bearing=saved.sensor.bearing, bearing_gain=saved.sensor.bearing_gain
        )
        config = dataclasses.replace(config, sensor=sensor)
    return config


def _same_experiment(a: Config, b: Config) -> bool:
    """Equal but for what may change on --resume (folders.RESUMABLE: generations, workers,
    recording, the stop rules)."""
    kept = {key.split(".", 1)[1]: getattr(b.run, key.split(".", 1)[1])
            for key in RESUMABLE if key.startswith("run.")}  # fmt: skip
    return dataclasses.replace(a, run=dataclasses.replace(a.run, **kept)) == b


def run_or_continue(config: Config, folder: Path, reporter: Reporter) -> int:
    """Train in `folder`: from generation 1, or on from its checkpoint when an earlier call
    left the same experiment there; a folder holding another experiment is an error. The
    folder is locked while it trains (two commands never train it at once), and temporary
    files a killed process left are removed first."""
    fresh = not (folder / CONFIG).is_file()
    trainer = Trainer(config, None, folder, reporter) if fresh else None  # checks the set-up
    folder.mkdir(parents=True, exist_ok=True)
    lock = lock_run_folder(folder)
    try:
        for leftover in leftover_temporaries(folder):
            leftover.unlink(missing_ok=True)
        if trainer is not None:
            return start_run(trainer)
        saved = load_run_config(folder / CONFIG)
        config = _without_ignored(config, saved)
        if not _same_experiment(saved, config):
            raise TrainingError(
                f"{folder} holds a run of another configuration; remove it or choose another --out"
            )
        track = None if config.track.names else run_track(config, folder)
        return continue_run(Trainer(config, track, folder, reporter))
    finally:
        lock.release()
        crash_report.set_run_folder(None)  # (start_run and continue_run named the folder)


def compare(
    kinds: list[str],
    seeds: list[int],
    *,
    optimizers: list[str] | tuple[str, ...] = ("ga",),
    generations: int = 100,
    config_path: Path | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    track: str | None = None,
    workers: int | None = None,
    out: Path = Path("runs/compare"),
    quiet: bool = False,
) -> int:
    """Train every (optimizer, kind, seed) in its folder under `out` (reusing finished runs),
    write compare.csv and print the table; returns an exit status."""
    quiet_reporter = Reporter(quiet=True)
    say = Reporter(quiet=quiet)
    results: list[Result] = []
    out.mkdir(parents=True, exist_ok=True)
    for optimizer in optimizers:
        for kind in kinds:
            for seed in seeds:
                folder = out / run_folder_name(optimizer, kind, seed)
                items = [
                    *overrides,
                    f"optimizer.kind={optimizer}",
                    f"network.kind={kind}",
                    f"run.seed={seed}",
                    f"run.generations={generations}",
                    "run.record=false",
                ]
                if track:
                    items.append(f"track.name={json.dumps(track)}")
                if workers is not None:
                    items.append(f"run.workers={workers}")
                config = with_absolute_track(load_config(config_path, items))
                try:
                    status = run_or_continue(config, folder, quiet_reporter)
                except TrainingError as exc:
                    print(f"symnav compare: {exc}", file=sys.stderr)
                    return 2
                if status != 0:
                    return status
                result = Result.of(folder, track_label(config), optimizer, kind, seed)
                results.append(result)
                say.line(
                    f"{optimizer:>5} {kind:>13} seed {seed:>3}: "
                    + (
                        f"success at generation {result.found}"
                        if result.found
                        else f"no success in {result.ran}"
                    )
                    + f" ({result.seconds:.1f} s)"
                )
    table = io.StringIO()
    writer = csv.writer(table, lineterminator="\n")
    writer.writerow(CSV_HEADER)
    writer.writerows(r.as_csv() for r in results)
    write_text_atomic(out / "compare.csv", table.getvalue())
    print(markdown_table(results, generations))
    sys.stdout.flush()
    return 0


def markdown_table(results: list[Result], generations: int) -> str:
    """One row per (optimizer, kind): its track, each seed's generations to success, their
    median, and the median training seconds and car-ticks to success (n/a unless every seed
    succeeded)."""
    lines = [
        "| track | optimizer | kind | seeds | generations to success (each seed) | median "
        "| median seconds | median car-ticks |",
        "|---|---|---|---|---|---:|---:|---:|",
    ]
    groups: dict[tuple[str, str, str], list[Result]] = {}
    for r in results:
        groups.setdefault((r.track, r.optimizer, r.kind), []).append(r)
    for (track, optimizer, kind), rows in groups.items():
        cells = ", ".join(str(r.found) if r.found else f">{generations}" for r in rows)
        solved = all(r.found for r in rows)
        ticks = [r.car_ticks for r in rows]
        median = statistics.median(r.found for r in rows) if solved else "n/a"
        seconds = f"{statistics.median(r.seconds for r in rows):.1f}" if solved else "n/a"
        car_ticks = (
            f"{statistics.median(t for t in ticks if t is not None):,.0f}"
            if solved and None not in ticks
            else "n/a"
        )
        lines.append(
            f"| {track} | {optimizer} | {kind} | {len(rows)} | {cells} | {median} | {seconds} "
            f"| {car_ticks} |"
        )
    return "\n".join(lines)
