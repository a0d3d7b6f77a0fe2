"""One tick's episode bookkeeping for the active cars, as a kernel both tick paths call."""

from __future__ import annotations

import functools
import math

from symnav.tracks.infra.jit import kernel


def account(
    active, x, y, hit, raw, total, gx, gy, r2, best, last_gain, ticks, stall_ticks, max_ticks,
    collided, success, now, at_goal, stalled, capped, ended,
):  # fmt: skip  # pragma: no cover  (compiled)
    """One tick's episode bookkeeping for the active cars, car by car: the goal test, the
    progress (`raw` the progress field's, the total at the goal, 0 on a colliding tick), the
    best progress and the tick of its last gain, the stall window, the tick cap. It repeats
    the whole-array operations of `Simulation.tick` as they were, in their order (no fastmath),
    so the results are the same values (a NaN best is numpy's default NaN and a -0.0 best
    stays -0.0, where np.maximum kept the NaN's bits and gave +0.0; neither input reaches it
    from a tick: the world refuses non-finite poses and progress is >= +0)."""
    for i in range(active.shape[0]):
        car = active[i]
        t = ticks[car] + 1
        ticks[car] = t
        dx = x[i] - gx
        dy = y[i] - gy
        goal = dx * dx + dy * dy <= r2 and not hit[i]
        value = total if goal else raw[i]
        if hit[i]:
            value = 0.0
        old = best[car]
        if value > old:
            last_gain[car] = t
        if value != value or old != old:  # (np.maximum: NaN wins)
            best[car] = math.nan
        elif value > old:
            best[car] = value
        now[i] = value
        at_goal[i] = goal
        stalled[i] = t - last_gain[car] >= stall_ticks
        capped[i] = t >= max_ticks
        if hit[i]:
            collided[car] = True
        if goal:
            success[car] = True
        ended[i] = hit[i] or goal or stalled[i] or capped[i]


@functools.cache
def account_kernel():
    """:func:`account` compiled by numba on first use (numba is imported only then)."""
    return kernel(account, error_model="numpy")
