"""Every random stream of a run, derived from its one root seed.

A run has one root `SeedSequence(seed)`. Generation g's GA draws use the child with spawn key
(0, g); individual i of generation g senses with noise from (1, g, i) on a run's first track
and from (1, g, i, t) on track t >= 1 of a training set; the generated tracks of epoch e (a
set drawn afresh every K generations) take their generator seeds from (2, e, s) for the set's
entry s; the fresh draws that confirm generation g's success with a noisy sensor
(agents/success.py) use (3, g, k) for draw k, (3, g, k, t) on track t >= 1; the generated
tracks the final driver is chosen on (track.validation) take theirs from (4, s). `symnav evaluate
--noise-seeds K` drives draw k with spawn key (k,) of its seed, which none of these has. Any
stream is rebuilt
from (seed, generation, individual) alone, so results do not depend on worker count or order,
and a resumed run needs no saved generator state.
"""

from __future__ import annotations

import numpy as np

MAX_SEED = 2**64 - 1
"""Bound of a root or noise seed (a SeedSequence's entropy): 64 bits are plenty."""

GA_STREAM = 0
NOISE_STREAM = 1
TRACK_STREAM = 2
CONFIRMATION_STREAM = 3
VALIDATION_STREAM = 4

TRAINING_TRACK_SEEDS = 2**32
"""Generated training tracks draw generator seeds below this (32 bits); held-out sets start
here by default (app/setup/track_sets.py), so the two never share a track."""


def ga_rng(seed: int, generation: int) -> np.random.Generator:
    """The generator of the GA step that follows generation `generation` (0: initialisation)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(GA_STREAM, generation)))


def noise_seed(seed: int, generation: int, individual: int) -> np.random.SeedSequence:
    """The sensor-noise seed of one individual's episode."""
    return np.random.SeedSequence(seed, spawn_key=(NOISE_STREAM, generation, individual))


def individual_seeds(seed: int, generation: int, n: int) -> list[np.random.SeedSequence]:
    """The noise seeds of a whole generation of `n` individuals."""
    return [noise_seed(seed, generation, i) for i in range(n)]


def confirmation_seeds(seed: int, generation: int, n: int) -> list[np.random.SeedSequence]:
    """The `n` fresh noise seeds that confirm generation `generation`'s success (its fittest
    chromosome driven again), apart from every training draw."""
    return [
        np.random.SeedSequence(seed, spawn_key=(CONFIRMATION_STREAM, generation, k))
        for k in range(n)
    ]


def evaluation_seeds(seed: int, n: int) -> list[np.random.SeedSequence]:
    """The `n` noise seeds of an evaluation on K draws (`symnav evaluate --noise-seeds`):
    spawn keys (k,), which no training or confirmation draw of a run of `seed` has."""
    return [np.random.SeedSequence(seed, spawn_key=(k,)) for k in range(n)]


def on_track(seed: np.random.SeedSequence, track: int) -> np.random.SeedSequence:
    """The noise seed of an episode on track `track` of a set, from the individual's `seed`
    (its own on track 0, so a one-track run draws what it always drew)."""
    if track == 0:
        return seed
    return np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, track))


def training_track_seeds(seed: int, epoch: int, entry: int, n: int) -> list[int]:
    """`n` distinct generator seeds below TRAINING_TRACK_SEEDS for entry `entry` of a run's
    training set in epoch `epoch` (the set drawn afresh every K generations; 0 = the first)."""
    return _distinct_track_seeds(
        np.random.SeedSequence(seed, spawn_key=(TRACK_STREAM, epoch, entry)), n
    )


def validation_track_seeds(seed: int, entry: int, n: int) -> list[int]:
    """`n` distinct generator seeds below TRAINING_TRACK_SEEDS for entry `entry` of a run's
    validation set (track.validation): a stream apart from every training draw's, and below
    the held-out sets' first seed."""
    return _distinct_track_seeds(
        np.random.SeedSequence(seed, spawn_key=(VALIDATION_STREAM, entry)), n
    )


def _distinct_track_seeds(stream: np.random.SeedSequence, n: int) -> list[int]:
    rng = np.random.default_rng(stream)
    drawn: list[int] = []
    seen: set[int] = set()
    while len(drawn) < n:  # (a repeat among 2**32 is rare; it is drawn again)
        for value in rng.integers(0, TRAINING_TRACK_SEEDS, size=n - len(drawn)).tolist():
            if value not in seen:
                seen.add(value)
                drawn.append(value)
    return drawn
