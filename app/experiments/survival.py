"""Two settings compared on generations to first success: the log-rank test and Peto's hazard ratio.

A run reports the generation of its first success, a whole number 1..limit, or None when it
never succeeded within its `limit` generations. None is right-censored: the true value is
somewhere above limit, unknown. Dropping such runs would hide the setting's failures, and
counting them as `limit` would invent a success at limit; both bias a t-test or a rank test.

The log-rank test uses what is known and nothing more. At each generation t at which some run
first succeeded (an event), it takes the runs still at risk (not yet successful: every censored
run is at risk through every t <= limit) and asks how many of the d successes at t sample a
would get if both samples had the same hazard: E_a = d * n_a / n, of hypergeometric variance
d * (n_a / n) * (n_b / n) * (n - d) / (n - 1), which handles ties (many runs succeeding in the
same generation, usual with whole-number counts). Summed over event times, O_a - E_a over
sqrt(V) is standard normal under the null hypothesis; exp((O_a - E_a) / V) is Peto's one-step
estimate of the hazard ratio of a over b, with the interval exp((O_a - E_a) / V -/+ 1.96 /
sqrt(V)). The test assumes nothing of the distribution of generations to success, and is
valid with heavy censoring (it is the score test of proportional hazards).

Holm's step-down adjustment keeps the family-wise error at alpha over several comparisons.
"""

from __future__ import annotations

import math
import numbers
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from symnav.app.experiments.suite_stats import checked_whole, summarise
from symnav.tracks.infra.located_yaml import shown

ALPHA = 0.05  # two-sided significance level of every comparison

_Z95 = 1.959963984540054  # the 0.975 quantile of the standard normal


@dataclass(frozen=True)
class Comparison:
    """Sample a against sample b (generations to success, None = censored at limit)."""

    z: float | None  # (O_a - E_a) / sqrt(V); None when V == 0 (no information)
    p_value: float  # two-sided, erfc(|z| / sqrt(2)); 1.0 when z is None
    hazard_ratio: float | None  # exp((O_a - E_a) / V), a's over b's: > 1 means a is sooner
    ci95: tuple[float | None, float | None]  # exp((O_a - E_a) / V -/+ 1.96 / sqrt(V))
    median_a: float | None  # None = censored (> limit), as suite_stats.summarise has it
    median_b: float | None
    direction: str  # "sooner", "later" (a than b, significant at alpha) or "same"
    n_a: int
    n_b: int

    def text(self) -> str:
        """`HR 4.1 (95 % CI 1.6-10.5), p = 0.003`, or `no information (...)` when z is None."""
        if self.z is None:
            if self.median_a is None:  # V == 0 with events only if every run ties at one t
                return "no information (no successes)"
            return f"no information (every run succeeded at generation {self.median_a:g})"
        lo, hi = self.ci95
        p = "p < 0.001" if self.p_value < 0.001 else f"p = {self.p_value:.2g}"
        return f"HR {_ratio(self.hazard_ratio)} (95 % CI {_ratio(lo)}-{_ratio(hi)}), {p}"


def logrank(
    a: Sequence[int | None], b: Sequence[int | None], limit: int, *, alpha: float = ALPHA
) -> Comparison:
    """The log-rank test of a against b (right-censored at limit), with ties handled by the
    hypergeometric variance: at each distinct event time t, with n_a, n_b at risk, d_a, d_b
    events, n = n_a + n_b, d = d_a + d_b: E_a += d * n_a / n; V += d * (n_a / n) * (n_b / n) *
    (n - d) / (n - 1) (0 when n == 1).

    direction is "sooner" when a succeeds in significantly fewer generations than b (p_value <
    alpha, z > 0), "later" when in significantly more, else "same".
    """
    limit = checked_whole("limit", limit, 1)
    alpha = _alpha(alpha)
    runs_a, runs_b = _runs("a", a, limit), _runs("b", b, limit)
    events_a = Counter(g for g in runs_a if g is not None)
    events_b = Counter(g for g in runs_b if g is not None)
    at_risk_a, at_risk_b = len(runs_a), len(runs_b)
    # O_a - E_a term by term as (d_a * n_b - d_b * n_a) / n, which swapping a and b negates
    # exactly; each term is an exact integer ratio rounded once, and fsum rounds the sum once.
    scores, variances = [], []
    for t in sorted(events_a.keys() | events_b.keys()):
        d_a, d_b = events_a[t], events_b[t]
        n_a, n_b = at_risk_a, at_risk_b
        n, d = n_a + n_b, d_a + d_b
        scores.append((d_a * n_b - d_b * n_a) / n)
        if n > 1:
            variances.append(d * n_a * n_b * (n - d) / (n * n * (n - 1)))
        at_risk_a, at_risk_b = n_a - d_a, n_b - d_b
    score, variance = math.fsum(scores), math.fsum(variances)
    z: float | None = None
    hazard_ratio: float | None = None
    ci95: tuple[float | None, float | None] = (None, None)
    p_value, direction = 1.0, "same"
    if variance > 0:
        z = score / math.sqrt(variance)
        p_value = math.erfc(abs(z) / math.sqrt(2))
        log_ratio, half = score / variance, _Z95 / math.sqrt(variance)
        hazard_ratio = _exp(log_ratio)
        ci95 = (_exp(log_ratio - half), _exp(log_ratio + half))
        if p_value < alpha:  # then z != 0
            direction = "sooner" if z > 0 else "later"
    # the medians of summarise (its bootstrap interval unused: one resample is enough)
    return Comparison(
        z=z,
        p_value=p_value,
        hazard_ratio=hazard_ratio,
        ci95=ci95,
        median_a=summarise(runs_a, limit, resamples=1).median,
        median_b=summarise(runs_b, limit, resamples=1).median,
        direction=direction,
        n_a=len(runs_a),
        n_b=len(runs_b),
    )


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values, in the order given (each in [0, 1], monotone as
    Holm's step-down requires): the k-th smallest of m becomes the largest of (m - j + 1) *
    p_(j) over j <= k, capped at 1."""
    ps = _probabilities(p_values)
    m = len(ps)
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(sorted(range(m), key=lambda i: ps[i])):
        running = max(running, min(1.0, (m - rank) * ps[i]))
        adjusted[i] = running
    return adjusted


def _runs(name: str, values: Any, limit: int) -> list[int | None]:
    """The values as ints or None (censored), ValueError naming `name` or a bad element."""
    if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Iterable):
        raise ValueError(
            f"{name}: expected a sequence of whole numbers or None (got {shown(values)})"
        )
    given = list(values)
    if not given:
        raise ValueError(f"{name}: expected at least one run (got {shown(values)})")
    return [
        None if value is None else checked_whole(f"{name}[{i}]", value, 1, limit, "None or ")
        for i, value in enumerate(given)
    ]


def _alpha(alpha: Any) -> float:
    real = isinstance(alpha, numbers.Real) and not isinstance(alpha, bool)
    if real and 0 < float(alpha) < 1:  # False for nan
        return float(alpha)
    raise ValueError(f"alpha: expected a number strictly between 0 and 1 (got {shown(alpha)})")


def _probabilities(p_values: Any) -> list[float]:
    if isinstance(p_values, (str, bytes, Mapping)) or not isinstance(p_values, Iterable):
        raise ValueError(
            f"p_values: expected a sequence of numbers from 0 to 1 (got {shown(p_values)})"
        )
    ps = []
    for i, p in enumerate(p_values):
        if not (isinstance(p, numbers.Real) and not isinstance(p, bool) and 0 <= float(p) <= 1):
            raise ValueError(f"p_values[{i}]: expected a number from 0 to 1 (got {shown(p)})")
        ps.append(float(p))
    return ps


def _exp(x: float) -> float:
    """math.exp, +inf past the float range (a tiny V can give a huge log ratio)."""
    try:
        return math.exp(x)
    except OverflowError:
        return math.inf


def _ratio(value: float | None) -> str:
    """A ratio with 2 significant digits but at least one decimal: 0.031, 4.1, 10.5, 247.4."""
    if value is None or value == 0 or value >= 1e6:  # extreme: 0 past exp's range
        return f"{value:.2g}" if value is not None else "?"
    decimals = max(1, 1 - math.floor(math.log10(value)))
    return f"{value:.{decimals}f}"
