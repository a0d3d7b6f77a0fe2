"""`symnav compare`: generations to success over seeds, for several network kinds.

The paper's y-axis ("generations to success", Figs. 7, 8, 18-20 and 25): each (kind, seed)
is one full training run in its own folder under OUT; the table lists the generation of the
first success, or `>N` when a run never succeeded within N generations.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import statistics
import sys
from pathlib import Path

from symnav.app.config import Config, load_config
from symnav.app.run_folder import read_history
from symnav.app.train import (
    Reporter,
    Trainer,
    TrainingError,
    continue_run,
    lock_run_folder,
    run_track,
    start_run,
    with_absolute_track,
)
from symnav.tracks.atomic_file import leftover_temporaries, write_text_atomic

MAX_SEEDS = 10_000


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
            seeds = list(range(lo, min(hi, lo + MAX_SEEDS) + 1))
        else:
            seeds = list(range(min(int(text), MAX_SEEDS + 1)))
    except ValueError:
        raise ValueError(rule) from None
    if not seeds or min(seeds) < 0:
        raise ValueError(rule)
    if len(seeds) > MAX_SEEDS:
        raise ValueError(f"at most {MAX_SEEDS} seeds (got {text!r})")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"each seed at most once (got {text!r})")
    return seeds


def first_success(folder: Path) -> int | None:
    return next((r.generation for r in read_history(folder / "history.csv") if r.success), None)


def _same_experiment(a: Config, b: Config) -> bool:
    """Equal but for what may change on --resume (generations, workers, recording)."""
    return (
        dataclasses.replace(
            a,
            run=dataclasses.replace(
                a.run,
                **{
                    key: getattr(b.run, key)
                    for key in (
                        "generations",
                        "workers",
                        "record",
                        "record_every",
                        "stop_on_success",
                    )
                },
            ),
        )
        == b
    )


def run_or_continue(config: Config, folder: Path, reporter: Reporter) -> int:
    """Train in `folder`: from generation 1, or on from its checkpoint when an earlier call
    left the same experiment there; a folder holding another experiment is an error. The
    folder is locked while it trains (two commands never train it at once), and temporary
    files a killed process left are removed first."""
    fresh = not (folder / "config.yaml").is_file()
    trainer = Trainer(config, None, folder, reporter) if fresh else None  # checks the set-up
    folder.mkdir(parents=True, exist_ok=True)
    lock = lock_run_folder(folder)
    try:
        for leftover in leftover_temporaries(folder):
            leftover.unlink(missing_ok=True)
        if trainer is not None:
            return start_run(trainer, folder)
        if not _same_experiment(load_config(folder / "config.yaml"), config):
            raise TrainingError(
                f"{folder} holds a run of another configuration; remove it or choose another --out"
            )
        track = None if config.track.names else run_track(config, folder)
        return continue_run(Trainer(config, track, folder, reporter))
    finally:
        lock.release()


def compare(
    kinds: list[str],
    seeds: list[int],
    *,
    generations: int = 100,
    config_path: Path | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    track: str | None = None,
    workers: int | None = None,
    out: Path = Path("runs/compare"),
    quiet: bool = False,
) -> int:
    """Train every (kind, seed) in its folder under `out` (reusing finished runs), write
    compare.csv and print the table; returns an exit status."""
    quiet_reporter = Reporter(quiet=True)
    say = Reporter(quiet=quiet)
    rows: list[tuple[str, int, int | None, int]] = []
    out.mkdir(parents=True, exist_ok=True)
    for kind in kinds:
        for seed in seeds:
            folder = out / f"{kind}-seed{seed}"
            items = [
                *overrides,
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
            ran = len(read_history(folder / "history.csv"))
            found = first_success(folder)
            rows.append((kind, seed, found, ran))
            say.line(
                f"{kind:>13} seed {seed:>3}: "
                + (f"success at generation {found}" if found else f"no success in {ran}")
            )
    table = io.StringIO()
    writer = csv.writer(table, lineterminator="\n")
    writer.writerow(["kind", "seed", "generations_to_success", "generations_run"])
    for kind, seed, found, ran in rows:
        writer.writerow([kind, seed, found if found else "", ran])
    write_text_atomic(out / "compare.csv", table.getvalue())
    print("| kind | seeds | generations to success (each seed) | median |")
    print("|---|---|---|---|")
    for kind in kinds:
        found = [f for k, _, f, _ in rows if k == kind]
        cells = ", ".join(str(f) if f else f">{generations}" for f in found)
        solved = [f for f in found if f]
        median = statistics.median(solved) if len(solved) == len(found) else "n/a"
        print(f"| {kind} | {len(found)} | {cells} | {median} |")
    sys.stdout.flush()
    return 0
