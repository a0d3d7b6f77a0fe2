"""Sets of tracks named on the command line, and a saved driver measured on them.

A set is `generated:N[:SEED]` (N tracks from the generator), a folder of track files, a
file listing one track (built-in name or path) a line, or a single track. Seeds of the
generator: a set `generated:N:SEED` draws generator seeds SEED, SEED + 1, ..., SEED + N - 1;
`generated:N` without SEED starts at HELD_OUT_SEED = 2**32. The rule that keeps held-out sets
apart from training sets: generated training sets draw 32-bit seeds (below 2**32; training on
generated sets is not built yet, and must keep to this), so a default held-out set never holds
a track a run was trained on. The built-ins map7-map9 are generator seeds 7-9.
"""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from symnav.agents.episode import Setup, Simulation
from symnav.app.replay import Controller, load_controller
from symnav.tracks import track_file
from symnav.tracks.model import CarFootprint, ParamError, Track
from symnav.tracks.source_file import read_text

HELD_OUT_SEED = 2**32
"""First generator seed of `generated:N`: above the 32-bit seeds training sets draw."""
MAX_TRACKS = 10_000  # tracks in one set
MAX_NOISE_SEEDS = 1000  # noise draws a track
MAX_LIST_BYTES = 1_000_000  # a list file


class TrackSetError(ParamError):
    """A track set that cannot be read: `tracks: what is wrong (got ...)`."""

    def __init__(self, message: str):
        super().__init__("tracks", message)


def _generated(spec: str) -> list[int]:
    parts = spec.split(":")
    rule = f"expected generated:N or generated:N:SEED (got {spec!r})"
    if len(parts) not in (2, 3) or not all(p.isdigit() for p in parts[1:]):
        raise TrackSetError(rule)
    n = int(parts[1])
    first = int(parts[2]) if len(parts) == 3 else HELD_OUT_SEED
    if not 1 <= n <= MAX_TRACKS:
        raise TrackSetError(f"N must be between 1 and {MAX_TRACKS} (got {spec!r})")
    if first + n > 2**64:
        raise TrackSetError(f"generator seeds must stay below 2**64 (got {spec!r})")
    return list(range(first, first + n))


def track_loaders(spec: str) -> list[tuple[str, Callable[[CarFootprint], Track]]]:
    """(name, load(footprint)) for every track of the set `spec`, loaded only when asked."""
    from symnav.tracks import generate

    if spec.startswith("generated:"):

        def make(seed: int) -> Callable[[CarFootprint], Track]:
            return lambda footprint: generate.generate(
                seed, name=f"generated-{seed}", footprint=footprint
            )

        return [(f"generated-{seed}", make(seed)) for seed in _generated(spec)]
    path = Path(spec)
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


def setups_on(controller: Controller, spec: str) -> Iterator[tuple[str, Setup]]:
    """(name, the controller's set-up on that track) for every track of the set `spec`, each
    track loaded (or generated) only when its turn comes."""
    for name, load in track_loaders(spec):
        track = load(controller.setup.vehicle.footprint)
        yield name, dataclasses.replace(controller.setup, track=track)


def evaluate_on(
    best: str | os.PathLike,
    spec: str,
    *,
    noise_seeds: int = 1,
    seed: int | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    progress: Callable[[int, int, str], None] | None = None,
) -> dict:
    """Drive the chromosome of `best` on every track of the set `spec`, `noise_seeds` times
    each: {"tracks", "success_rate", "mean_progress_fraction", "per_track": [{"track",
    "noise_seed", "success", "progress_fraction", "ticks"}, ...]}.

    With one draw, the noise is the training episode's (or `seed`'s); with K draws, draw k
    uses SeedSequence(seed or 0, spawn_key=(k,)).
    """
    if not 1 <= noise_seeds <= MAX_NOISE_SEEDS:
        raise ParamError(
            "noise_seeds", f"must be between 1 and {MAX_NOISE_SEEDS} (got {noise_seeds})"
        )
    controller = load_controller(best, None, seed, overrides)
    count = len(track_loaders(spec))  # (names only: nothing is loaded yet)
    if noise_seeds == 1:
        draws = [controller.noise]
    else:
        draws = [np.random.SeedSequence(seed or 0, spawn_key=(k,)) for k in range(noise_seeds)]
    genes = np.repeat(controller.genes[None, :], noise_seeds, axis=0)
    rows = []
    for i, (name, setup) in enumerate(setups_on(controller, spec)):
        if progress is not None:
            progress(i, count, name)
        simulation = Simulation(setup, noise_seeds)
        outcome = simulation.run(genes, draws)
        total = simulation.total
        for k in range(noise_seeds):
            fraction = float(outcome.progress[k] / total) if total > 0 else 1.0
            rows.append(
                {
                    "track": name,
                    "noise_seed": None if noise_seeds == 1 else k,
                    "success": bool(outcome.success[k]),
                    "progress_fraction": fraction,
                    "ticks": int(outcome.ticks[k]),
                }
            )
    return {
        "tracks": count,
        "success_rate": float(np.mean([r["success"] for r in rows])),
        "mean_progress_fraction": float(np.mean([r["progress_fraction"] for r in rows])),
        "per_track": rows,
    }


def say_progress(i: int, n: int, name: str) -> None:
    """A progress line on stderr for a long evaluation (every tenth track)."""
    if n >= 10 and i % max(1, n // 10) == 0:
        print(f"evaluating track {i + 1}/{n} ({name}) ...", file=sys.stderr)
