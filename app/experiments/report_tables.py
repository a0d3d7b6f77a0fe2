"""The report's tables and sentences, from the report model: each a Table (or lines) that
report_render.py writes as markdown and as HTML."""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

DEFAULT_READING = "default"
"""The reading of the suite's own settings; a result or claim that names none is of it."""


@dataclass(frozen=True)
class Table:
    """A table to render: headers, rows of text cells, which columns hold a verdict or a
    number (aligned right)."""

    headers: Sequence[str]
    rows: Sequence[Sequence[str]]
    verdict_columns: frozenset[int] = frozenset()
    number_columns: frozenset[int] = frozenset()


def _number(value: float | int) -> str:
    """3.0 -> '3', 3.25 -> '3.25', 0.333.. -> '0.33'."""
    if isinstance(value, float):
        if value.is_integer():
            return str(int(value))
        return f"{value:.2f}".rstrip("0").rstrip(".")
    return str(value)


def _limit(result: Mapping[str, Any]) -> Any:
    """What a result row's censored runs did not succeed within: its `limit` of generations,
    or "budget" for runs a car-tick budget stopped (the generation limit is then only a
    bound none of them reached)."""
    return "budget" if result.get("car_tick_budget") else result.get("limit")


def _censored(value: float | int | None, limit: Any) -> str:
    """A generation count, or `>limit` for null (the run never succeeded within the limit)."""
    if value is None:
        return f">{limit}" if limit is not None else ">limit"
    return _number(value)


def _interval(bounds: Sequence[float | None] | None, limit: Any) -> str:
    """`[low, high]` with censored bounds as `>limit`; '–' when there is none."""
    if not bounds:
        return "–"
    return "[" + ", ".join(_censored(bound, limit) for bound in bounds) + "]"


def _duration(seconds: float | int | None) -> str:
    """'61.2 s (1 min 1 s)'; '–' when unknown."""
    if seconds is None:
        return "–"
    text = f"{_number(round(float(seconds), 1))} s"
    whole = int(round(seconds))
    if whole >= 3600:
        text += f" ({whole // 3600} h {whole % 3600 // 60} min)"
    elif whole >= 60:
        text += f" ({whole // 60} min {whole % 60} s)"
    return text


def _percent(fraction: float | int | None) -> str:
    if fraction is None:
        return "–"
    return f"{_number(round(float(fraction) * 100, 1))} %"


def _text(value: Any) -> str:
    """A cell's text: '–' for null, yes/no for booleans."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        return _number(value)
    return str(value)


def _verdict_class(verdict: str) -> str:
    """'does not hold' -> 'verdict-does-not-hold'."""
    slug = re.sub(r"[^a-z0-9]+", "-", verdict.lower()).strip("-")
    return f"verdict-{slug or 'none'}"


def _experiment_ids(model: Mapping[str, Any]) -> list[str]:
    return [str(experiment.get("id")) for experiment in model.get("experiments", [])]


def _summary_table(model: Mapping[str, Any]) -> Table:
    rows = []
    for experiment in model.get("experiments", []):
        verdicts = [claim.get("verdict", "–") for claim in experiment.get("claims", [])]
        rows.append(
            [
                _text(experiment.get("id")),
                _text(experiment.get("section")),
                _text(experiment.get("title")),
                _duration(experiment.get("seconds")),
                _percent(experiment.get("share")),
                ", ".join(verdicts) or "–",
            ]
        )
    return Table(
        ["Experiment", "Section", "Title", "Time", "Share", "Claims' verdicts"],
        rows,
        number_columns=frozenset({3, 4}),
    )


def _machine_items(model: Mapping[str, Any]) -> list[tuple[str, str]]:
    return [(str(key), _text(value)) for key, value in (model.get("machine") or {}).items()]


def _claims_table(claims: Iterable[Mapping[str, Any]]) -> Table:
    rows = [
        [
            _text(claim.get("section")),
            _text(claim.get("quote")),
            _text(claim.get("paper")),
            _text(claim.get("measured")),
            _text(claim.get("verdict")),
            _text(claim.get("rule")),
        ]
        for claim in claims
    ]
    return Table(
        ["Section", "The paper's claim", "Paper", "Measured", "Verdict", "Rule"],
        rows,
        verdict_columns=frozenset({4}),
    )


def _per_seed(result: Mapping[str, Any]) -> str:
    """'0: 3, 1: >20': the generation of the first success of each seed."""
    limit = _limit(result)
    seeds = result.get("seeds") or []
    counts = result.get("generations_to_success") or []
    if len(seeds) != len(counts):
        return ", ".join(_censored(count, limit) for count in counts) or "–"
    return ", ".join(f"{seed}: {_censored(count, limit)}" for seed, count in zip(seeds, counts))


def _reading_of(item: Mapping[str, Any]) -> str:
    """The reading a result row (or a claim's per-reading entry) belongs to."""
    return str(item.get("reading") or DEFAULT_READING)


def _results_table(results: Iterable[Mapping[str, Any]], readings: Sequence[str] = ()) -> Table:
    """The results over seeds; when any row is of a reading other than the default, the rows
    grouped by reading (in `readings`' order, then any other) under a first "Reading"
    column."""
    results = list(results)
    if all(_reading_of(result) == DEFAULT_READING for result in results):
        return _plain_results_table(results)
    order = {reading: index for index, reading in enumerate(readings)}
    for result in results:
        order.setdefault(_reading_of(result), len(order))
    grouped = sorted(results, key=lambda result: order[_reading_of(result)])
    table = _plain_results_table(grouped)
    return Table(
        ["Reading", *table.headers],
        [[_reading_of(result), *row] for result, row in zip(grouped, table.rows)],
        verdict_columns=frozenset(column + 1 for column in table.verdict_columns),
        number_columns=frozenset(column + 1 for column in table.number_columns),
    )


def _plain_results_table(results: Iterable[Mapping[str, Any]]) -> Table:
    rows = [
        [
            _text(result.get("setting")),
            _text(result.get("kind")),
            _per_seed(result),
            _censored(result.get("median"), _limit(result)),
            _interval(result.get("iqr"), _limit(result)),
            _interval(result.get("ci95"), _limit(result)),
            _text(result.get("verdict")),
        ]
        for result in results
    ]
    return Table(
        [
            "Setting",
            "Kind",
            "Generations to success (seed: generation)",
            "Median",
            "IQR",
            "95 % CI",
            "Experiment's verdict",
        ],
        rows,
        verdict_columns=frozenset({6}),
        number_columns=frozenset({3, 4, 5}),
    )


def _curve_table(curve: Mapping[str, Any]) -> Table | None:
    """A curve experiment's held-out success: a row per evaluate entry and kind, a column per
    setting (its x), each cell the seeds' mean and its 95 % interval; None without points."""
    lines = [line for line in curve.get("lines") or [] if line.get("points")]
    if not lines:
        return None
    xs: list[Any] = []
    for line in lines:
        for point in line["points"]:
            if point.get("x") not in xs:
                xs.append(point.get("x"))
    label = _text(curve.get("label") or "x")
    header = ("held-out set", "network", *(f"{label} = {_number(x)}" for x in xs))
    rows = []
    for line in lines:
        by_x = {point.get("x"): point for point in line["points"]}
        cells = []
        for x in xs:
            point = by_x.get(x)
            cells.append(
                "-"
                if point is None
                else f"{_percent(point.get('mean'))} "
                f"[{_percent(point.get('low'))}, {_percent(point.get('high'))}]"
            )
        rows.append((_text(line.get("track")), _text(line.get("kind")), *cells))
    return Table(header, rows)


CURVE_NOTE = (
    "Each cell: the mean over seeds of the held-out success rate, and a 95 % bootstrap "
    "interval of that mean over seeds."
)


def _evaluations_table(evaluations: Iterable[Mapping[str, Any]]) -> Table:
    """A row an evaluation: the run, the track entry, how many tracks it drove, whether it
    reached every goal, the share of them it reached and its mean progress."""
    rows = [
        [
            _text(evaluation.get("experiment")),
            _text(evaluation.get("run")),
            _text(evaluation.get("track")),
            _text(evaluation.get("tracks", "–")),
            _text(evaluation.get("success")),
            _percent(evaluation.get("success_rate")),
            _percent(evaluation.get("progress_fraction")),
        ]
        for evaluation in evaluations
    ]
    return Table(
        ["Experiment", "Run", "Track", "Tracks", "Every goal", "Success rate", "Progress"],
        rows,
        number_columns=frozenset({3, 5, 6}),
    )


def _claim_readings(claim: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    """A claim's verdict per reading; a claim without them has its own (the default's)."""
    given = claim.get("readings")
    if given:
        return list(given)
    return [
        {
            "reading": DEFAULT_READING,
            "verdict": claim.get("verdict"),
            "measured": claim.get("measured"),
        }
    ]


def _has_readings(claim: Mapping[str, Any]) -> bool:
    """Whether a claim was judged under a reading other than the default."""
    return any(_reading_of(entry) != DEFAULT_READING for entry in claim.get("readings") or [])


def _has_claims(model: Mapping[str, Any]) -> bool:
    return any(experiment.get("claims") for experiment in model.get("experiments", []))


def _reading_ids(model: Mapping[str, Any]) -> list[str]:
    """Every reading: the model's, in its order (default first), then any other an experiment,
    a claim or a result names; [] for a model without readings."""
    ids = [str(reading.get("id")) for reading in model.get("readings") or []]
    named = []
    for experiment in model.get("experiments", []):
        named += [str(reading) for reading in experiment.get("readings") or []]
        for claim in experiment.get("claims") or []:
            named += [_reading_of(entry) for entry in claim.get("readings") or []]
    named += [str(r["reading"]) for r in model.get("results", []) if r.get("reading")]
    if not ids and all(reading == DEFAULT_READING for reading in named):
        return []
    for reading in named:
        if reading not in ids:
            ids.append(reading)
    return ids


def _matrix_table(model: Mapping[str, Any]) -> Table:
    """One row a claim (experiment, section, quote), one column a reading: the claim's verdict
    under it, '–' where the experiment did not run it."""
    readings = _reading_ids(model)
    rows = []
    for experiment in model.get("experiments", []):
        for claim in experiment.get("claims") or []:
            verdicts = {
                _reading_of(entry): entry.get("verdict") for entry in _claim_readings(claim)
            }
            rows.append(
                [
                    _text(experiment.get("id")),
                    _text(claim.get("section") or experiment.get("section")),
                    _text(claim.get("quote")),
                    *(_text(verdicts.get(reading)) for reading in readings),
                ]
            )
    return Table(
        ["Experiment", "Section", "The paper's claim", *readings],
        rows,
        verdict_columns=frozenset(range(3, 3 + len(readings))),
    )


def _verdicts_table(model: Mapping[str, Any]) -> Table:
    """Every claim of a model of one reading, one row each: experiment, section, the paper's
    claim, measured, verdict (what the report's first screen shows)."""
    rows = [
        [
            _text(experiment.get("id")),
            _text(claim.get("section") or experiment.get("section")),
            _text(claim.get("quote")),
            _text(claim.get("measured")),
            _text(claim.get("verdict")),
        ]
        for experiment in model.get("experiments", [])
        for claim in experiment.get("claims") or []
    ]
    return Table(
        ["Experiment", "Section", "The paper's claim", "Measured", "Verdict"],
        rows,
        verdict_columns=frozenset({4}),
    )


def _claims_hold(number: int) -> str:
    """'1 claim holds', '3 claims hold'."""
    return "1 claim holds" if number == 1 else f"{number} claims hold"


def _findings_sentences(model: Mapping[str, Any]) -> list[str]:
    """The findings in words, one sentence each: the claims that hold under the paper's most
    literal readings (always said, 'none' too), then those that hold under none of them, under
    no reading, under some readings only (each left out when there is none)."""
    findings = model.get("findings")
    if not findings:
        return []
    total = findings.get("claims")
    if total is None:
        total = sum(len(e.get("claims") or []) for e in model.get("experiments", []))
    claims = "claim" if total == 1 else "claims"

    def listed(key: str) -> list[str]:
        return [_text(item) for item in findings.get(key) or []]

    literal = listed("literal_holds")
    if literal:
        verb = "holds" if len(literal) == 1 else "hold"
        sentences = [
            f"Under the paper's most literal readings, {len(literal)} of {total} {claims} "
            f"{verb}: {'; '.join(literal)}."
        ]
    else:
        sentences = [f"Under the paper's most literal readings, none of the {total} {claims} hold."]
    phrases = (
        ("literal_fails", "under none of {its} literal readings"),
        ("holds_under_none", "under no reading"),
        ("holds_under_some", "under some readings only"),
    )
    for key, phrase in phrases:
        items = listed(key)
        if items:
            its = "its" if len(items) == 1 else "their"
            sentences.append(
                f"{_claims_hold(len(items))} {phrase.format(its=its)}: {'; '.join(items)}."
            )
    return sentences


def _readings_table(model: Mapping[str, Any]) -> Table:
    """The legend of the readings: id, title, the paper's words it rests on, literal or not."""
    rows = [
        [
            _text(reading.get("id")),
            _text(reading.get("title") or None),
            _text(reading.get("quote") or None),
            _text(bool(reading.get("literal"))),
        ]
        for reading in model.get("readings") or []
    ]
    return Table(["Reading", "Title", "The paper's words", "Literal"], rows)


def _claims_by_reading_table(claims: Iterable[Mapping[str, Any]]) -> Table:
    """One row a (claim, reading): the claim's section and quote on its first row only, then
    the reading, its verdict and what was measured under it."""
    rows = []
    for claim in claims:
        for index, entry in enumerate(_claim_readings(claim)):
            first = index == 0
            rows.append(
                [
                    _text(claim.get("section")) if first else "",
                    _text(claim.get("quote")) if first else "",
                    _reading_of(entry),
                    _text(entry.get("verdict")),
                    _text(entry.get("measured")),
                ]
            )
    return Table(
        ["Section", "The paper's claim", "Reading", "Verdict", "Measured"],
        rows,
        verdict_columns=frozenset({3}),
    )


def _noise_runs(model: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    return list((model.get("noise_check") or {}).get("runs") or [])


def _noise_intro(check: Mapping[str, Any]) -> str:
    text = f"Noisy successes driven again on {_text(check.get('draws'))} fresh noise seeds"
    needed = check.get("needed")
    if needed is not None:
        text += f" (needed: ≥ {float(needed):.0%} reach the goal)"
    return text + "."


def _noise_table(check: Mapping[str, Any]) -> Table:
    rows = [
        [
            _text(run.get("run")),
            _reading_of(run),
            _text(run.get("setting")),
            _text(run.get("kind")),
            _percent(run.get("rate")),
            _text(run.get("holds")),
        ]
        for run in check.get("runs") or []
    ]
    return Table(
        ["Run", "Reading", "Setting", "Kind", "Success rate", "Holds"],
        rows,
        number_columns=frozenset({4}),
    )


def _noise_line(check: Mapping[str, Any]) -> str:
    runs = check.get("runs") or []
    passed = check.get("passed")
    if passed is None:
        passed = sum(1 for run in runs if run.get("holds"))
    total = check.get("total")
    if total is None:
        total = len(runs)
    line = f"{passed} of {total} {'holds' if passed == 1 else 'hold'}."
    readings = list(dict.fromkeys(_reading_of(run) for run in runs))
    if len(readings) > 1:  # the default's rule and, say, the one-draw reading's apart
        parts = [
            f"{reading} {sum(1 for r in runs if _reading_of(r) == reading and r.get('holds'))} "
            f"of {sum(1 for r in runs if _reading_of(r) == reading)}"
            for reading in readings
        ]
        line += f" By reading: {', '.join(parts)}."
    return line


def _results_of(model: Mapping[str, Any], experiment_id: str) -> list[Mapping[str, Any]]:
    return [r for r in model.get("results", []) if str(r.get("experiment")) == experiment_id]


def _orphan_results(model: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    """Results of no listed experiment (shown at the end, so nothing is dropped silently)."""
    known = set(_experiment_ids(model))
    return [r for r in model.get("results", []) if str(r.get("experiment")) not in known]


def _provenance_line(result: Mapping[str, Any]) -> tuple[str, str, str]:
    """(what, run folders, provenance) of one result."""
    what = " ".join(
        _text(result.get(key)) for key in ("experiment", "setting", "kind") if result.get(key)
    )
    if _reading_of(result) != DEFAULT_READING:
        what += f" ({_reading_of(result)})"
    runs = ", ".join(str(run) for run in result.get("runs") or []) or "no run folders"
    given = result.get("provenance") or {}
    each = given if isinstance(given, list) else [given]  # one a run, or one for all
    provenance = " | ".join(
        "; ".join(f"{key} {_text(value)}" for key, value in (item or {}).items()) for item in each
    ).strip(" |")
    return what, runs, provenance


def _heading(experiment: Mapping[str, Any]) -> str:
    text = f"{_text(experiment.get('id'))}: {_text(experiment.get('title'))}"
    if experiment.get("section"):
        text += f" ({experiment['section']})"
    return text


def _timing(experiment: Mapping[str, Any]) -> str:
    return (
        f"Time: {_duration(experiment.get('seconds'))}, "
        f"{_percent(experiment.get('share'))} of the whole run."
    )


CENSORED_NOTE = "`>N`: the run never succeeded within N generations (censored), not a number."
BUDGET_NOTE = "`>budget`: the run never succeeded within its car-tick budget (censored)."


def censored_note(results: Iterable[Mapping[str, Any]]) -> str:
    """The note under a results table: what `>N` means, and `>budget` when a row has it."""
    budgeted = any(result.get("car_tick_budget") for result in results)
    return f"{CENSORED_NOTE} {BUDGET_NOTE}" if budgeted else CENSORED_NOTE
