"""Generations to success over seeds: the median, the quartiles and a bootstrap 95 % interval.

A run either succeeded at generation g (a whole number 1..limit) or never did within its
`limit` generations: None, censored, its true value > limit. Censored values count as +inf,
above every observed value; a statistic that lands on one, or interpolates with one, is
reported as None, read "> limit" (`Summary.text` writes `>G`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from symnav.tracks.infra.located_yaml import shown

MAX_RESAMPLES = 100_000  # bound of `resamples` (the bootstrap holds resamples x n values)

# Two stand-ins for +inf, far above any generation count: a percentile that differs between
# them gives weight to a censored value. (np.percentile on inf itself computes inf * 0 = nan
# where the weight of the inf is zero, so it cannot be used directly.)
_NEAR, _FAR = 1e300, 1e301


@dataclass(frozen=True)
class Summary:
    """Generations to success over n seeds; None in a statistic means "> limit"."""

    n: int
    successes: int
    median: float | None
    iqr: tuple[float | None, float | None]
    ci95: tuple[float | None, float | None]
    limit: int
    values: tuple[int | None, ...] = ()  # the generations summarised, seed by seed

    def text(self) -> str:
        """`6 (IQR 6-7, 95 % CI 6-8)`, `>G` for a censored part, `no runs` when n == 0."""
        if self.n == 0:
            return "no runs"
        (q1, q3), (lo, hi) = self.iqr, self.ci95
        parts = [format_value(v, self.limit) for v in (self.median, q1, q3, lo, hi)]
        return "{} (IQR {}-{}, 95 % CI {}-{})".format(*parts)


def format_value(value: float | None, limit: int) -> str:
    """A statistic as text: whole when integral, else one decimal; None is `>limit`."""
    if value is None:
        return f">{limit}"
    if float(value).is_integer():
        return str(int(value))
    return f"{value:.1f}"


def summarise(
    values: Sequence[int | None], limit: int, *, resamples: int = 10_000, seed: int = 0
) -> Summary:
    """The Summary of generations to success `values` (None = censored at `limit`).

    The median and quartiles are numpy percentiles (method "linear"); ci95 is a percentile
    bootstrap of the median over seeds, deterministic for a given `seed`.
    """
    limit = checked_whole("limit", limit, 1)
    resamples = checked_whole("resamples", resamples, 1, MAX_RESAMPLES)
    seed = checked_whole("seed", seed, 0)
    runs = _generations(values, limit)
    kept = tuple(None if math.isinf(v) else int(v) for v in runs.tolist())
    if runs.size == 0:
        return Summary(0, 0, None, (None, None), (None, None), limit)
    median, q1, q3 = _percentile(runs, [50, 25, 75])
    lo, hi = _bootstrap(runs, resamples, seed)
    return Summary(
        n=int(runs.size),
        successes=int(np.isfinite(runs).sum()),
        median=_reported(median),
        iqr=(_reported(q1), _reported(q3)),
        ci95=(_reported(lo), _reported(hi)),
        limit=limit,
        values=kept,
    )


def to_json(summary: Summary) -> dict[str, Any]:
    """The summary as JSON-ready data; a censored statistic stays None (null)."""
    return {
        "median": summary.median,
        "iqr": list(summary.iqr),
        "ci95": list(summary.ci95),
        "successes": summary.successes,
        "n": summary.n,
        "limit": summary.limit,
    }


def _percentile(x: np.ndarray, q: Any, axis: int = -1) -> np.ndarray:
    """np.percentile (method "linear") of `x`, which may hold +inf: +inf wherever the result
    lands on or interpolates with an inf."""
    censored = np.isinf(x)
    near = np.percentile(np.where(censored, _NEAR, x), q, axis=axis, method="linear")
    far = np.percentile(np.where(censored, _FAR, x), q, axis=axis, method="linear")
    return np.where(near == far, near, np.inf)


def _bootstrap(runs: np.ndarray, resamples: int, seed: int) -> np.ndarray:
    """The 2.5th and 97.5th percentiles of the medians of `resamples` resamples of `runs`."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    picks = rng.integers(0, runs.size, size=(resamples, runs.size))
    medians = _percentile(runs[picks], 50, axis=1)
    return _percentile(medians, [2.5, 97.5])


def _reported(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _generations(values: Iterable[int | None], limit: int) -> np.ndarray:
    """The values as floats, +inf for censored ones (ValueError naming a bad one)."""
    if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Iterable):
        raise ValueError(
            f"values: expected a sequence of whole numbers or None (got {shown(values)})"
        )
    runs = []
    for i, value in enumerate(values):
        if value is None:
            runs.append(math.inf)
        else:
            runs.append(float(checked_whole(f"values[{i}]", value, 1, limit, "None or ")))
    return np.asarray(runs, dtype=float)


def checked_whole(
    name: str, value: Any, low: int, high: int | None = None, prefix: str = ""
) -> int:
    """`value` as an int in low..high, else ValueError `name: expected ... (got value)`."""
    whole = not isinstance(value, bool) and (
        isinstance(value, numbers.Integral) or (isinstance(value, float) and value.is_integer())
    )
    if whole and low <= value and (high is None or value <= high):
        return int(value)
    bounds = f">= {low}" if high is None else f"from {low} to {high}"
    raise ValueError(f"{name}: expected {prefix}a whole number {bounds} (got {shown(value)})")


def mean_interval(
    values: Sequence[float], *, resamples: int = 10_000, seed: int = 0
) -> tuple[float, float, float]:
    """(mean, 2.5th, 97.5th percentile of a bootstrap of the mean) of `values` (one per seed,
    such as held-out success rates), deterministic for a given `seed`; one value is its own
    interval. ValueError for no values or a non-finite one."""
    resamples = checked_whole("resamples", resamples, 1, MAX_RESAMPLES)
    seed = checked_whole("seed", seed, 0)
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or x.size == 0 or not np.all(np.isfinite(x)):
        raise ValueError(f"values must be one or more finite numbers (got {shown(values)})")
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    means = x[rng.integers(0, x.size, size=(resamples, x.size))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5], method="linear")
    return float(x.mean()), float(low), float(high)
