"""The claim rules: verdicts on hand-made tables, censored medians, checks, descriptions."""

from __future__ import annotations

import pytest

from symnav.app.experiments.suite_stats import summarise
from symnav.app.experiments.verdicts import (
    TESTS,
    VERDICTS,
    Judgement,
    RuleError,
    check_rule,
    describe,
    judge,
    judge_rate,
)

HOLDS, PARTLY, INCONCLUSIVE, FAILS = VERDICTS
LIMIT = 60
C = None  # a censored run


def table(kind: str = "symmetric", **settings: list[int | None]) -> dict:
    """(setting, kind) -> Summary of the runs given per setting (a median is the middle run)."""
    return {(s, kind): summarise(runs, LIMIT, resamples=20) for s, runs in settings.items()}


def both(sym: dict, unc: dict) -> dict:
    return {**table("symmetric", **sym), **table("unconstrained", **unc)}


def verdict(rule: dict, t: dict) -> str:
    return judge(rule, t).verdict


# ---- median_at_most, median_above ---------------------------------------------------------

AT_MOST = {"test": "median_at_most", "kind": "symmetric", "value": 5}


def test_median_at_most():
    assert judge(AT_MOST, table(map1=[1, 1, 2], map2=[4, 5, 9])) == Judgement(
        HOLDS, "symmetric medians: map1 1, map2 5; 2 of 2 at most 5"
    )
    assert judge(AT_MOST, table(map1=[1, 1, 2], map2=[C, C, 3])) == Judgement(
        PARTLY, "symmetric medians: map1 1, map2 >60; 1 of 2 at most 5"
    )
    assert verdict(AT_MOST, table(map1=[6, 6, 6], map2=[7, 8, 9])) == FAILS


def test_a_censored_median_is_above_any_value():
    rule = {**AT_MOST, "value": 1000}  # above the limit: a censored median still fails it
    assert judge(rule, table(map1=[C, C, C])) == Judgement(
        FAILS, "symmetric medians: map1 >60; 0 of 1 at most 1000"
    )


def test_listed_settings_only():
    t = table(map1=[1, 1, 1], map2=[C, C, C], map3=[2, 2, 2])
    assert verdict({**AT_MOST, "settings": ["map1", "map3"]}, t) == HOLDS
    assert judge({**AT_MOST, "settings": ["map3"]}, t).measured == (
        "symmetric medians: map3 2; 1 of 1 at most 5"
    )


def test_a_fractional_median_and_value_are_shown_as_they_are():
    rule = {**AT_MOST, "value": 2.5}
    assert judge(rule, table(map1=[2, 3])) == Judgement(
        HOLDS, "symmetric medians: map1 2.5; 1 of 1 at most 2.5"
    )


ABOVE = {"test": "median_above", "kind": "symmetric", "value": 5}


def test_median_above():
    assert judge(ABOVE, table(map1=[6, 6, 7], map2=[C, C, 1])) == Judgement(
        HOLDS, "symmetric medians: map1 6, map2 >60; 2 of 2 above 5"
    )
    assert verdict(ABOVE, table(map1=[6, 6, 7], map2=[5, 5, 5])) == PARTLY
    assert judge(ABOVE, table(map1=[1, 2, 3], map2=[5, 5, 5])) == Judgement(
        FAILS, "symmetric medians: map1 2, map2 5; 0 of 2 above 5"
    )


# ---- never_succeeds -----------------------------------------------------------------------

NEVER = {"test": "never_succeeds", "kind": "unconstrained"}


def test_never_succeeds():
    t = table("unconstrained", map1=[C, C, C], map2=[C, C])
    assert judge(NEVER, t) == Judgement(
        HOLDS, "unconstrained runs that succeeded: map1 0/3, map2 0/2"
    )
    t = table("unconstrained", map1=[C, C, C], map2=[3, 4])
    assert judge(NEVER, t) == Judgement(
        PARTLY, "unconstrained runs that succeeded: map1 0/3, map2 2/2"
    )
    assert verdict(NEVER, table("unconstrained", map1=[1, C, 2])) == PARTLY
    assert judge(NEVER, table("unconstrained", map1=[1, 2], map2=[3, 4])) == Judgement(
        FAILS, "unconstrained runs that succeeded: map1 2/2, map2 2/2"
    )


# ---- faster_than (log-rank, app/experiments/survival.py) --------------------------------------

FASTER = {"test": "faster_than", "kind": "symmetric", "than": "unconstrained"}
TEN_FAST, TEN_SLOW = [2, 3, 2, 2, 1, 2, 3, 2, 2, 2], [9, 12, 8, 10, 11, 9, 13, 10, 9, 12]


def test_faster_than_holds_when_every_setting_differs_significantly():
    t = both({"map1": TEN_FAST, "map2": TEN_FAST}, {"map1": TEN_SLOW, "map2": [C] * 10})
    judged = judge(FASTER, t)
    assert judged.verdict == HOLDS
    assert judged.measured.startswith("symmetric vs unconstrained: map1 2 vs 10, HR ")
    assert "map2 2 vs >60, HR " in judged.measured
    assert judged.measured.endswith("; faster shown on 2 of 2, the opposite on 0")


def test_faster_than_on_three_seeds_is_inconclusive_and_a_tie_shows_nothing():
    t = both({"map1": [1, 2, 3], "map2": [4, 4, 4]}, {"map1": [3, 3, 3], "map2": [C, C, C]})
    assert judge(FASTER, t) == Judgement(  # map1's medians are apart, but 3 seeds prove nothing
        PARTLY,
        "symmetric vs unconstrained: map1 2 vs 3, HR 9.4 (95 % CI 0.57-155.2), p = 0.12; "
        "map2 4 vs >60, HR 28.0 (95 % CI 1.5-520.6), p = 0.025; faster shown on 1 of 2, the "
        "opposite on 0",
    )
    t = both({"map1": TEN_FAST, "map2": [1] * 10}, {"map1": TEN_SLOW, "map2": [1] * 10})
    judged = judge(FASTER, t)
    assert judged.verdict == PARTLY  # shown on map1, a tie on map2
    assert "map2 1 vs 1, no information (every run succeeded at generation 1)" in judged.measured


def test_faster_than_does_not_hold_when_the_opposite_is_significant():
    t = both({"map1": TEN_SLOW}, {"map1": TEN_FAST})
    judged = judge(FASTER, t)
    assert judged.verdict == FAILS
    assert judged.measured.endswith("faster shown on 0 of 1, the opposite on 1")


def test_two_censored_samples_give_no_information():
    t = both({"map1": [C] * 5}, {"map1": [C] * 5})
    assert judge(FASTER, t) == Judgement(
        INCONCLUSIVE,
        "symmetric vs unconstrained: map1 >60 vs >60, no information (no successes); "
        "faster shown on 0 of 1, the opposite on 0",
    )


# ---- fewest --------------------------------------------------------------------------------

FEWEST = {"test": "fewest", "setting": "map2", "kind": "symmetric"}


def test_fewest_holds_when_fewer_than_each_other_setting():
    t = table(map1=TEN_SLOW, map2=TEN_FAST, map3=[C] * 10)
    judged = judge(FEWEST, t)
    assert judged.verdict == HOLDS
    assert judged.measured.startswith("symmetric medians: map1 10, map2 2, map3 >60; map2 vs map1")
    assert judged.measured.endswith("fewer shown on 2 of 2, the opposite on 0")


def test_fewest_among_names_the_settings_compared():
    t = table(map1=[1] * 10, map2=TEN_FAST, map3=[C] * 10)
    assert verdict(FEWEST, t) == FAILS  # map1 is significantly fewer than map2
    assert verdict({**FEWEST, "among": ["map2", "map3"]}, t) == HOLDS  # map1 not compared


def test_fewest_than_some_only_is_inconclusive():
    t = table(map1=TEN_FAST, map2=TEN_FAST, map3=[C] * 10)
    judged = judge(FEWEST, t)
    assert judged.verdict == INCONCLUSIVE
    assert judged.measured.endswith("fewer shown on 1 of 2, the opposite on 0")


def test_a_censored_setting_is_never_shown_fewest():
    t = table(map1=[C] * 4, map2=[C] * 4)
    assert judge(FEWEST, t) == Judgement(
        INCONCLUSIVE,
        "symmetric medians: map1 >60, map2 >60; map2 vs map1 >60 vs >60, no information "
        "(no successes); fewer shown on 0 of 1, the opposite on 0",
    )


# ---- decreasing ----------------------------------------------------------------------------

DECREASING = {
    "test": "decreasing",
    "kind": "symmetric",
    "settings": ["beams5", "beams9", "beams25"],
}


def test_decreasing():
    t = table(beams5=[C] * 10, beams9=TEN_SLOW, beams25=TEN_FAST)
    judged = judge(DECREASING, t)
    assert judged.verdict == HOLDS
    assert judged.measured.startswith(
        "symmetric medians in order: beams5 >60, beams9 10, beams25 2 (non-increasing); "
        "beams25 vs beams5 2 vs >60, HR "
    )
    t = table(beams5=TEN_SLOW, beams9=[1] * 10, beams25=TEN_FAST)
    assert verdict(DECREASING, t) == PARTLY  # the last sooner than the first, not monotone
    t = table(beams5=[5, 5], beams9=[5, 5], beams25=[4, 4])
    assert verdict(DECREASING, t) == INCONCLUSIVE


def test_decreasing_with_a_censored_last_does_not_hold():
    t = table(beams5=TEN_FAST, beams9=TEN_FAST, beams25=[C] * 10)
    judged = judge(DECREASING, t)
    assert judged.verdict == FAILS
    assert "(not monotone); beams25 vs beams5 >60 vs 2, HR " in judged.measured


# ---- slower_group --------------------------------------------------------------------------

SLOWER = {"test": "slower_group", "kind": "symmetric", "slow": ["map7", "map8"], "fast": ["map1"]}


def test_slower_group():
    t = table(map1=TEN_FAST, map7=TEN_SLOW, map8=[C] * 10)
    judged = judge(SLOWER, t)
    assert judged.verdict == HOLDS
    assert judged.measured.startswith(
        "symmetric medians: slow map7 10, map8 >60; fast map1 2; min slow 10 vs 2 x max fast 2 "
        "= 4; fast sooner: map1 vs map7 2 vs 10, HR "
    )
    assert judged.measured.endswith("shown on 2 of 2, the opposite on 0")
    t = table(map1=[4] * 10, map7=[7] * 10, map8=[C] * 10)
    assert verdict(SLOWER, t) == PARTLY  # significantly slower, but not twice the generations
    assert verdict({**SLOWER, "factor": 1.5}, t) == HOLDS
    t = table(map1=[3, 4], map7=[4, 5], map8=[5, 6])
    assert verdict(SLOWER, t) == INCONCLUSIVE


def test_a_slow_group_significantly_faster_does_not_hold():
    t = table(map1=TEN_SLOW, map7=TEN_FAST, map8=TEN_FAST)
    judged = judge(SLOWER, t)
    assert judged.verdict == FAILS
    assert judged.measured.endswith("shown on 0 of 2, the opposite on 2")


# ---- all_of --------------------------------------------------------------------------------

T = table(map1=[1, 1, 1], map2=[9, 9, 9])
YES = {"test": "median_at_most", "kind": "symmetric", "value": 9}  # holds on T
SOME = {"test": "median_at_most", "kind": "symmetric", "value": 5}  # partly on T
NO = {"test": "median_above", "kind": "symmetric", "value": 9}  # does not hold on T


@pytest.mark.parametrize(
    ("rules", "expected"),
    [
        ([YES, YES], HOLDS),
        ([YES, SOME], PARTLY),
        ([YES, NO], PARTLY),
        ([SOME, SOME], PARTLY),
        ([SOME, NO], PARTLY),
        ([NO, NO], FAILS),
        ([NO], FAILS),
        ([YES], HOLDS),
    ],
)
def test_all_of(rules, expected):
    assert verdict({"test": "all_of", "rules": rules}, T) == expected


def test_all_of_shows_each_part_with_its_verdict():
    assert judge({"test": "all_of", "rules": [YES, NO]}, T) == Judgement(
        PARTLY,
        "symmetric medians: map1 1, map2 9; 2 of 2 at most 9 (holds); "
        "symmetric medians: map1 1, map2 9; 0 of 2 above 9 (does not hold)",
    )


def test_all_of_nests():
    inner = {"test": "all_of", "rules": [YES, YES]}
    assert verdict({"test": "all_of", "rules": [inner, YES]}, T) == HOLDS


# ---- judge errors --------------------------------------------------------------------------


def test_judge_checks_the_rule_against_the_table():
    with pytest.raises(RuleError, match=r"^kind: must be a kind of the experiment: symmetric "):
        judge({**AT_MOST, "kind": "unconstrained"}, T)
    with pytest.raises(RuleError, match=r"^settings\[0\]: must be a setting of the experiment: "):
        judge({**AT_MOST, "settings": ["map9"]}, T)


def test_judge_names_a_missing_result():
    t = both({"map1": [1], "map2": [2]}, {"map1": [3]})
    with pytest.raises(RuleError) as caught:
        judge(FASTER, t)
    assert str(caught.value) == "no results for setting 'map2', kind 'unconstrained'"
    with pytest.raises(RuleError) as caught:
        judge(AT_MOST, table(map1=[]))
    assert str(caught.value) == "no runs for setting 'map1', kind 'symmetric'"


def test_judge_refuses_a_rate_rule():
    with pytest.raises(RuleError) as caught:
        judge(RATE, T)
    assert (
        str(caught.value) == "test: success_rate_at_least is judged on evaluations: use judge_rate"
    )


# ---- success_rate_at_least -----------------------------------------------------------------

RATE = {"test": "success_rate_at_least", "value": 0.9, "tracks": ["map7", "generated:100"]}


def test_judge_rate():
    assert judge_rate(RATE, 0.95, 20) == Judgement(
        HOLDS, "success rate 0.95 over 20 drives (needed >= 0.9)"
    )
    assert judge_rate(RATE, 0.9, 10).verdict == HOLDS
    assert judge_rate(RATE, 0.85, 20) == Judgement(
        PARTLY, "success rate 0.85 over 20 drives (needed >= 0.9)"
    )
    assert judge_rate(RATE, 0, 20) == Judgement(
        FAILS, "success rate 0 over 20 drives (needed >= 0.9)"
    )
    assert judge_rate({**RATE, "value": 0}, 0.0, 5).verdict == HOLDS


def test_no_drives_do_not_hold():
    assert judge_rate(RATE, 0.0, 0) == Judgement(
        FAILS, "no drives of map7, generated:100 (needed >= 0.9)"
    )


def test_judge_rate_never_rounds_across_the_threshold():
    assert judge_rate(RATE, 0.8999, 10000).measured == (
        "success rate 0.8999 over 10000 drives (needed >= 0.9)"
    )
    assert judge_rate(RATE, 2 / 3, 3).measured == (
        "success rate 0.667 over 3 drives (needed >= 0.9)"
    )


@pytest.mark.parametrize(
    ("rule", "rate", "count", "message"),
    [
        (
            AT_MOST,
            0.5,
            2,
            "test: judge_rate judges success_rate_at_least only (got 'median_at_most')",
        ),
        ({**RATE, "value": 2}, 0.5, 2, "value: must be <= 1 (got 2)"),
        (RATE, 1.5, 2, "rate: expected a number from 0 to 1 (got 1.5)"),
        (RATE, float("nan"), 2, "rate: expected a number from 0 to 1 (got nan)"),
        (RATE, 0.5, -1, "count: expected a whole number >= 0 (got -1)"),
        (RATE, 0.5, 2.0, "count: expected a whole number >= 0 (got 2.0)"),
        (
            {**RATE, "kind": "symmetric"},
            0.5,
            2,
            "kind: unknown key for success_rate_at_least (allowed: test, value, tracks, each_run)",
        ),
    ],
)
def test_judge_rate_errors(rule, rate, count, message):
    with pytest.raises(ValueError) as caught:
        judge_rate(rule, rate, count)
    assert str(caught.value) == message


# ---- check_rule ----------------------------------------------------------------------------

SETTINGS = ["map1", "map2", "map3"]
KINDS = ["symmetric", "unconstrained"]

VALID = [
    AT_MOST,
    {**AT_MOST, "settings": ["map1"], "value": 2.5},
    ABOVE,
    NEVER,
    {**NEVER, "settings": ["map2", "map3"]},
    FASTER,
    FEWEST,
    {"test": "decreasing", "kind": "symmetric", "settings": ["map3", "map1"]},
    {"test": "slower_group", "kind": "symmetric", "slow": ["map3"], "fast": ["map1"]},
    {"test": "slower_group", "kind": "symmetric", "slow": ["map3"], "fast": ["map1"], "factor": 3},
    {"test": "all_of", "rules": [AT_MOST, {"test": "all_of", "rules": [NEVER]}]},
    RATE,
    {**RATE, "value": 1},
]


@pytest.mark.parametrize("rule", VALID)
def test_check_rule_accepts(rule):
    check_rule(rule, SETTINGS, KINDS)


def test_every_test_is_covered():
    assert {r["test"] for r in VALID} == set(TESTS)


@pytest.mark.parametrize(
    ("rule", "message"),
    [
        ([1, 2], "expected a mapping with a test (got [1, 2])"),
        ({"kind": "symmetric"}, "test: missing (one of median_at_most, median_above, "
         "never_succeeds, faster_than, fewest, decreasing, slower_group, all_of, "
         "success_rate_at_least)"),
        ({"test": "median_below"}, "test: must be one of median_at_most, median_above, "
         "never_succeeds, faster_than, fewest, decreasing, slower_group, all_of, "
         "success_rate_at_least (got 'median_below')"),
        ({"test": ["x"]}, "test: must be one of median_at_most, median_above, never_succeeds, "
         "faster_than, fewest, decreasing, slower_group, all_of, success_rate_at_least "
         "(got ['x'])"),
        ({**AT_MOST, "setings": ["map1"]}, "setings: unknown key for median_at_most "
         "(allowed: test, kind, value, settings, at_least)"),
        ({**AT_MOST, 3: "x"}, "3: unknown key for median_at_most (allowed: test, kind, value, "
         "settings, at_least)"),
        ({"test": "median_at_most", "kind": "symmetric"}, "value: missing (required for "
         "median_at_most: kind, value)"),
        ({"test": "fewest", "kind": "symmetric"}, "setting: missing (required for fewest: "
         "setting, kind)"),
        ({**AT_MOST, "kind": "odd"}, "kind: must be a kind of the experiment: symmetric, "
         "unconstrained (got 'odd')"),
        ({**AT_MOST, "kind": 3}, "kind: must be a kind of the experiment: symmetric, "
         "unconstrained (got 3)"),
        ({**FASTER, "than": "odd"}, "than: must be a kind of the experiment: symmetric, "
         "unconstrained (got 'odd')"),
        ({**FASTER, "than": "symmetric"}, "than: must differ from kind (got 'symmetric')"),
        ({**FEWEST, "setting": "map9"}, "setting: must be a setting of the experiment: map1, "
         "map2, map3 (got 'map9')"),
        ({**AT_MOST, "settings": "map1"}, "settings: expected a non-empty list of settings "
         "(got 'map1')"),
        ({**AT_MOST, "settings": []}, "settings: expected a non-empty list of settings (got [])"),
        ({**AT_MOST, "settings": ["map1", "map9"]}, "settings[1]: must be a setting of the "
         "experiment: map1, map2, map3 (got 'map9')"),
        ({**AT_MOST, "settings": ["map1", None]}, "settings[1]: must be a setting of the "
         "experiment: map1, map2, map3 (got None)"),
        ({**AT_MOST, "value": "8"}, "value: expected a number (got '8')"),
        ({**AT_MOST, "value": True}, "value: expected a number (got True)"),
        ({**AT_MOST, "value": float("inf")}, "value: expected a finite number (got inf)"),
        ({**AT_MOST, "value": 10**400}, "value: expected a finite number (got an integer of "
         "about 401 digits)"),
        ({"test": "decreasing", "kind": "symmetric", "settings": ["map1"]}, "settings: expected "
         "at least 2 settings (got 1)"),
        ({"test": "slower_group", "kind": "symmetric", "slow": ["map1"], "fast": []}, "fast: "
         "expected a non-empty list of settings (got [])"),
        ({"test": "slower_group", "kind": "symmetric", "slow": ["map1"], "fast": ["map2"],
          "factor": 0}, "factor: must be > 0 (got 0)"),
        ({"test": "all_of", "rules": []}, "rules: expected a non-empty list of rules (got [])"),
        ({"test": "all_of", "rules": {"test": "fewest"}}, "rules: expected a non-empty list of "
         "rules (got {'test': 'fewest'})"),
        ({"test": "all_of", "rules": [AT_MOST, {**AT_MOST, "kind": "odd"}]}, "rules[1]: kind: "
         "must be a kind of the experiment: symmetric, unconstrained (got 'odd')"),
        ({"test": "all_of", "rules": [{"test": "all_of", "rules": ["x"]}]}, "rules[0]: rules[0]: "
         "expected a mapping with a test (got 'x')"),
        ({"test": "all_of", "rules": [RATE]}, "rules[0]: success_rate_at_least is judged on "
         "evaluations, not in all_of"),
        ({**RATE, "value": 1.5}, "value: must be <= 1 (got 1.5)"),
        ({**RATE, "value": -0.1}, "value: must be >= 0 (got -0.1)"),
        ({"test": "success_rate_at_least", "value": 1}, "tracks: missing (required for "
         "success_rate_at_least: value, tracks)"),
        ({**RATE, "tracks": "map7"}, "tracks: expected a non-empty list of track entries "
         "(got 'map7')"),
        ({**RATE, "tracks": []}, "tracks: expected a non-empty list of track entries (got [])"),
        ({**RATE, "tracks": ["map7", " "]}, "tracks[1]: expected a track entry, a non-empty "
         "string (got ' ')"),
        ({**RATE, "settings": ["map1"]}, "settings: unknown key for success_rate_at_least "
         "(allowed: test, value, tracks, each_run)"),
    ],
)  # fmt: skip
def test_check_rule_names_the_problem(rule, message):
    with pytest.raises(RuleError) as caught:
        check_rule(rule, SETTINGS, KINDS)
    assert str(caught.value) == message
    assert "\n" not in message


def test_rule_error_is_a_value_error():
    assert issubclass(RuleError, ValueError)


# ---- describe ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("rule", "words"),
    [
        (AT_MOST, "symmetric median <= 5 on every setting"),
        ({**AT_MOST, "value": 2.5, "settings": ["map1", "map2"]},
         "symmetric median <= 2.5 on map1, map2"),
        (ABOVE, "symmetric median > 5 on every setting"),
        (NEVER, "unconstrained never succeeds on every setting"),
        ({**NEVER, "settings": ["map3"]}, "unconstrained never succeeds on map3"),
        (FASTER, "symmetric succeeds in significantly fewer generations than unconstrained on "
         "every setting (log-rank, two-sided, alpha 0.05)"),
        (FEWEST, "map2 needs significantly fewer symmetric generations than every other setting "
         "(log-rank, two-sided, alpha 0.05)"),
        ({**FEWEST, "among": ["map1", "map2", "map3"]}, "map2 needs significantly fewer "
         "symmetric generations than each of map1, map3 (log-rank, two-sided, alpha 0.05)"),
        (DECREASING, "symmetric median non-increasing along beams5, beams9, beams25, and beams25 "
         "significantly sooner than beams5 (log-rank, two-sided, alpha 0.05)"),
        (SLOWER, "symmetric on each of map7, map8 significantly slower than on each of map1 "
         "(log-rank, two-sided, alpha 0.05), medians >= 2 x"),
        ({**SLOWER, "factor": 1.5}, "symmetric on each of map7, map8 significantly slower than "
         "on each of map1 (log-rank, two-sided, alpha 0.05), medians >= 1.5 x"),
        ({**AT_MOST, "at_least": 6}, "symmetric median <= 5 on at least 6 of the settings"),
        ({"test": "all_of", "rules": [YES, NO]},
         "all of: symmetric median <= 9 on every setting; symmetric median > 9 on every setting"),
        (RATE, "success rate driving map7, generated:100 >= 0.9"),
        ({**RATE, "value": 1.0}, "success rate driving map7, generated:100 >= 1"),
    ],
)  # fmt: skip
def test_describe(rule, words):
    assert describe(rule) == words


def test_describe_refuses_an_unknown_test():
    with pytest.raises(RuleError, match=r"^test: must be one of "):
        describe({"test": "nope"})


def test_decreasing_with_censored_samples():
    never = summarise([None, None], 20)
    t = {("a", "symmetric"): never, ("b", "symmetric"): never}
    rule = {"test": "decreasing", "kind": "symmetric", "settings": ["a", "b"]}
    assert judge(rule, t).verdict == INCONCLUSIVE  # no success: no information
    t[("b", "symmetric")] = summarise([3, 4], 20)
    assert judge(rule, t).verdict == INCONCLUSIVE  # two seeds: not significant
    t = {("a", "symmetric"): summarise([None] * 8, 20), ("b", "symmetric"): summarise([3] * 8, 20)}
    assert judge(rule, t).verdict == HOLDS


def test_median_at_most_on_at_least_some_settings():
    rule = {**AT_MOST, "at_least": 2}
    t = table(map1=[1, 1], map2=[5, 5], map3=[C, C])
    assert judge(rule, t) == Judgement(
        HOLDS, "symmetric medians: map1 1, map2 5, map3 >60; 2 of 3 at most 5 (needed 2)"
    )
    assert judge({**rule, "at_least": 3}, t).verdict == FAILS
    with pytest.raises(RuleError, match=r"^at_least: must be at most the 2 settings listed"):
        check_rule({**rule, "at_least": 3, "settings": ["map1", "map2"]}, SETTINGS, KINDS)
    with pytest.raises(RuleError, match=r"^at_least: must be >= 1 \(got 0\)$"):
        check_rule({**rule, "at_least": 0}, SETTINGS, KINDS)
    with pytest.raises(RuleError, match=r"^at_least: expected a whole number \(got 2\.5\)$"):
        check_rule({**rule, "at_least": 2.5}, SETTINGS, KINDS)
    whole = {**rule, "at_least": 2.0}  # a whole number written as 2.0 reads as 2
    check_rule(whole, SETTINGS, KINDS)
    assert describe(whole) == "symmetric median <= 5 on at least 2 of the settings"
    assert judge(whole, t).measured.endswith("2 of 3 at most 5 (needed 2)")


def test_all_of_combines_the_four_verdicts():
    fails = {"test": "median_above", "kind": "symmetric", "value": 100}
    holds = {"test": "median_at_most", "kind": "symmetric", "value": 100}
    unsure = {"test": "fewest", "kind": "symmetric", "setting": "map1"}
    t = table(map1=[3, 4], map2=[4, 5])
    assert verdict({"test": "all_of", "rules": [holds, holds]}, t) == HOLDS
    assert verdict({"test": "all_of", "rules": [holds, fails]}, t) == PARTLY
    assert verdict({"test": "all_of", "rules": [fails, unsure]}, t) == FAILS
    assert verdict({"test": "all_of", "rules": [holds, unsure]}, t) == INCONCLUSIVE
