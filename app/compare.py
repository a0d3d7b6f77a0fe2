"""`symnav compare`: generations to success over seeds, for several network kinds.

The paper's y-axis ("generations to success", figures 8, 9, 14, 25-27): each (kind, seed)
is one full training run in its own folder under OUT; the table lists the generation of the
first success, or `>N` when a run never succeeded within N generations.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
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
    start_run,
    with_absolute_track,
)
from symnav.tracks.atomic_file import write_text_atomic


def _seeds(text: str) -> list[int]:
    """`5` -> 0..4; `3-7` -> 3..7; `1,4,9` -> those."""
    if "," in text:
        return [int(t) for t in text.split(",")]
    if "-" in text:
        lo, hi = (int(t) for t in text.split("-"))
        return list(range(lo, hi + 1))
    return list(range(int(text)))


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


def _run_or_continue(config: Config, folder: Path, reporter: Reporter) -> int:
    """Train in `folder`: from generation 1, or on from its checkpoint when an earlier call
    left the same experiment there; a folder holding another experiment is an error."""
    trainer = Trainer(config, folder, reporter)
    if not (folder / "config.yaml").is_file():
        folder.mkdir(parents=True, exist_ok=True)
        return start_run(trainer, folder)
    if not _same_experiment(load_config(folder / "config.yaml"), config):
        raise TrainingError(
            f"{folder} holds a run of another configuration; remove it or choose another --out"
        )
    return continue_run(trainer)


def run(args: argparse.Namespace) -> int:
    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    seeds = _seeds(args.seeds)
    quiet = Reporter(quiet=True)
    say = Reporter(quiet=args.quiet)
    rows: list[tuple[str, int, int | None, int]] = []
    args.out.mkdir(parents=True, exist_ok=True)
    for kind in kinds:
        for seed in seeds:
            folder = args.out / f"{kind}-seed{seed}"
            overrides = [
                *args.set,
                f"network.kind={kind}",
                f"run.seed={seed}",
                f"run.generations={args.generations}",
                "run.record=false",
            ]
            if args.track:
                overrides.append(f"track.name={args.track}")
            if args.workers is not None:
                overrides.append(f"run.workers={args.workers}")
            config = with_absolute_track(load_config(args.config, overrides))
            try:
                status = _run_or_continue(config, folder, quiet)
            except TrainingError as exc:
                print(f"symnav compare: {exc}", file=sys.stderr)
                return 2
            if status != 0:
                return status
            generations = len(read_history(folder / "history.csv"))
            found = first_success(folder)
            rows.append((kind, seed, found, generations))
            say.line(
                f"{kind:>13} seed {seed:>3}: "
                + (f"success at generation {found}" if found else f"no success in {generations}")
            )
    table = io.StringIO()
    writer = csv.writer(table, lineterminator="\n")
    writer.writerow(["kind", "seed", "generations_to_success", "generations_run"])
    for kind, seed, found, generations in rows:
        writer.writerow([kind, seed, found if found else "", generations])
    write_text_atomic(args.out / "compare.csv", table.getvalue())
    print("| kind | seeds | generations to success (each seed) | median |")
    print("|---|---|---|---|")
    for kind in kinds:
        found = [f for k, _, f, _ in rows if k == kind]
        cells = ", ".join(str(f) if f else f">{args.generations}" for f in found)
        solved = [f for f in found if f]
        median = statistics.median(solved) if len(solved) == len(found) else "n/a"
        print(f"| {kind} | {len(found)} | {cells} | {median} |")
    sys.stdout.flush()
    return 0
