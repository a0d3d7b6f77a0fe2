"""When a generation has succeeded: its fittest chromosome reaches the goal, reliably.

With an exact (noise-free) sensor one episode is the whole truth: the generation succeeds
when its fittest chromosome reached every goal in training. With a noisy sensor one lucky
draw is not "a winning chromosome that can be used for map navigation" (the paper): the
fittest chromosome is driven again on `noise_seeds` fresh noise draws, spawned from the run's
seed apart from every training draw (agents/seeding.py `confirmation_seeds`), and the
generation succeeds when, on every track, at least `rate` of those drives reach the goal.
`noise_seeds = 0` keeps the one training draw (the reading `one_draw_success`).

The rate recorded (history.csv's `success_rate`, best.yaml's) is the lowest over the tracks
of the share of drives that reached the goal; 1 or 0 for an exact sensor's single episode.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from symnav.agents.episode import Setup, Simulation
from symnav.agents.ga import is_int, is_real
from symnav.agents.seeding import on_track
from symnav.tracks.model import ParamError

MAX_NOISE_SEEDS = 1000  # [draws] bound of noise_seeds: each costs one episode a generation


@dataclass(frozen=True)
class SuccessRule:
    """How many fresh noise draws confirm a noisy success, and the share that must hold.

    The one home of these defaults and rules (app/setup/config.py reads both from here); an invalid
    value raises ParamError naming the field.
    """

    noise_seeds: int = 10  # [draws] fresh noise draws; 0 = the training draw alone
    rate: float = 0.8  # [1] share of them that must reach the goal, on every track

    def __post_init__(self) -> None:
        if not is_int(self.noise_seeds) or not 0 <= self.noise_seeds <= MAX_NOISE_SEEDS:
            raise ParamError(
                "noise_seeds",
                f"must be a whole number from 0 to {MAX_NOISE_SEEDS} (got {self.noise_seeds!r})",
            )
        if not is_real(self.rate) or not 0 < self.rate <= 1:
            raise ParamError("rate", f"must be a number in (0, 1] (got {self.rate!r})")

    def confirms(self, rate: float) -> bool:
        """True when a re-drive `rate` (the lowest over the tracks) is a success."""
        return rate >= self.rate


class Confirmation:
    """The re-drives of a generation's fittest chromosome on fresh noise draws, on the
    training tracks' `setups` (one Simulation a track, built once)."""

    def __init__(self, setups: Sequence[Setup], rule: SuccessRule):
        self.rule = rule
        self._simulations = [Simulation(setup, rule.noise_seeds) for setup in setups]

    def rate(self, genes: np.ndarray, seeds: Sequence[np.random.SeedSequence]) -> float:
        """The lowest share over the tracks of the drives of `genes` (one per seed of `seeds`,
        on track t from `on_track(seed, t)`) that reach the goal."""
        if len(seeds) != self.rule.noise_seeds:
            raise ValueError(f"{self.rule.noise_seeds} draws need as many seeds (got {len(seeds)})")
        batch = np.repeat(np.atleast_2d(genes)[:1], len(seeds), axis=0)
        rates = []
        for t, simulation in enumerate(self._simulations):
            outcome = simulation.run(batch, [on_track(seed, t) for seed in seeds])
            rates.append(float(np.count_nonzero(outcome.success)) / len(seeds))
        return min(rates) if rates else math.nan
