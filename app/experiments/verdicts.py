"""The claim rules of a suite file: check one before any run, judge it on the results.

A rule is a mapping with a `test` (see TESTS) and that test's keys. It is judged on a Table,
(setting, kind) -> Summary of generations to success over seeds, except
`success_rate_at_least`, judged on evaluations by `judge_rate`. A censored median (None,
"> limit") counts as +inf: above every number, never below another censored one.

Thresholds (`median_at_most`, `median_above`, `never_succeeds`) are judged on the medians and
counts. Comparisons (`faster_than`, `fewest`, `slower_group`, `decreasing`) are judged by the
log-rank test of app/experiments/survival.py, fit for censored counts, two-sided at ALPHA: a
comparison holds when every pair it names differs significantly in the claimed direction (an
intersection-union test: no correction is needed), does not hold when some pair differs
significantly the other way (Holm-adjusted over the pairs), and is inconclusive otherwise.
The verdicts are VERDICTS: `partly` where some of the settings a rule names pass and none
contradicts it (or a threshold the comparison also states is missed).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from symnav.app.experiments.suite_stats import Summary, format_value
from symnav.app.experiments.survival import ALPHA, Comparison, holm, logrank
from symnav.tracks.infra.located_yaml import format_path, shown
from symnav.tracks.infra.typed_reader import TypedReader

Table = Mapping[tuple[str, str], Summary]
VERDICTS = ("holds", "partly", "inconclusive", "does not hold")
HOLDS, PARTLY, INCONCLUSIVE, FAILS = VERDICTS
NO_CLAIM = "no claim"
"""The verdict of an experiment that tests no claim (one beyond the paper, which measures)."""
RATE_TEST = "success_rate_at_least"
_Names = Sequence[str]  # the experiment's settings or kinds


class RuleError(ValueError):
    """A rule that cannot be used, read `field: what is wrong (got ...)`."""


_READ = TypedReader(lambda path, message: RuleError(f"{format_path(path)}: {message}"))
"""A rule's values, read: each failure a RuleError `key: what is wrong (got ...)`."""


@dataclass(frozen=True)
class Judgement:
    verdict: str  # one of VERDICTS
    measured: str  # the figures judged, in a short sentence


# ---- checking ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Test:
    required: tuple[str, ...]
    optional: tuple[str, ...] = ()


TESTS: dict[str, _Test] = {
    "median_at_most": _Test(("kind", "value"), ("settings", "at_least")),
    "median_above": _Test(("kind", "value"), ("settings",)),
    "never_succeeds": _Test(("kind",), ("settings",)),
    "faster_than": _Test(("kind", "than"), ("settings",)),
    "fewest": _Test(("setting", "kind"), ("among",)),
    "decreasing": _Test(("kind", "settings")),
    "slower_group": _Test(("kind", "slow", "fast"), ("factor",)),
    "all_of": _Test(("rules",)),
    RATE_TEST: _Test(("value", "tracks"), ("each_run",)),
}
"""Every test, with its required and optional keys (besides `test`)."""


def check_rule(rule: Any, settings: Sequence[str], kinds: Sequence[str]) -> None:
    """RuleError, one line, for a rule that is malformed or names a setting or kind that the
    experiment (`settings`, `kinds`) does not have."""
    test = _test_of(rule)
    spec = TESTS[test]
    allowed = ("test", *spec.required, *spec.optional)
    for key in rule:
        if key not in allowed:
            name = key if isinstance(key, str) else shown(key)
            raise RuleError(f"{name}: unknown key for {test} (allowed: {', '.join(allowed)})")
    for key in spec.required:
        if key not in rule:
            raise RuleError(f"{key}: missing (required for {test}: {', '.join(spec.required)})")
    for key in rule:
        if key != "test":
            _KEY_CHECKS[key](key, rule[key], settings, kinds)
    _check_test(test, rule)


def _test_of(rule: Any) -> str:
    if not isinstance(rule, Mapping):
        raise RuleError(f"expected a mapping with a test (got {shown(rule)})")
    if "test" not in rule:
        raise RuleError(f"test: missing (one of {', '.join(TESTS)})")
    test = rule["test"]
    if not isinstance(test, str) or test not in TESTS:
        raise RuleError(f"test: must be one of {', '.join(TESTS)} (got {shown(test)})")
    return test


def _kind(key: str, value: Any, settings: _Names, kinds: _Names) -> None:
    _name(key, value, kinds, "kind")


def _setting(key: str, value: Any, settings: _Names, kinds: _Names) -> None:
    _name(key, value, settings, "setting")


def _name(key: str, value: Any, known: Sequence[str], what: str) -> None:
    if not isinstance(value, str) or value not in known:
        names = ", ".join(known)
        raise RuleError(f"{key}: must be a {what} of the experiment: {names} (got {shown(value)})")


def _settings(key: str, value: Any, settings: _Names, kinds: _Names) -> None:
    if not isinstance(value, list) or not value:
        raise RuleError(f"{key}: expected a non-empty list of settings (got {shown(value)})")
    for i, item in enumerate(value):
        _setting(f"{key}[{i}]", item, settings, kinds)


def _tracks(key: str, value: Any, settings: _Names, kinds: _Names) -> None:
    if not isinstance(value, list) or not value:
        raise RuleError(f"{key}: expected a non-empty list of track entries (got {shown(value)})")
    for i, item in enumerate(value):
        if not isinstance(item, str) or not item.strip():
            raise RuleError(
                f"{key}[{i}]: expected a track entry, a non-empty string (got {shown(item)})"
            )


def _flag(key: str, value: Any, settings: _Names, kinds: _Names) -> None:
    _READ.boolean((key,), value)


def _number(key: str, value: Any, settings: _Names, kinds: _Names) -> None:
    _READ.number((key,), value)


def _factor(key: str, value: Any, settings: _Names, kinds: _Names) -> None:
    _READ.number((key,), value, above=0)


def _count(key: str, value: Any, settings: _Names, kinds: _Names) -> None:
    _READ.whole((key,), value, minimum=1)


def _rules(key: str, value: Any, settings: _Names, kinds: _Names) -> None:
    if not isinstance(value, list) or not value:
        raise RuleError(f"{key}: expected a non-empty list of rules (got {shown(value)})")
    for i, rule in enumerate(value):
        try:
            check_rule(rule, settings, kinds)
        except RuleError as exc:
            raise RuleError(f"{key}[{i}]: {exc}") from None
        if rule["test"] == RATE_TEST:
            raise RuleError(f"{key}[{i}]: {RATE_TEST} is judged on evaluations, not in all_of")


_KEY_CHECKS: dict[str, Callable[[str, Any, _Names, _Names], None]] = {
    "kind": _kind,
    "than": _kind,
    "setting": _setting,
    "settings": _settings,
    "among": _settings,
    "at_least": _count,
    "slow": _settings,
    "fast": _settings,
    "value": _number,
    "factor": _factor,
    "rules": _rules,
    "tracks": _tracks,
    "each_run": _flag,
}


def _check_test(test: str, rule: Mapping) -> None:
    """The checks that tie one test's keys together."""
    if test == "faster_than" and rule["than"] == rule["kind"]:
        raise RuleError(f"than: must differ from kind (got {shown(rule['than'])})")
    if test == "decreasing" and len(rule["settings"]) < 2:
        raise RuleError(f"settings: expected at least 2 settings (got {len(rule['settings'])})")
    if test == "fewest":
        among = rule.get("among")
        if among is not None and rule["setting"] not in among:
            raise RuleError(f"among: must include the setting {rule['setting']!r}")
        if among is not None and len(among) < 2:
            raise RuleError(f"among: expected at least 2 settings (got {len(among)})")
    if test == "median_at_most" and "at_least" in rule and "settings" in rule:
        if rule["at_least"] > len(rule["settings"]):
            raise RuleError(
                f"at_least: must be at most the {len(rule['settings'])} settings listed "
                f"(got {_num(rule['at_least'])})"
            )
    if test == RATE_TEST:
        _READ.number(("value",), rule["value"], minimum=0, maximum=1)


# ---- describing -------------------------------------------------------------------------


def describe(rule: Mapping) -> str:
    """The rule in words, one line."""
    test = _test_of(rule)
    return _DESCRIBE[test](rule)


def _where(rule: Mapping) -> str:
    listed = rule.get("settings")
    return f"on {', '.join(listed)}" if listed else "on every setting"


def _words_at_most(rule: Mapping) -> str:
    if "at_least" in rule:
        where = f"of {', '.join(rule['settings'])}" if rule.get("settings") else "of the settings"
        at_most, at_least = _num(rule["value"]), _num(rule["at_least"])
        return f"{rule['kind']} median <= {at_most} on at least {at_least} {where}"
    return f"{rule['kind']} median <= {_num(rule['value'])} {_where(rule)}"


def _words_above(rule: Mapping) -> str:
    return f"{rule['kind']} median > {_num(rule['value'])} {_where(rule)}"


def _words_never(rule: Mapping) -> str:
    return f"{rule['kind']} never succeeds {_where(rule)}"


_TESTED = f"(log-rank, two-sided, alpha {ALPHA:g})"


def _words_faster(rule: Mapping) -> str:
    return (
        f"{rule['kind']} succeeds in significantly fewer generations than {rule['than']} "
        f"{_where(rule)} {_TESTED}"
    )


def _words_fewest(rule: Mapping) -> str:
    among = rule.get("among")
    others = [s for s in among if s != rule["setting"]] if among else None
    than = f"each of {', '.join(others)}" if others else "every other setting"
    return (
        f"{rule['setting']} needs significantly fewer {rule['kind']} generations than {than} "
        f"{_TESTED}"
    )


def _words_decreasing(rule: Mapping) -> str:
    first, last = rule["settings"][0], rule["settings"][-1]
    return (
        f"{rule['kind']} median non-increasing along {', '.join(rule['settings'])}, and {last} "
        f"significantly sooner than {first} {_TESTED}"
    )


def _words_slower(rule: Mapping) -> str:
    factor = _num(rule.get("factor", 2))
    slow, fast = ", ".join(rule["slow"]), ", ".join(rule["fast"])
    return (
        f"{rule['kind']} on each of {slow} significantly slower than on each of {fast} "
        f"{_TESTED}, medians >= {factor} x"
    )


def _words_all(rule: Mapping) -> str:
    return "all of: " + "; ".join(describe(r) for r in rule["rules"])


def _words_rate(rule: Mapping) -> str:
    each = "every run's " if rule.get("each_run") else ""
    return f"{each}success rate driving {', '.join(rule['tracks'])} >= {_num(rule['value'])}"


_DESCRIBE: dict[str, Callable[[Mapping], str]] = {
    "median_at_most": _words_at_most,
    "median_above": _words_above,
    "never_succeeds": _words_never,
    "faster_than": _words_faster,
    "fewest": _words_fewest,
    "decreasing": _words_decreasing,
    "slower_group": _words_slower,
    "all_of": _words_all,
    RATE_TEST: _words_rate,
}


# ---- judging ----------------------------------------------------------------------------


def judge(rule: Mapping, table: Table) -> Judgement:
    """The verdict of `rule` on `table` (RuleError if the rule does not fit the table)."""
    settings = list(dict.fromkeys(s for s, _ in table))
    kinds = list(dict.fromkeys(k for _, k in table))
    check_rule(rule, settings, kinds)
    if rule["test"] == RATE_TEST:
        raise RuleError(f"test: {RATE_TEST} is judged on evaluations: use judge_rate")
    return _JUDGES[rule["test"]](rule, table)


def judge_rate(rule: Mapping, rate: float, count: int) -> Judgement:
    """The verdict of a success_rate_at_least rule on the success `rate` of `count` drives
    of its tracks; no drives (count 0) does not hold."""
    if _test_of(rule) != RATE_TEST:
        raise RuleError(f"test: judge_rate judges {RATE_TEST} only (got {shown(rule['test'])})")
    check_rule(rule, (), ())
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 0 <= rate <= 1:
        raise ValueError(f"rate: expected a number from 0 to 1 (got {shown(rate)})")
    if isinstance(count, bool) or not isinstance(count, int) or count < 0:
        raise ValueError(f"count: expected a whole number >= 0 (got {shown(count)})")
    value = rule["value"]
    if count == 0:
        return Judgement(
            FAILS, f"no drives of {', '.join(rule['tracks'])} (needed >= {_num(value)})"
        )
    verdict = HOLDS if rate >= value else PARTLY if rate > 0 else FAILS
    measured = f"success rate {_rate(rate, value)} over {count} drives (needed >= {_num(value)})"
    return Judgement(verdict, measured)


def _rate(rate: float, value: float) -> str:
    """`rate` to 3 significant digits, in full where those would cross `value` (0.8999 < 0.9)."""
    text = f"{rate:.3g}"
    return text if (float(text) >= value) == (rate >= value) else repr(float(rate))


def _summary(table: Table, setting: str, kind: str) -> Summary:
    summary = table.get((setting, kind))
    if summary is None:
        raise RuleError(f"no results for setting {setting!r}, kind {kind!r}")
    if summary.n == 0:
        raise RuleError(f"no runs for setting {setting!r}, kind {kind!r}")
    return summary


def _listed(rule: Mapping, table: Table, kind: str) -> list[str]:
    """The rule's settings, else every setting of the table that has `kind`."""
    return list(rule.get("settings") or dict.fromkeys(s for s, k in table if k == kind))


def _median(summary: Summary) -> float:
    return math.inf if summary.median is None else summary.median


def _medians(rule: Mapping, table: Table, settings: Sequence[str]) -> list[Summary]:
    return [_summary(table, s, rule["kind"]) for s in settings]


def _shown_medians(settings: Sequence[str], summaries: Sequence[Summary]) -> str:
    return ", ".join(f"{s} {format_value(x.median, x.limit)}" for s, x in zip(settings, summaries))


def _by_count(passed: int, total: int) -> str:
    return HOLDS if passed == total else PARTLY if passed else FAILS


def _judge_at_most(rule: Mapping, table: Table) -> Judgement:
    settings = _listed(rule, table, rule["kind"])
    summaries = _medians(rule, table, settings)
    passed = sum(_median(x) <= rule["value"] for x in summaries)
    needed = rule.get("at_least")
    measured = (
        f"{rule['kind']} medians: {_shown_medians(settings, summaries)}; "
        f"{passed} of {len(settings)} at most {_num(rule['value'])}"
        + (f" (needed {_num(needed)})" if needed is not None else "")
    )
    if needed is not None:
        return Judgement(HOLDS if passed >= needed else FAILS, measured)
    return Judgement(_by_count(passed, len(settings)), measured)


def _judge_above(rule: Mapping, table: Table) -> Judgement:
    settings = _listed(rule, table, rule["kind"])
    summaries = _medians(rule, table, settings)
    passed = sum(_median(x) > rule["value"] for x in summaries)
    measured = (
        f"{rule['kind']} medians: {_shown_medians(settings, summaries)}; "
        f"{passed} of {len(settings)} above {_num(rule['value'])}"
    )
    return Judgement(_by_count(passed, len(settings)), measured)


def _judge_never(rule: Mapping, table: Table) -> Judgement:
    settings = _listed(rule, table, rule["kind"])
    summaries = _medians(rule, table, settings)
    runs, successes = sum(x.n for x in summaries), sum(x.successes for x in summaries)
    verdict = HOLDS if successes == 0 else PARTLY if successes < runs else FAILS
    shown_runs = ", ".join(f"{s} {x.successes}/{x.n}" for s, x in zip(settings, summaries))
    measured = f"{rule['kind']} runs that succeeded: {shown_runs}"
    return Judgement(verdict, measured)


@dataclass(frozen=True)
class _Pairs:
    """A family of log-rank comparisons, each of a claimed-sooner sample against another."""

    names: list[str]  # "a vs b", one a pair
    tests: list[Comparison]
    limit: int  # the generation limit the samples are censored at

    @property
    def shown(self) -> int:
        """Pairs significantly sooner as claimed (each at ALPHA: an intersection-union test)."""
        return sum(t.direction == "sooner" for t in self.tests)

    @property
    def contradicted(self) -> int:
        """Pairs significantly later than claimed, Holm-adjusted over the family."""
        later = [t.p_value if t.direction == "later" else 1.0 for t in self.tests]
        return sum(p < ALPHA for p in holm(later))

    def text(self) -> str:
        """Each pair's medians and test: `map2 2 vs 4, HR 4.1 (95 % CI 1.6-10.5), p = 0.003`."""
        return "; ".join(
            f"{n} {format_value(t.median_a, self.limit)} vs {format_value(t.median_b, self.limit)}"
            f", {t.text()}"
            for n, t in zip(self.names, self.tests)
        )

    def verdict(self) -> str:
        if self.contradicted:
            return FAILS
        if self.shown == len(self.tests):
            return HOLDS
        return PARTLY if self.shown else INCONCLUSIVE

    def tally(self) -> str:
        return f"shown on {self.shown} of {len(self.tests)}, the opposite on {self.contradicted}"


def _pairs(
    table: Table, pairs: Sequence[tuple[tuple[str, str], tuple[str, str]]], names: Sequence[str]
) -> _Pairs:
    """The log-rank test of each (claimed sooner, other) pair of (setting, kind) keys."""
    tests, limit = [], 1
    for a, b in pairs:
        x, y = _summary(table, *a), _summary(table, *b)
        limit = max(limit, x.limit, y.limit)
        tests.append(logrank(x.values, y.values, max(x.limit, y.limit)))
    return _Pairs(list(names), tests, limit)


def _judge_faster(rule: Mapping, table: Table) -> Judgement:
    kind, than = rule["kind"], rule["than"]
    settings = _listed(rule, table, kind)
    family = _pairs(table, [((s, kind), (s, than)) for s in settings], settings)
    measured = f"{kind} vs {than}: {family.text()}; faster {family.tally()}"
    return Judgement(family.verdict(), measured)


def _judge_fewest(rule: Mapping, table: Table) -> Judgement:
    kind, named = rule["kind"], rule["setting"]
    among = list(rule.get("among") or _listed({}, table, kind))
    others = [s for s in among if s != named]
    family = _pairs(table, [((named, kind), (o, kind)) for o in others],
                    [f"{named} vs {o}" for o in others])  # fmt: skip
    summaries = _medians(rule, table, among)
    verdict = family.verdict()
    if verdict == PARTLY:  # fewer than some, not shown against the others: not the fewest
        verdict = INCONCLUSIVE
    measured = (
        f"{kind} medians: {_shown_medians(among, summaries)}; {family.text()}; "
        f"fewer {family.tally()}"
    )
    return Judgement(verdict, measured)


def _judge_decreasing(rule: Mapping, table: Table) -> Judgement:
    """Holds when the medians never rise along the settings and the last is significantly
    sooner than the first; does not hold when the last is significantly later."""
    settings, kind = rule["settings"], rule["kind"]
    summaries = _medians(rule, table, settings)
    medians = [_median(x) for x in summaries]
    monotone = all(a >= b for a, b in zip(medians, medians[1:]))
    family = _pairs(table, [((settings[-1], kind), (settings[0], kind))],
                    [f"{settings[-1]} vs {settings[0]}"])  # fmt: skip
    verdict = family.verdict()
    if verdict == HOLDS and not monotone:
        verdict = PARTLY
    measured = (
        f"{kind} medians in order: {_shown_medians(settings, summaries)} "
        f"({'non-increasing' if monotone else 'not monotone'}); {family.text()}"
    )
    return Judgement(verdict, measured)


def _judge_slower(rule: Mapping, table: Table) -> Judgement:
    """Every slow setting significantly later than every fast one, and the medians apart by
    `factor`; a significant opposite does not hold, a missed factor is partly."""
    factor, kind = rule.get("factor", 2), rule["kind"]
    pairs = [((f, kind), (s, kind)) for s in rule["slow"] for f in rule["fast"]]
    family = _pairs(table, pairs, [f"{f} vs {s}" for s in rule["slow"] for f in rule["fast"]])
    slow = _medians(rule, table, rule["slow"])
    fast = _medians(rule, table, rule["fast"])
    low = min(_median(x) for x in slow)
    high = max(_median(x) for x in fast)
    bound = min(x.limit for x in (*slow, *fast))
    apart = not math.isinf(high) and low >= factor * high
    verdict = family.verdict()
    if verdict == HOLDS and not apart:
        verdict = PARTLY
    measured = (
        f"{kind} medians: slow {_shown_medians(rule['slow'], slow)}; "
        f"fast {_shown_medians(rule['fast'], fast)}; min slow {_finite(low, bound)} vs "
        f"{_num(factor)} x max fast {_finite(high, bound)} = {_finite(factor * high, bound)}; "
        f"fast sooner: {family.text()}; {family.tally()}"
    )
    return Judgement(verdict, measured)


def _judge_all(rule: Mapping, table: Table) -> Judgement:
    """Holds when every part holds; a part that does not hold makes the whole not hold, or
    partly when another part holds; else inconclusive when a part is."""
    parts = [judge(r, table) for r in rule["rules"]]
    verdicts = {p.verdict for p in parts}
    if verdicts == {HOLDS}:
        verdict = HOLDS
    elif FAILS in verdicts:
        verdict = PARTLY if verdicts & {HOLDS, PARTLY} else FAILS
    elif INCONCLUSIVE in verdicts:
        verdict = INCONCLUSIVE
    else:
        verdict = PARTLY
    measured = "; ".join(f"{p.measured} ({p.verdict})" for p in parts)
    return Judgement(verdict, measured)


def overall(verdicts: Sequence[str]) -> str:
    """An experiment's verdict from its claims': the one they share, else partly; NO_CLAIM
    without any."""
    if not verdicts:
        return NO_CLAIM
    if len(set(verdicts)) == 1:
        return verdicts[0]
    return PARTLY


_JUDGES: dict[str, Callable[[Mapping, Table], Judgement]] = {
    "median_at_most": _judge_at_most,
    "median_above": _judge_above,
    "never_succeeds": _judge_never,
    "faster_than": _judge_faster,
    "fewest": _judge_fewest,
    "decreasing": _judge_decreasing,
    "slower_group": _judge_slower,
    "all_of": _judge_all,
}


def _num(value: float) -> str:
    """A rule's number as written: whole when integral, else as Python prints it."""
    if isinstance(value, int):
        return str(value)
    return str(int(value)) if value.is_integer() else repr(value)


def _finite(value: float, bound: int) -> str:
    """A derived figure: `>bound` for an infinite one (it comes from censored medians)."""
    return format_value(None if math.isinf(value) else value, bound)
