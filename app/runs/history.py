"""history.csv and per_track.csv: one row a generation (and a track), written atomically, read
back with every value checked (RunFileError names the file, line and field)."""

from __future__ import annotations

import csv
import io
import itertools
import os
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symnav.agents.ga import best_index, sanitize_fitness
from symnav.agents.set_fitness import SetOutcome
from symnav.app.runs.run_folder import (
    RunFileError,
)
from symnav.tracks.infra.atomic_file import (
    write_text_atomic,
)
from symnav.tracks.infra.located_yaml import FieldPath, shown
from symnav.tracks.infra.source_file import read_text
from symnav.tracks.infra.typed_reader import TypedReader

HISTORY_HEADER = (
    "generation",
    "best_fitness",
    "mean_fitness",
    "median_fitness",
    "best_progress",
    "success",
    "success_rate",
    "car_ticks",
    "seconds",
)


OLDER_HEADERS = (
    tuple(c for c in HISTORY_HEADER if c != "success_rate"),
    tuple(c for c in HISTORY_HEADER if c not in ("success_rate", "car_ticks")),
)
"""history.csv as symnav wrote it before success_rate, and before car_ticks: still read, the
missing columns None."""


MAX_HISTORY_BYTES = 200 * 2**20


@dataclass(frozen=True)
class HistoryRow:
    generation: int
    best_fitness: float  # [px^2/tick]
    mean_fitness: float  # [px^2/tick]
    median_fitness: float  # [px^2/tick]
    best_progress: float  # [1] fraction of the track reached by the generation's best car
    success: bool  # by agents/success.py's rule: confirmed on fresh draws with a noisy sensor
    seconds: float  # [s] wall time of the generation
    car_ticks: int | None = None
    """[ticks] simulated in the generation, summed over its cars and tracks (its compute
    budget); None for a generation an older symnav wrote, empty in the file."""
    success_rate: float | None = None
    """[1] the share of the confirming drives of the generation's best that reached the goal
    (the lowest over the tracks), 1 or 0 with an exact sensor or without confirmation; None
    for a generation an older symnav wrote, empty in the file."""

    def as_csv(self) -> list[str]:
        return [
            str(self.generation),
            repr(self.best_fitness),
            repr(self.mean_fitness),
            repr(self.median_fitness),
            repr(self.best_progress),
            str(int(self.success)),
            "" if self.success_rate is None else repr(self.success_rate),
            "" if self.car_ticks is None else str(self.car_ticks),
            f"{self.seconds:.3f}",
        ]


def _write_csv(path: Path, header: tuple[str, ...], rows: list) -> None:
    """A header line, then each row's `as_csv()`, written atomically."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(row.as_csv() for row in rows)
    write_text_atomic(path, buffer.getvalue())


def write_history(path: Path, rows: list[HistoryRow]) -> None:
    _write_csv(path, HISTORY_HEADER, rows)


def read_history(path: str | os.PathLike) -> list[HistoryRow]:
    """Read history.csv: the header HISTORY_HEADER, then one row a generation, 1, 2, 3, ...

    A row holds 9 comma-separated values: a whole generation, finite numbers, success 0 or 1,
    success_rate (a number from 0 to 1, or empty when unknown), car_ticks (a whole number, or
    empty when unknown) and seconds >= 0. Anything else raises `RunFileError` at its line and
    column; a file with only the header holds no rows. A file with one of OLDER_HEADERS reads
    with the missing columns None.
    """
    source = str(path)
    text = read_text(path, MAX_HISTORY_BYTES, RunFileError)
    header = ",".join(HISTORY_HEADER)
    if not text:
        raise RunFileError(source, 0, 0, (), f"is empty; expected the header line {header}")
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()
    columns = {",".join(h): h for h in (HISTORY_HEADER, *OLDER_HEADERS)}
    names = columns.get(lines[0].removesuffix("\r"))
    if names is None:
        raise RunFileError(
            source, 1, 1, (), f"expected the header line {header} (got {shown(lines[0])})"
        )
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        values = line.removesuffix("\r").split(",")
        if len(values) != len(names):
            raise RunFileError(
                source,
                number,
                1,
                (),
                f"expected {len(names)} comma-separated values, {','.join(names)} "
                f"(got {len(values)}: {shown(line)})",
            )
        for k, column in enumerate(HISTORY_HEADER):
            if column not in names:
                values.insert(k, "")
        row = _history_row(source, number, values)
        expected = len(rows) + 1
        if row.generation != expected:
            after = "the first generation" if expected == 1 else "the next generation"
            raise RunFileError(
                source, number, 1, ("generation",), f"expected {expected}, {after} "
                f"(got {row.generation}; generations run 1, 2, 3, ... without a gap or repeat)"
            )  # fmt: skip
        rows.append(row)
    return rows


def _history_row(source: str, number: int, values: list[str]) -> HistoryRow:
    """One data row of history.csv (line `number`), each value checked."""
    columns = list(itertools.accumulate((len(v) + 1 for v in values), initial=1))

    def fail(path: FieldPath, message: str) -> RunFileError:
        return RunFileError(source, number, columns[HISTORY_HEADER.index(path[0])], path, message)

    r = TypedReader(fail)
    cell = dict(zip(HISTORY_HEADER, values))
    generation = r.whole_cell(("generation",), cell["generation"], minimum=0)
    numbers = [
        r.number_cell((name,), cell[name])
        for name in ("best_fitness", "mean_fitness", "median_fitness", "best_progress")
    ]
    seconds = r.number_cell(("seconds",), cell["seconds"], minimum=0, unit=" [s]")
    success = r.flag_cell(("success",), cell["success"])
    rate = None
    if cell["success_rate"]:
        rate = r.number_cell(("success_rate",), cell["success_rate"], minimum=0, maximum=1)
    car_ticks = None
    if cell["car_ticks"]:
        car_ticks = r.whole_cell(("car_ticks",), cell["car_ticks"], minimum=0)
    return HistoryRow(generation, *numbers, success, seconds, car_ticks, rate)


PER_TRACK_HEADER = ("generation", "track", "best_progress", "leader_progress", "leader_success")


@dataclass(frozen=True)
class PerTrackRow:
    """One training track in one generation."""

    generation: int
    track: str  # the track's name
    best_progress: float  # [1] the best progress fraction any chromosome reached there
    leader_progress: float  # [1] the progress fraction of the generation's best chromosome
    leader_success: bool  # whether that chromosome reached the goal there

    def as_csv(self) -> list[str]:
        return [
            str(self.generation),
            self.track,
            repr(self.best_progress),
            repr(self.leader_progress),
            str(int(self.leader_success)),
        ]


def write_per_track(path: Path, rows: list[PerTrackRow]) -> None:
    _write_csv(path, PER_TRACK_HEADER, rows)


def read_per_track(
    path: str | os.PathLike, tracks: Collection[str] | None = None
) -> list[PerTrackRow]:
    """Read per_track.csv: the header PER_TRACK_HEADER, then rows of generations 1, 2, ...
    (several a generation, none going back), each of one of `tracks` when given (a run's
    that trains on the same tracks every generation); anything else raises `RunFileError`
    at its line."""
    source = str(path)
    text = read_text(path, MAX_HISTORY_BYTES, RunFileError)
    header = ",".join(PER_TRACK_HEADER)
    lines = list(csv.reader(io.StringIO(text)))
    if not lines or lines[0] != list(PER_TRACK_HEADER):
        got = shown(",".join(lines[0])) if lines else "nothing"
        raise RunFileError(source, 1, 1, (), f"expected the header line {header} (got {got})")
    rows: list[PerTrackRow] = []
    seen: set[str] = set()
    for number, values in enumerate(lines[1:], start=2):

        def fail(path: FieldPath, message: str, number: int = number) -> RunFileError:
            return RunFileError(source, number, 1, path, message)

        if len(values) != len(PER_TRACK_HEADER):
            raise RunFileError(
                source, number, 1, (), f"expected {len(PER_TRACK_HEADER)} values, {header} "
                f"(got {len(values)})"
            )  # fmt: skip
        r = TypedReader(fail)
        generation = r.whole_cell(("generation",), values[0], minimum=1)
        if rows and generation < rows[-1].generation:
            raise fail(("generation",), f"goes back to {generation} after {rows[-1].generation}")
        if not rows or generation != rows[-1].generation:
            seen = set()  # the tracks of this generation so far
        if values[1] in seen:
            raise fail(
                ("track",), f"a second row of generation {generation} for {shown(values[1])}"
            )
        seen.add(values[1])
        if tracks is not None and values[1] not in tracks:
            listed = ", ".join(sorted(tracks))
            raise fail(
                ("track",), f"not a track this run trains on ({listed}; got {shown(values[1])})"
            )
        fractions = [
            r.number_cell((name,), value, minimum=0)
            for name, value in zip(PER_TRACK_HEADER[2:4], values[2:4])
        ]
        success = r.flag_cell(("leader_success",), values[4])
        rows.append(PerTrackRow(generation, values[1], *fractions, success))
    return rows


def first_success(history: Sequence[HistoryRow]) -> int | None:
    """The first generation whose best reached the goal (its success rule: on every track, and
    with a noisy sensor on enough fresh noise draws), or None."""
    return next((row.generation for row in history if row.success), None)


def car_ticks_spent(history: Sequence[HistoryRow]) -> int:
    """The car-ticks of every generation of `history`, summed (a row an older symnav wrote
    without them counts 0): what `run.car_tick_budget` is compared with."""
    return sum(row.car_ticks or 0 for row in history)


def summarise(
    generation: int, outcome: SetOutcome, seconds: float, success: bool, rate: float
) -> HistoryRow:
    """history.csv's row: the fitness is the set's, best_progress the best chromosome's mean
    progress fraction over the tracks; `success` and its `rate` as agents/success.py's rule
    found them (Trainer._success)."""
    best = best_index(outcome.fitness)
    return HistoryRow(
        generation=generation,
        best_fitness=float(sanitize_fitness(outcome.fitness)[best]),
        mean_fitness=float(np.mean(outcome.fitness)),
        median_fitness=float(np.median(outcome.fitness)),
        best_progress=float(outcome.mean_fraction[best]),
        success=success,
        seconds=seconds,
        car_ticks=sum(int(np.sum(track.ticks)) for track in outcome.tracks),
        success_rate=rate,
    )


def per_track_rows(generation: int, outcome: SetOutcome, names: list[str]) -> list[PerTrackRow]:
    """per_track.csv's rows of one generation: each track's best progress fraction, and the
    generation's best chromosome's there."""
    leader = best_index(outcome.fitness)
    return [
        PerTrackRow(
            generation,
            name,
            float(outcome.fractions[:, t].max()),
            float(outcome.fractions[leader, t]),
            bool(outcome.tracks[t].success[leader]),
        )
        for t, name in enumerate(names)
    ]
