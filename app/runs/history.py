"""history.csv and per_track.csv: one row a generation (and a track), written atomically, read
back with every value checked (RunFileError names the file, line and field)."""

from __future__ import annotations

import csv
import io
import itertools
import math
import os
import re
from collections.abc import Sequence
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
from symnav.tracks.infra.located_yaml import shown
from symnav.tracks.infra.source_file import read_text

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


_WHOLE_TEXT = re.compile(r"[0-9]{1,18}")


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

    def fail(i: int, message: str) -> RunFileError:
        return RunFileError(source, number, columns[i], (HISTORY_HEADER[i],), message)

    if not _WHOLE_TEXT.fullmatch(values[0]):
        raise fail(0, f"expected a whole number (got {shown(values[0])})")
    numbers = []
    for i in (1, 2, 3, 4, 8):
        try:
            value = float(values[i])
        except ValueError:
            raise fail(i, f"expected a number (got {shown(values[i])})") from None
        if not math.isfinite(value):
            raise fail(i, f"expected a finite number (got {shown(values[i])})")
        numbers.append(value)
    if numbers[4] < 0:
        raise fail(8, f"must be >= 0 [s] (got {shown(values[8])})")
    if values[5] not in ("0", "1"):
        raise fail(5, f"expected 0 or 1 (got {shown(values[5])})")
    rate = None
    if values[6]:
        try:
            rate = float(values[6])
        except ValueError:
            rate = math.nan
        if not 0 <= rate <= 1:  # (NaN too)
            raise fail(6, f"expected a number from 0 to 1 or nothing (got {shown(values[6])})")
    if values[7] and not _WHOLE_TEXT.fullmatch(values[7]):
        raise fail(7, f"expected a whole number of ticks or nothing (got {shown(values[7])})")
    car_ticks = int(values[7]) if values[7] else None
    return HistoryRow(int(values[0]), *numbers[:4], values[5] == "1", numbers[4], car_ticks, rate)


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


def read_per_track(path: str | os.PathLike) -> list[PerTrackRow]:
    """Read per_track.csv: the header PER_TRACK_HEADER, then rows of generations 1, 2, ...
    (several a generation, none going back); anything else raises `RunFileError` at its line."""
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

        def fail(field_: str, message: str, number=number) -> RunFileError:
            return RunFileError(source, number, 1, (field_,), message)

        if len(values) != len(PER_TRACK_HEADER):
            raise RunFileError(
                source, number, 1, (), f"expected {len(PER_TRACK_HEADER)} values, {header} "
                f"(got {len(values)})"
            )  # fmt: skip
        if not _WHOLE_TEXT.fullmatch(values[0]) or int(values[0]) < 1:
            raise fail("generation", f"expected a whole number >= 1 (got {shown(values[0])})")
        generation = int(values[0])
        if rows and generation < rows[-1].generation:
            raise fail("generation", f"goes back to {generation} after {rows[-1].generation}")
        if not rows or generation != rows[-1].generation:
            seen = set()  # the tracks of this generation so far
        if values[1] in seen:
            raise fail("track", f"a second row of generation {generation} for {shown(values[1])}")
        seen.add(values[1])
        fractions = []
        for name, value in zip(PER_TRACK_HEADER[2:4], values[2:4]):
            try:
                fraction = float(value)
            except ValueError:
                raise fail(name, f"expected a number (got {shown(value)})") from None
            if not math.isfinite(fraction) or fraction < 0:
                raise fail(name, f"expected a finite number >= 0 (got {shown(value)})")
            fractions.append(fraction)
        if values[4] not in ("0", "1"):
            raise fail("leader_success", f"expected 0 or 1 (got {shown(values[4])})")
        rows.append(PerTrackRow(generation, values[1], *fractions, values[4] == "1"))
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
