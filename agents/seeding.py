"""Every random stream of a run, derived from its one root seed.

A run has one root `SeedSequence(seed)`. Generation g's GA draws use the child with spawn key
(0, g); individual i of generation g senses with noise from (1, g, i). Any stream is rebuilt
from (seed, generation, individual) alone, so results do not depend on worker count or order,
and a resumed run needs no saved generator state.
"""

from __future__ import annotations

import numpy as np

MAX_SEED = 2**64 - 1
"""Bound of a root or noise seed (a SeedSequence's entropy): 64 bits are plenty."""

GA_STREAM = 0
NOISE_STREAM = 1


def ga_rng(seed: int, generation: int) -> np.random.Generator:
    """The generator of the GA step that follows generation `generation` (0: initialisation)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(GA_STREAM, generation)))


def noise_seed(seed: int, generation: int, individual: int) -> np.random.SeedSequence:
    """The sensor-noise seed of one individual's episode."""
    return np.random.SeedSequence(seed, spawn_key=(NOISE_STREAM, generation, individual))


def individual_seeds(seed: int, generation: int, n: int) -> list[np.random.SeedSequence]:
    """The noise seeds of a whole generation of `n` individuals."""
    return [noise_seed(seed, generation, i) for i in range(n)]
