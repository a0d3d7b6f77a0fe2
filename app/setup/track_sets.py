"""Sets of tracks: what a run trains on, and what a saved driver is measured on
(app/replay/evaluation.py drives it there).

A set is `generated:N[:SEED][,OPTION...]` (N tracks from the generator), a folder of track
files, a shipped set by name (`hand`: the hand-made held-out tracks of assets/tracks/hand/), a
file listing one track (built-in name or path) a line, or a single track. OPTIONs
are the generator's (`symnav tracks generate`): `branches=K`, `steps=K`, `lane_widths=LOW-HIGH`
[px] and `both_sides` (obstacle pairs against both walls).

Seeds of the generator: a set `generated:N:SEED` takes generator seeds SEED, SEED + 1, ...,
SEED + N - 1. Without SEED, an evaluation (`symnav evaluate --tracks`, `symnav plot --tracks`)
starts at HELD_OUT_SEED = 2**32, while a training set draws N distinct seeds below 2**32 from
the run's root seed (agents/seeding.py, `training_track_seeds`): so a default held-out set never
holds a track a run trained on. The built-ins map7-map9 are generator seeds 7-9.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symnav.agents.seeding import (
    TRAINING_TRACK_SEEDS,
    training_track_seeds,
    validation_track_seeds,
)
from symnav.tracks import builtin, track_file
from symnav.tracks.infra.source_file import file_kind, read_text
from symnav.tracks.model import CarFootprint, ParamError, Track

HELD_OUT_SEED = TRAINING_TRACK_SEEDS
"""First generator seed of `generated:N` in an evaluation: above the 32-bit seeds training
sets draw."""
MAX_TRACKS = 10_000  # tracks in one set
MAX_TRAINING_TRACKS = 256  # tracks a run trains on: each worker holds a world and a field each
MAX_VALIDATION_TRACKS = 1000  # tracks a final driver is chosen on: one drive a generation each
MAX_LIST_BYTES = 1_000_000  # a list file


class TrackSetError(ParamError):
    """A track set that cannot be read: `tracks: what is wrong (got ...)`."""

    def __init__(self, message: str):
        super().__init__("tracks", message)


Loader = tuple[str, Callable[[CarFootprint], Track]]
"""(a track's name, load(footprint) -> the track), loaded only when asked."""

_DIGITS = re.compile(r"[0-9]{1,20}")  # ASCII digits only: str.isdigit also takes '²'
GENERATOR_OPTIONS = ("branches", "steps", "lane_widths", "both_sides")
_MAX_COUNT_OPTION = 50  # branches, steps: as `symnav tracks generate` allows


@dataclass(frozen=True)
class GeneratedSet:
    """`generated:N[:SEED][,OPTION...]` read: N tracks, the first seed (None: not given) and
    the generator's keyword arguments."""

    n: int
    first: int | None
    options: tuple[tuple[str, object], ...] = ()

    def seeds(self, default_first: int) -> list[int]:
        first = default_first if self.first is None else self.first
        return list(range(first, first + self.n))

    def name(self, seed: int) -> str:
        """`generated-SEED`, and its options: `generated-SEED+branches=2`."""
        shown_ = "".join(
            f"+{k}" if v is True else f"+{k}={'-'.join(f'{x:g}' for x in v)}"
            if isinstance(v, tuple) else f"+{k}={v}"
            for k, v in self.options
        )  # fmt: skip
        return f"generated-{seed}{shown_}"

    def loaders(self, seeds: list[int]) -> list[Loader]:
        from symnav.tracks import generate

        keywords = {"obstacles_both_sides" if k == "both_sides" else k: v for k, v in self.options}

        def make(seed: int) -> Callable[[CarFootprint], Track]:
            def load(footprint: CarFootprint) -> Track:
                try:
                    return generate.generate(
                        seed, name=self.name(seed), footprint=footprint, **keywords
                    )
                except ParamError:
                    raise
                except ValueError as exc:  # no layout found with these options
                    raise TrackSetError(f"{self.name(seed)}: {exc}") from None

            return load

        return [(self.name(seed), make(seed)) for seed in seeds]


def _option(spec: str, item: str) -> tuple[str, object]:
    key, sep, value = item.partition("=")
    if key not in GENERATOR_OPTIONS:
        raise TrackSetError(
            f"unknown generator option {key!r} (valid: {', '.join(GENERATOR_OPTIONS)}; "
            f"got {spec!r})"
        )
    if key == "both_sides":
        if sep:
            raise TrackSetError(f"both_sides takes no value (got {spec!r})")
        return key, True
    if key == "lane_widths":
        low, dash, high = value.partition("-")
        try:
            pair = (float(low), float(high)) if dash else None
        except ValueError:
            pair = None
        if pair is None or not all(np.isfinite(pair)) or not 0 < pair[0] <= pair[1]:
            raise TrackSetError(f"lane_widths must be LOW-HIGH px, 0 < LOW <= HIGH (got {spec!r})")
        return key, pair
    if not _DIGITS.fullmatch(value) or not 0 <= int(value) <= _MAX_COUNT_OPTION:
        raise TrackSetError(
            f"{key} must be a whole number from 0 to {_MAX_COUNT_OPTION} (got {spec!r})"
        )
    return key, int(value)


def parse_generated(spec: str) -> GeneratedSet:
    """`generated:N[:SEED][,OPTION...]` -> GeneratedSet; TrackSetError when malformed."""
    head, *items = spec.split(",")
    parts = head.split(":")
    rule = f"expected generated:N or generated:N:SEED, then ,OPTION... (got {spec!r})"
    if len(parts) not in (2, 3) or not all(_DIGITS.fullmatch(p) for p in parts[1:]):
        raise TrackSetError(rule)
    n = int(parts[1])
    first = int(parts[2]) if len(parts) == 3 else None
    if not 1 <= n <= MAX_TRACKS:
        raise TrackSetError(f"N must be between 1 and {MAX_TRACKS} (got {spec!r})")
    if (first or 0) + n > 2**64:
        raise TrackSetError(f"generator seeds must stay below 2**64 (got {spec!r})")
    options = dict(_option(spec, item) for item in items)
    return GeneratedSet(n, first, tuple(sorted(options.items())))


def check_entry(spec: str) -> None:
    """A set's entry names something to drive on: a well-formed generated:N set, a built-in
    track, a shipped set or an existing file or folder; TrackSetError otherwise (cheap: nothing
    is loaded)."""
    if spec.startswith("generated:"):
        parse_generated(spec)
    elif not (builtin.is_builtin(spec) or builtin.set_folder(spec)):
        path = Path(spec)
        if not path.exists():
            raise TrackSetError(builtin.missing(spec))
        if not (path.is_file() or path.is_dir()):
            kind = file_kind(path.stat().st_mode)
            raise TrackSetError(f"{spec} is {kind}, not a track file, a list file or a folder")


def track_loaders(spec: str) -> list[Loader]:
    """(name, load(footprint)) for every track of the set `spec`, loaded only when asked
    (`generated:N` without SEED: seeds from HELD_OUT_SEED)."""
    if spec.startswith("generated:"):
        generated = parse_generated(spec)
        return generated.loaders(generated.seeds(HELD_OUT_SEED))
    path = Path(spec)
    shipped = None if path.exists() else builtin.set_folder(spec)
    path = shipped or path
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in (".yaml", ".yml"))
        if not files:
            raise TrackSetError(f"the folder {spec} holds no .yaml track files")
        names = [str(p) for p in files]
    elif path.is_file() and path.suffix.lower() not in (".yaml", ".yml"):  # a list file
        text = read_text(path, MAX_LIST_BYTES, track_file.TrackFormatError)
        names = [line.strip() for line in text.splitlines()]
        names = [n for n in names if n and not n.startswith("#")]
        base = path.parent
        names = [n if Path(n).is_absolute() or not (base / n).exists() else str(base / n)
                 for n in names]  # fmt: skip
        if not names:
            raise TrackSetError(f"the list {spec} names no track")
    else:
        names = [spec]
    if len(names) > MAX_TRACKS:
        raise TrackSetError(f"at most {MAX_TRACKS} tracks (got {len(names)} in {spec})")
    return [(n, lambda footprint, n=n: track_file.load(n, footprint)) for n in names]


@dataclass(frozen=True)
class TrainingSet:
    """The tracks a run trains on, from its config's `track.names`: each entry a set as above;
    a `generated:N` entry without SEED draws its seeds from the run's root seed, afresh every
    `resample_every` generations (0: never)."""

    specs: tuple[str, ...]
    run_seed: int
    resample_every: int = 0

    def __post_init__(self) -> None:
        if not self.specs:
            raise TrackSetError("a training set needs at least one entry")
        drawn = [s for s in self.specs if s.startswith("generated:")]
        if self.resample_every and not any(parse_generated(s).first is None for s in drawn):
            raise TrackSetError(
                "resample_every needs an entry generated:N without SEED, whose tracks it draws "
                f"afresh (got {', '.join(self.specs)})"
            )
        count = sum(len(self._entry(i, s, 0)) for i, s in enumerate(self.specs))
        if count > MAX_TRAINING_TRACKS:
            raise TrackSetError(
                f"at most {MAX_TRAINING_TRACKS} training tracks, each worker holds a world of "
                f"each (got {count})"
            )

    def epoch(self, generation: int) -> int:
        """Which draw of the set generation `generation` (1, 2, ...) trains on."""
        return (generation - 1) // self.resample_every if self.resample_every else 0

    def _entry(self, index: int, spec: str, epoch: int) -> list[Loader]:
        if spec.startswith("generated:"):
            generated = parse_generated(spec)
            if generated.first is None:
                seeds = training_track_seeds(self.run_seed, epoch, index, generated.n)
                return generated.loaders(seeds)
        return track_loaders(spec)

    def loaders(self, epoch: int) -> list[Loader]:
        """(name, load) of every track of draw `epoch`, in the order of the entries."""
        return [
            loader for i, spec in enumerate(self.specs) for loader in self._entry(i, spec, epoch)
        ]

    def tracks(self, epoch: int, footprint: CarFootprint) -> list[Track]:
        """Every track of draw `epoch`, loaded (or generated) and checked for the car."""
        return [load(footprint) for _, load in self.loaders(epoch)]


@dataclass(frozen=True)
class ValidationSet:
    """The tracks a run's final driver is chosen on, from its config's `track.validation`
    (app/training/validation.py): entries as a training set's; a `generated:N` entry without
    SEED draws its seeds from the run's root seed, from a stream apart from every training
    draw's and below the held-out sets' (agents/seeding.py, `validation_track_seeds`)."""

    specs: tuple[str, ...]
    run_seed: int

    def __post_init__(self) -> None:
        for spec in self.specs:
            check_entry(spec)
        count = len(self.loaders())
        if count > MAX_VALIDATION_TRACKS:
            raise TrackSetError(
                f"at most {MAX_VALIDATION_TRACKS} validation tracks, each driven once by every "
                f"generation's best (got {count})"
            )

    def loaders(self) -> list[Loader]:
        """(name, load) of every validation track, in the order of the entries."""
        found: list[Loader] = []
        for index, spec in enumerate(self.specs):
            generated = parse_generated(spec) if spec.startswith("generated:") else None
            if generated is not None and generated.first is None:
                seeds = validation_track_seeds(self.run_seed, index, generated.n)
                found += generated.loaders(seeds)
            else:
                found += track_loaders(spec)
        return found
