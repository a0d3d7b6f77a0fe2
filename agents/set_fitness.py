"""One fitness for a chromosome driven on a set of tracks.

On one track the fitness is the paper's, distance^2 / time [px^2/tick], unchanged. On a set,
each track's fitness is first divided by the best any car could score there, L * s for a track
whose shortest path is L [px] and a car covering s [px] a tick (the path driven in L / s
ticks: L^2 / (L / s)); the quotients (about 1 for a car that drives straight to the goal, 0 for
one that never moves) are then combined by `rule`:

* ``mean``: the mean over the tracks, so that a long track weighs no more than a short one;
* ``min``: the worst track, so that the driver is only as good as its worst drive.

A chromosome succeeds on a set when it reaches the goal on every track.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from symnav.agents.episode import Outcome
from symnav.tracks.model import ParamError

AGGREGATES = ("mean", "min")
"""How the fitness of a chromosome on a set of tracks combines its tracks' (see above)."""


def check_aggregate(rule: str) -> str:
    """`rule` when it is one of AGGREGATES; ParamError("aggregate") otherwise."""
    if rule not in AGGREGATES:
        raise ParamError("aggregate", f"must be one of {', '.join(AGGREGATES)} (got {rule!r})")
    return rule


@dataclass
class SetOutcome:
    """What a generation did on its set of tracks (arrays over the P chromosomes)."""

    fitness: np.ndarray  # (P,) the fitness the GA selects by (see the module docstring)
    fractions: np.ndarray  # (P, T) [1] progress / the track's total, per track
    success: np.ndarray  # (P,) bool: the goal reached on every track
    tracks: list[Outcome]  # per track, each chromosome's outcome there

    @property
    def mean_fraction(self) -> np.ndarray:
        """(P,) [1] the mean progress fraction over the tracks."""
        return self.fractions.mean(axis=1)


def combine(
    outcomes: Sequence[Outcome], totals: Sequence[float], step: float, rule: str = "mean"
) -> SetOutcome:
    """The set's outcome from each track's (`totals` [px]: progress at each track's goal,
    `step` [px/tick]: how far a car drives a tick). One track keeps its raw fitness."""
    check_aggregate(rule)
    if len(outcomes) != len(totals) or not outcomes:
        raise ValueError(f"{len(outcomes)} outcomes need as many totals (got {len(totals)})")
    fractions = np.column_stack(
        [o.progress / total if total > 0 else np.ones_like(o.progress)
         for o, total in zip(outcomes, totals)]
    )  # fmt: skip
    success = np.logical_and.reduce([o.success for o in outcomes])
    if len(outcomes) == 1:
        return SetOutcome(outcomes[0].fitness, fractions, success, list(outcomes))
    scaled = np.column_stack(
        [o.fitness / max(total * step, np.finfo(float).tiny) for o, total in zip(outcomes, totals)]
    )
    fitness = scaled.mean(axis=1) if rule == "mean" else scaled.min(axis=1)
    return SetOutcome(fitness, fractions, success, list(outcomes))
