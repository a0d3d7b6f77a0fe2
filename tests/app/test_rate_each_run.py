"""success_rate_at_least with each_run: every run's rate must reach the value, not the pool."""

from __future__ import annotations

import pytest

from symnav.app.experiments.report import _judge
from symnav.app.experiments.verdicts import RuleError, check_rule, describe

RULE = {"test": "success_rate_at_least", "value": 0.95, "tracks": ["a", "b"], "each_run": True}


def _evaluation(run: str, track: str, rate: float, tracks: int = 100) -> dict:
    return {"run": f"runs/e/default/s/symmetric/{run}", "track": track, "tracks": tracks,
            "success_rate": rate}  # fmt: skip


def test_every_run_must_reach_the_value():
    found = [_evaluation("seed-0", "a", 0.92), _evaluation("seed-1", "a", 1.0),
             _evaluation("seed-0", "c", 0.0)]  # fmt: skip
    judged = _judge({**RULE, "tracks": ["a"]}, {}, found)
    assert (judged.verdict, judged.measured) == (
        "partly",
        "1 of 2 runs reach 0.95: seed-0 0.92, seed-1 1",
    )
    pooled = _judge({**RULE, "tracks": ["a"], "each_run": False}, {}, found)
    assert pooled.verdict == "holds"  # 192 of 200 drives pooled: the weaker seed is hidden
    assert pooled.measured.startswith("success rate 0.96 over 200 drives")


def test_a_run_is_judged_on_all_the_rules_tracks_together():
    found = [_evaluation("seed-0", "a", 1.0, 10), _evaluation("seed-0", "b", 0.9, 10)]
    assert _judge(RULE, {}, found).measured == "1 of 1 runs reach 0.95: seed-0 0.95"  # 19 of 20
    assert _judge(RULE, {}, found).verdict == "holds"


def test_each_run_is_checked_and_described():
    check_rule(RULE, (), ())
    with pytest.raises(RuleError, match="each_run: expected true or false"):
        check_rule({**RULE, "each_run": "yes"}, (), ())
    assert describe(RULE) == "every run's success rate driving a, b >= 0.95"
