"""The log-rank comparison of censored generation counts, and Holm's adjustment."""

from __future__ import annotations

import math

import pytest

from symnav.app.experiments.survival import ALPHA, Comparison, holm, logrank

Z95 = 1.959963984540054
TIGHT = 1e-12  # relative tolerance of every hand-worked or scipy value

# Worked by hand. limit 4; a = [1, 2, 2, None], b = [2, 3, None] (None is at risk throughout):
#
#   t | n_a n_b  n | d_a d_b d | E_a = d n_a / n | V = d (n_a/n)(n_b/n)(n-d)/(n-1)
#   1 |  4   3   7 |  1   0  1 |  4/7            | (4/7)(3/7)(6/6)       = 12/49
#   2 |  3   3   6 |  2   1  3 |  3/2            | 3 (1/2)(1/2)(3/5)     = 9/20
#   3 |  1   2   3 |  0   1  1 |  1/3            | (1/3)(2/3)(2/2)       = 2/9
#
#   O_a = 3, E_a = 4/7 + 3/2 + 1/3 = 101/42, O_a - E_a = 25/42
#   V = 12/49 + 9/20 + 2/9 = (2160 + 3969 + 1960) / 8820 = 8089/8820
EX1 = ([1, 2, 2, None], [2, 3, None], 4)
EX1_U, EX1_V = 25 / 42, 8089 / 8820

# Worked by hand. limit 3; a = [3, None, 1], b = [3, 3, None, 2]: events at the limit itself,
# where the runs censored at 3 are still at risk (their true value is > 3):
#
#   t | n_a n_b  n | d_a d_b d | E_a   | V
#   1 |  3   4   7 |  1   0  1 |  3/7  | (3/7)(4/7)(6/6)       = 12/49
#   2 |  2   4   6 |  0   1  1 |  1/3  | (1/3)(2/3)(5/5)       = 2/9
#   3 |  2   3   5 |  1   2  3 |  6/5  | 3 (2/5)(3/5)(2/4)     = 9/25
#
#   O_a = 2, E_a = 3/7 + 1/3 + 6/5 = 206/105, O_a - E_a = 4/105
#   V = 12/49 + 2/9 + 9/25 = (2700 + 2450 + 3969) / 11025 = 9119/11025
EX2 = ([3, None, 1], [3, 3, None, 2], 3)
EX2_U, EX2_V = 4 / 105, 9119 / 11025

# Worked by hand. limit 100; a = [2] * 10, b = [None] * 10: one event time, t = 2, with
# n_a = n_b = 10, n = 20, d_a = d = 10: E_a = 10 * 10/20 = 5, O_a - E_a = 5,
# V = 10 (1/2)(1/2)(10/19) = 25/19; z = 5 / sqrt(25/19) = sqrt(19), log HR = 5 / V = 3.8.
SEPARATED = ([2] * 10, [None] * 10, 100)
SEP_U, SEP_V = 5.0, 25 / 19

# scipy.stats.logrank (scipy 1.17.1, numpy, in a throwaway virtualenv outside the project),
# each sample as CensoredData(uncensored=<the whole numbers>, right=[limit] * <its Nones>):
# (statistic, two-sided pvalue). scipy's statistic is (O_x - E_x) / sqrt(V) for its first
# sample x, the sign of ours; its alternative="greater" (x fails sooner) gave 0.2671181871087539,
# 0.48329411592127086 and 6.535922683381476e-06: half the two-sided p, so z > 0 is "a sooner".
SCIPY = {
    "ex1": (0.6215521787358919, 0.5342363742175078),
    "ex2": (0.04188768736621275, 0.9665882318425417),
    "separated": (4.358898943540674, 1.3071845366762953e-05),
    "separated_swapped": (-4.358898943540674, 1.3071845366762953e-05),
}


def _close(x: float | None, expected: float) -> bool:
    return x is not None and x == pytest.approx(expected, rel=TIGHT, abs=0)


def _check(c: Comparison, u: float, v: float) -> None:
    """z, p, HR and CI of `c` against the exact O_a - E_a = u and V = v."""
    z = u / math.sqrt(v)
    assert _close(c.z, z)
    assert _close(c.p_value, math.erfc(abs(z) / math.sqrt(2)))
    assert _close(c.hazard_ratio, math.exp(u / v))
    lo, hi = c.ci95
    assert _close(lo, math.exp(u / v - Z95 / math.sqrt(v)))
    assert _close(hi, math.exp(u / v + Z95 / math.sqrt(v)))


def test_first_hand_worked_example():
    c = logrank(*EX1)
    _check(c, EX1_U, EX1_V)
    assert (c.n_a, c.n_b, c.median_a, c.median_b, c.direction) == (4, 3, 2.0, 3.0, "same")
    assert c.text() == "HR 1.9 (95 % CI 0.25-14.8), p = 0.53"


def test_second_hand_worked_example_with_events_at_the_limit():
    c = logrank(*EX2)
    _check(c, EX2_U, EX2_V)
    assert (c.n_a, c.n_b, c.median_a, c.median_b, c.direction) == (3, 4, 3.0, 3.0, "same")
    assert c.text() == "HR 1.0 (95 % CI 0.12-9.0), p = 0.97"


def test_clearly_separated_samples():
    c = logrank(*SEPARATED)
    _check(c, SEP_U, SEP_V)
    assert _close(c.z, math.sqrt(19))
    assert _close(c.hazard_ratio, math.exp(3.8))
    assert (c.median_a, c.median_b, c.direction, c.n_a, c.n_b) == (2.0, None, "sooner", 10, 10)
    assert c.text() == "HR 44.7 (95 % CI 8.1-246.8), p < 0.001"


@pytest.mark.parametrize(
    "name, sample",
    [
        ("ex1", EX1),
        ("ex2", EX2),
        ("separated", SEPARATED),
        ("separated_swapped", (SEPARATED[1], SEPARATED[0], SEPARATED[2])),
    ],
)
def test_matches_scipy(name, sample):
    z, p = SCIPY[name]
    c = logrank(*sample)
    assert _close(c.z, z)
    assert _close(c.p_value, p)


@pytest.mark.parametrize("sample", [EX1, EX2, SEPARATED])
def test_swapping_negates_z_exactly_and_inverts_the_ratio(sample):
    a, b, limit = sample
    ab, ba = logrank(a, b, limit), logrank(b, a, limit)
    assert ba.z == -ab.z
    assert ba.p_value == ab.p_value
    assert _close(ba.hazard_ratio, 1 / ab.hazard_ratio)
    assert _close(ba.ci95[0], 1 / ab.ci95[1])
    assert _close(ba.ci95[1], 1 / ab.ci95[0])
    assert (ba.median_a, ba.median_b, ba.n_a, ba.n_b) == (ab.median_b, ab.median_a, ab.n_b, ab.n_a)
    flipped = {"sooner": "later", "later": "sooner", "same": "same"}
    assert ba.direction == flipped[ab.direction]


def test_separated_swapped_is_later():
    c = logrank(SEPARATED[1], SEPARATED[0], 100)
    assert c.direction == "later"
    assert c.text() == "HR 0.022 (95 % CI 0.0041-0.12), p < 0.001"


def test_identical_samples_are_the_same():
    runs = [1, 4, None, 2, 4, None]
    c = logrank(runs, list(runs), 10)
    assert (c.z, c.p_value, c.hazard_ratio, c.direction) == (0.0, 1.0, 1.0, "same")
    assert c.text().endswith("p = 1")


def test_all_censored_gives_no_information():
    c = logrank([None] * 3, [None] * 5, 50)
    assert c == Comparison(
        z=None,
        p_value=1.0,
        hazard_ratio=None,
        ci95=(None, None),
        median_a=None,
        median_b=None,
        direction="same",
        n_a=3,
        n_b=5,
    )
    assert c.text() == "no information (no successes)"


def test_every_run_tied_at_one_generation_gives_no_information():
    # t = 3: n = d = 3, so n - d = 0 and V = 0 (and O_a - E_a = 2 - 3 * 2/3 = 0)
    c = logrank([3, 3], [3.0], 5)
    assert (c.z, c.p_value, c.hazard_ratio, c.ci95, c.direction) == (
        None,
        1.0,
        None,
        (None, None),
        "same",
    )
    assert c.text() == "no information (every run succeeded at generation 3)"


def test_alpha_sets_the_verdict():
    assert ALPHA == 0.05
    assert logrank(*EX1).direction == "same"  # p = 0.53
    assert logrank(*EX1, alpha=0.6).direction == "sooner"
    assert logrank(EX1[1], EX1[0], 4, alpha=0.6).direction == "later"
    assert logrank(*SEPARATED, alpha=1e-6).direction == "same"  # p = 1.3e-5


def test_accepts_tuples_and_whole_floats():
    assert logrank(tuple(EX1[0]), (2.0, 3.0, None), 4.0) == logrank(*EX1)


@pytest.mark.parametrize(
    "a, b, limit, message",
    [
        ([1, 2, 0], [1], 100, "a[2]: expected None or a whole number from 1 to 100 (got 0)"),
        ([1], [5, 101], 100, "b[1]: expected None or a whole number from 1 to 100 (got 101)"),
        ([True], [1], 100, "a[0]: expected None or a whole number from 1 to 100 (got True)"),
        ([2.5], [1], 100, "a[0]: expected None or a whole number from 1 to 100 (got 2.5)"),
        ([1], ["3"], 100, "b[0]: expected None or a whole number from 1 to 100 (got '3')"),
        ("12", [1], 100, "a: expected a sequence of whole numbers or None (got '12')"),
        ([1], 7, 100, "b: expected a sequence of whole numbers or None (got 7)"),
        ([], [1], 100, "a: expected at least one run (got [])"),
        ([1], (), 100, "b: expected at least one run (got ())"),
        ([1], [1], 0, "limit: expected a whole number >= 1 (got 0)"),
        ([1], [1], 2.5, "limit: expected a whole number >= 1 (got 2.5)"),
    ],
)
def test_input_errors(a, b, limit, message):
    with pytest.raises(ValueError) as error:
        logrank(a, b, limit)
    assert str(error.value) == message


@pytest.mark.parametrize(
    "alpha, shown",
    [(0, "0"), (1.0, "1.0"), (1.5, "1.5"), (math.nan, "nan"), (True, "True"), ("0.05", "'0.05'")],
)
def test_alpha_errors(alpha, shown):
    with pytest.raises(ValueError) as error:
        logrank([1], [1], 10, alpha=alpha)
    assert str(error.value) == f"alpha: expected a number strictly between 0 and 1 (got {shown})"


def test_holm_known_example():
    # sorted 0.01, 0.03, 0.04: 3 * 0.01 = 0.03, 2 * 0.03 = 0.06, max(0.06, 1 * 0.04) = 0.06
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06], rel=TIGHT)


def test_holm_caps_at_one_and_keeps_ties_and_order():
    assert holm([0.5, 0.5]) == [1.0, 1.0]
    assert holm([0.02, 0.01, 0.02]) == pytest.approx([0.04, 0.03, 0.04], rel=TIGHT)
    assert holm([0.2]) == [0.2]
    assert holm([]) == []
    assert holm((0, 1)) == [0.0, 1.0]


@pytest.mark.parametrize(
    "p_values, message",
    [
        ([0.1, 1.5], "p_values[1]: expected a number from 0 to 1 (got 1.5)"),
        ([-0.01], "p_values[0]: expected a number from 0 to 1 (got -0.01)"),
        ([math.nan], "p_values[0]: expected a number from 0 to 1 (got nan)"),
        ([False], "p_values[0]: expected a number from 0 to 1 (got False)"),
        ("0.1", "p_values: expected a sequence of numbers from 0 to 1 (got '0.1')"),
        (0.1, "p_values: expected a sequence of numbers from 0 to 1 (got 0.1)"),
    ],
)
def test_holm_input_errors(p_values, message):
    with pytest.raises(ValueError) as error:
        holm(p_values)
    assert str(error.value) == message
