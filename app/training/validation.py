"""Choosing a run's final driver on tracks it never trained on (`track.validation`).

A run on a set drawn afresh every K generations ends with the best chromosome of its last draw,
which depends on that draw as much as on the run. With `track.validation`, once the run ends,
the best chromosome of every generation (the checkpoint's leaders) drives each validation track
once, and the one that reaches the most goals becomes best.yaml; a tie goes to the later
generation. Each candidate drives as `symnav evaluate` would drive it if it were best.yaml: with
the set-up of its generation's first training track (the sensor range of that track's lane
width) and its training episode's noise seed. The validation tracks are generated from the
run's seed on a stream of their own (agents/seeding.py), so they are neither training tracks
nor the held-out sets' (docs/generalisation.md).

validation.csv keeps every generation's count. It is derived data: a missing, stale or damaged
file is computed again, with the same result.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symnav.agents.episode import Setup, Simulation
from symnav.agents.evaluate import Parent, detach_worker, stop_signals_held
from symnav.app.runs.run_folder import VALIDATION
from symnav.app.setup.track_sets import ValidationSet
from symnav.tracks.infra.atomic_file import write_text_atomic
from symnav.tracks.infra.located_yaml import SourceError
from symnav.tracks.infra.source_file import read_text
from symnav.tracks.infra.typed_reader import TypedReader
from symnav.tracks.model import CarFootprint

VALIDATION_HEADER = ("generation", "driven", "tracks", "mean_progress_fraction")
MAX_VALIDATION_BYTES = 100 * 2**20


@dataclass(frozen=True)
class Candidate:
    """One generation's best: its set-up as best.yaml would hold it, genes and noise seed."""

    generation: int
    setup: Setup
    genes: np.ndarray
    noise: np.random.SeedSequence


@dataclass(frozen=True)
class ValidationRow:
    """How generation `generation`'s best drove the validation set."""

    generation: int
    driven: int  # validation tracks whose goal it reached
    tracks: int
    mean_progress_fraction: float


def drive(
    candidates: list[Candidate],
    validation: ValidationSet,
    footprint: CarFootprint,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> list[ValidationRow]:
    """Every candidate on every validation track, once; one row a candidate, in order.

    Candidates that share a sensor are driven together, as the cars of one simulation. With
    `workers` > 1 the tracks are shared among that many spawned processes (track t to worker
    t mod workers); each track's results are summed in track order, so the rows are the same
    whatever the number of workers."""
    n_tracks = len(validation.loaders())
    workers = max(1, min(workers, n_tracks))
    parts: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    if workers == 1:
        for t in range(n_tracks):
            if progress is not None:
                progress(t, n_tracks)
            parts |= _drive_tracks(candidates, validation, footprint, [t])
    else:
        parent = Parent(os.getpid())
        with stop_signals_held():  # (as the training's pool: workers deaf to Ctrl-C)
            pool = ProcessPoolExecutor(
                max_workers=workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=detach_worker,
                initargs=(parent,),
            )
        try:
            with stop_signals_held():
                futures = [
                    pool.submit(_drive_tracks, candidates, validation, footprint,
                                list(range(w, n_tracks, workers)))
                    for w in range(workers)
                ]  # fmt: skip
            for future in futures:
                parts |= future.result()
                if progress is not None:
                    progress(len(parts), n_tracks)
        finally:
            pool.shutdown(wait=False, cancel_futures=True)
    driven = np.zeros(len(candidates), dtype=np.int64)
    fractions = np.zeros(len(candidates))
    for t in range(n_tracks):  # (in track order: the same sums whatever the workers)
        success, fraction = parts[t]
        driven += success
        fractions += fraction
    return [
        ValidationRow(c.generation, int(driven[k]), n_tracks, float(fractions[k] / n_tracks))
        for k, c in enumerate(candidates)
    ]


def _drive_tracks(
    candidates: list[Candidate],
    validation: ValidationSet,
    footprint: CarFootprint,
    tracks: list[int],
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Track index -> (whether each candidate reached its goal, its progress fraction)."""
    loaders = validation.loaders()
    groups: dict[object, list[int]] = {}
    for k, candidate in enumerate(candidates):
        groups.setdefault(candidate.setup.sensor, []).append(k)
    found = {}
    for t in tracks:
        track = loaders[t][1](footprint)
        success = np.zeros(len(candidates), dtype=np.int64)
        fraction = np.zeros(len(candidates))
        for members in groups.values():
            setup = dataclasses.replace(candidates[members[0]].setup, track=track)
            simulation = Simulation(setup, len(members))
            genes = np.stack([candidates[k].genes for k in members])
            outcome = simulation.run(genes, [candidates[k].noise for k in members])
            total = simulation.total
            for j, k in enumerate(members):
                success[k] = bool(outcome.success[j])
                fraction[k] = float(outcome.progress[j] / total) if total > 0 else 1.0
        found[t] = (success, fraction)
    return found


def pick(rows: list[ValidationRow]) -> ValidationRow:
    """The row of the final driver: the most goals reached; a tie goes to the later generation."""
    if not rows:
        raise ValueError("no generation to choose from")
    return max(rows, key=lambda r: (r.driven, r.generation))


def write_rows(folder: Path, rows: list[ValidationRow]) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(VALIDATION_HEADER)
    for r in rows:
        writer.writerow([r.generation, r.driven, r.tracks, repr(r.mean_progress_fraction)])
    write_text_atomic(folder / VALIDATION, buffer.getvalue())


def read_rows(folder: Path) -> list[ValidationRow] | None:
    """validation.csv's rows, or None when the file is missing or not one this module wrote
    (it is then computed again)."""
    path = folder / VALIDATION
    if not path.is_file():
        return None
    try:
        lines = read_text(path, MAX_VALIDATION_BYTES).splitlines()
    except (OSError, SourceError):
        return None
    if not lines or lines[0] != ",".join(VALIDATION_HEADER):
        return None
    rows = []
    for number, line in enumerate(lines[1:], start=1):
        cells = line.split(",")
        if len(cells) != len(VALIDATION_HEADER):
            return None
        try:
            row = _row(str(path), number + 1, cells)
        except SourceError:
            return None
        if row.generation != number or not 0 <= row.driven <= row.tracks:
            return None
        rows.append(row)
    return rows


def _row(source: str, line: int, cells: list[str]) -> ValidationRow:
    """The row of validation.csv's line `line`, each cell checked (SourceError otherwise)."""
    r = TypedReader(lambda path, message: SourceError(source, line, 1, path, message))
    generation, driven, tracks = (
        r.whole_cell((name,), cell) for name, cell in zip(VALIDATION_HEADER[:3], cells)
    )
    fraction = r.number_cell((VALIDATION_HEADER[3],), cells[3])
    return ValidationRow(generation, driven, tracks, fraction)
