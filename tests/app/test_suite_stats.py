"""Generations to success over seeds: median, quartiles, bootstrap interval, censoring."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symnav.app.experiments.suite_stats import Summary, format_value, summarise, to_json

REPRODUCIBLE = settings(max_examples=60, deadline=None, derandomize=True, database=None)


def _inf(value: float | None) -> float:
    return math.inf if value is None else value


def test_odd_n_without_censoring():
    s = summarise([3, 1, 5, 2, 4], 10)
    # sorted 1 2 3 4 5: median at index 2; quartiles at indices 1 and 3
    assert (s.n, s.successes, s.median, s.iqr, s.limit) == (5, 5, 3.0, (2.0, 4.0), 10)


def test_even_n_interpolates():
    s = summarise([4, 1, 3, 2], 10)
    # indices (n-1)q: 1.5 -> 2.5, 0.75 -> 1.75, 2.25 -> 3.25
    assert (s.median, s.iqr) == (2.5, (1.75, 3.25))
    assert s.text().startswith("2.5 (IQR 1.8-3.2, ")


def test_text_of_a_small_uncensored_sample():
    # sorted 6 6 6 7 8: median 6, quartiles 6 and 7. A resample's median is 6 with
    # probability 0.68 and 8 with probability 0.058 (> 0.025): the interval is 6-8.
    s = summarise([6, 6, 6, 8, 7], 100)
    assert (s.median, s.iqr, s.ci95) == (6.0, (6.0, 7.0), (6.0, 8.0))
    assert s.text() == "6 (IQR 6-7, 95 % CI 6-8)"


def test_a_censored_middle_makes_the_median_unknown():
    # sorted 10 20 inf inf inf: the median and upper quartile are censored; a resample's
    # median is 10 with probability 0.058 (> 0.025) and censored with 0.68.
    s = summarise([10, None, 20, None, None], 50)
    assert (s.n, s.successes) == (5, 2)
    assert (s.median, s.iqr, s.ci95) == (None, (20.0, None), (10.0, None))
    assert s.text() == ">50 (IQR 20->50, 95 % CI 10->50)"


def test_a_percentile_on_an_observed_value_beside_a_censored_one_is_that_value():
    # sorted 1 2 inf: the median sits exactly on 2 (np.percentile with inf would give nan)
    s = summarise([2, None, 1], 10)
    assert (s.median, s.iqr) == (2.0, (1.5, None))
    assert summarise([1, 2, 3, None], 10).median == 2.5  # between two observed values
    assert summarise([1, 2, None, None], 10).median is None  # between 2 and a censored one


def test_one_run():
    assert summarise([7], 10) == Summary(1, 1, 7.0, (7.0, 7.0), (7.0, 7.0), 10, (7,))
    assert summarise([7], 10).text() == "7 (IQR 7-7, 95 % CI 7-7)"
    assert summarise([None], 10) == Summary(1, 0, None, (None, None), (None, None), 10, (None,))


def test_all_censored():
    s = summarise([None] * 4, 30)
    assert (s.n, s.successes, s.median, s.iqr, s.ci95) == (4, 0, None, (None,) * 2, (None,) * 2)
    assert s.text() == ">30 (IQR >30->30, 95 % CI >30->30)"


def test_no_runs():
    s = summarise([], 5)
    assert s == Summary(0, 0, None, (None, None), (None, None), 5)
    assert s.text() == "no runs"


def test_the_limit_itself_is_a_success():
    s = summarise([5, 5, 5], 5)
    assert (s.successes, s.median, s.text()) == (3, 5.0, "5 (IQR 5-5, 95 % CI 5-5)")


def test_statistics_are_python_floats():
    s = summarise(np.array([3, 4, 5]), 10)
    assert all(type(v) is float for v in (s.median, *s.iqr, *s.ci95))


def test_the_bootstrap_is_deterministic_per_seed():
    values = [3, 9, 4, 12, 5, 30, 7, 8, None, 6, 11, 2]
    ci = summarise(values, 40, seed=3).ci95
    assert summarise(values, 40, seed=3).ci95 == ci
    others = {summarise(values, 40, resamples=50, seed=s).ci95 for s in range(6)}
    assert len(others) > 1  # the seed matters


def test_the_interval_of_a_spread_sample():
    s = summarise(list(range(1, 21)), 20, seed=0)
    assert s.median == 10.5
    lo, hi = s.ci95
    assert 1 <= lo < 10.5 < hi <= 20
    assert s.ci95 == summarise(list(range(20, 0, -1)), 20, seed=0).ci95  # order-free


def test_integral_floats_and_numpy_integers_are_whole_numbers():
    assert summarise([3.0, np.int64(5), 4], 10.0) == summarise([3, 5, 4], 10)


@pytest.mark.parametrize(
    ("values", "limit", "options", "message"),
    [
        ([1], 0, {}, "limit: expected a whole number >= 1 (got 0)"),
        ([1], 2.5, {}, "limit: expected a whole number >= 1 (got 2.5)"),
        ([1], True, {}, "limit: expected a whole number >= 1 (got True)"),
        ([1], "9", {}, "limit: expected a whole number >= 1 (got '9')"),
        ([1, 0], 10, {}, "values[1]: expected None or a whole number from 1 to 10 (got 0)"),
        ([11], 10, {}, "values[0]: expected None or a whole number from 1 to 10 (got 11)"),
        ([2.5], 10, {}, "values[0]: expected None or a whole number from 1 to 10 (got 2.5)"),
        ([math.inf], 10, {}, "values[0]: expected None or a whole number from 1 to 10 (got inf)"),
        ([False], 10, {}, "values[0]: expected None or a whole number from 1 to 10 (got False)"),
        ("12", 10, {}, "values: expected a sequence of whole numbers or None (got '12')"),
        (5, 10, {}, "values: expected a sequence of whole numbers or None (got 5)"),
        ([1], 10, {"resamples": 0}, "resamples: expected a whole number from 1 to 100000 (got 0)"),
        ([1], 10, {"seed": -1}, "seed: expected a whole number >= 0 (got -1)"),
    ],
)
def test_invalid_input_is_named(values, limit, options, message):
    with pytest.raises(ValueError) as caught:
        summarise(values, limit, **options)
    assert str(caught.value) == message


def test_format_value():
    assert [format_value(v, 60) for v in (6.0, 6, 2.5, 1.75, 6.25, 7.96, None)] == [
        "6", "6", "2.5", "1.8", "6.2", "8.0", ">60",
    ]  # fmt: skip


def test_to_json():
    data = to_json(summarise([10, None, 20, None, None], 50))
    assert data == {
        "median": None,
        "iqr": [20.0, None],
        "ci95": [10.0, None],
        "successes": 2,
        "n": 5,
        "limit": 50,
    }
    assert json.loads(json.dumps(data)) == data


generations = st.lists(st.integers(1, 30), min_size=1, max_size=12)
censorable = st.lists(st.one_of(st.none(), st.integers(1, 30)), min_size=1, max_size=12)


@REPRODUCIBLE
@given(generations)
def test_quartiles_bracket_the_median(values):
    s = summarise(values, 30, resamples=200)
    assert s.iqr[0] <= s.median <= s.iqr[1]


@REPRODUCIBLE
@given(generations, st.integers(0, 2**32))
def test_the_interval_holds_the_median_within_the_observed_range(values, seed):
    s = summarise(values, 30, resamples=200, seed=seed)
    assert min(values) <= s.ci95[0] <= s.median <= s.ci95[1] <= max(values)


@REPRODUCIBLE
@given(censorable)
def test_a_censored_value_never_lowers_the_median(values):
    before = summarise(values, 30, resamples=20).median
    after = summarise([*values, None], 30, resamples=20).median
    assert _inf(after) >= _inf(before)


@REPRODUCIBLE
@given(censorable)
def test_statistics_are_ordered_and_none_only_when_censored(values):
    s = summarise(values, 30, resamples=200)
    assert s.successes == sum(v is not None for v in values)
    assert _inf(s.iqr[0]) <= _inf(s.median) <= _inf(s.iqr[1])
    assert _inf(s.ci95[0]) <= _inf(s.ci95[1])
    if s.successes == s.n:
        assert None not in (s.median, *s.iqr, *s.ci95)
