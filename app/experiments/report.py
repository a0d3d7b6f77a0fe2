"""`symnav report DIR`: the report of a reproduced suite, from its run folders alone.

Reads DIR/suite.yaml (the suite `symnav reproduce` ran), every run folder's history.csv,
best.yaml and evaluation.json, and DIR/reproduce.json (timings, machine); writes
DIR/results.json, DIR/report.md, DIR/report.html and the figures under DIR/figures/. Nothing
is typed: every figure comes from the run folders, every verdict from the rule written in the
suite file.

Generations to success: the first generation whose best reached the goal; a run that never did
within the suite's limit is censored (None, "> limit"), never dropped
(app/experiments/suite_stats.py).
"""

from __future__ import annotations

import json
from pathlib import Path

from symnav.app.experiments.report_figures import (
    _curve_figure,
    _drive_figures,
    _fitness_figure,
    _generations_figure,
    _png,
    _video,
)
from symnav.app.experiments.report_files import (
    ReportError,
    ReportReader,
    read_json,
    read_timings,
)
from symnav.app.experiments.reproduce import CHECK_DRAWS, CHECK_RATE, EVALUATION, NOISE_CHECK
from symnav.app.experiments.suite import (
    DEFAULT,
    Experiment,
    Reading,
    Suite,
    run_folder,
    run_overrides,
)
from symnav.app.experiments.suite_file import load_suite
from symnav.app.experiments.suite_stats import Summary, mean_interval, summarise, to_json
from symnav.app.experiments.verdicts import (
    FAILS,
    HOLDS,
    PARTLY,
    Judgement,
    RuleError,
    describe,
    judge,
    judge_rate,
    overall,
)
from symnav.app.runs.best_file import read_best
from symnav.app.runs.history import car_ticks_spent, first_success, read_history
from symnav.app.runs.run_folder import BEST, HISTORY, RunFileError
from symnav.app.setup.config import load_config
from symnav.tracks.infra.atomic_file import write_bytes_atomic, write_text_atomic


def _first_success(folder: Path, budget: int = 0) -> tuple[int | None, int, bool]:
    """(first successful generation or None, generations run, whether the run's car-tick
    `budget` is spent) of a run folder; (None, 0, False) for a run that has not started."""
    path = folder / HISTORY
    if not path.is_file():
        return None, 0, False
    rows = read_history(path)
    spent = 0 < budget <= car_ticks_spent(rows)
    return first_success(rows), len(rows), spent


def _provenance(folder: Path) -> dict:
    """What made a run (its best.yaml's provenance: version, track hash, time); {} without."""
    path = folder / BEST
    if not path.is_file():
        return {}
    keep = ("symnav", "track_sha256", "created")
    return {k: v for k, v in (read_best(path).provenance or {}).items() if k in keep}


def _run_row(
    suite: Suite,
    exp: Experiment,
    reading: Reading,
    setting: str,
    kind: str,
    out: Path,
    failures: list[dict],
) -> tuple[dict, Summary]:
    """The results' row of one (reading, setting, kind) over the suite's seeds, and its
    summary; a run that cannot be counted is listed in `failures`."""
    found, runs, prov = [], [], []
    chosen = next(s for s in exp.settings if s.name == setting)
    first = run_overrides(suite, exp, chosen, kind, suite.seeds[0], reading)
    budget = load_config(suite.config, first).run.car_tick_budget  # (the seed changes nothing)
    for seed in suite.seeds:
        rel = run_folder(exp.id, reading.id, setting, kind, seed)
        folder = out / rel
        try:
            success, ran, spent = _first_success(folder, budget)
            made = _provenance(folder)
        except RunFileError as exc:  # a damaged history.csv or best.yaml
            failures.append({"run": rel, "message": str(exc)})
            continue
        if ran == 0:
            failures.append({"run": rel, "message": "never trained (no history.csv)"})
            continue
        if success is None and ran < suite.generations and not spent:
            failures.append(
                {"run": rel, "message": f"stopped at generation {ran} of "
                 f"{suite.generations} without a success (unfinished)"}
            )  # fmt: skip
            continue
        found.append(success)
        runs.append(rel)
        prov.append(made)
    summary = summarise(found, suite.generations)
    stats = to_json(summary)
    row = {
        "experiment": exp.id,
        "reading": reading.id,
        "setting": setting,
        "kind": kind,
        "seeds": [int(r.rsplit("seed-", 1)[1]) for r in runs],
        "generations_to_success": found,
        "limit": suite.generations,
        **({"car_tick_budget": budget} if budget else {}),
        "median": stats["median"],
        "iqr": stats["iqr"],
        "ci95": stats["ci95"],
        "runs": runs,
        "provenance": prov,
    }
    return row, summary


def _results(suite: Suite, out: Path) -> tuple[list[dict], list[dict], dict, dict]:
    """Per (experiment, reading, setting, kind) the reading trained: the results' rows; the
    failures; per experiment and reading the table of summaries and the rows it is made of
    (the default's, where a reading leaves a setting and kind alone)."""
    rows, failures, tables, used = [], [], {}, {}
    for exp in suite.experiments:
        tables[exp.id], used[exp.id] = {}, {}
        for reading in suite.readings_of(exp):
            table: dict[tuple[str, str], Summary] = {}
            mine: list[dict] = []
            for setting in exp.settings:
                for kind in exp.kinds:
                    key = (setting.name, kind)
                    if reading.id != DEFAULT and not reading.changes(*key):
                        table[key] = tables[exp.id][DEFAULT][key]
                        mine += [r for r in used[exp.id][DEFAULT]
                                 if (r["setting"], r["kind"]) == key]  # fmt: skip
                        continue
                    row, table[key] = _run_row(suite, exp, reading, *key, out, failures)
                    rows.append(row)
                    mine.append(row)
            tables[exp.id][reading.id] = table
            used[exp.id][reading.id] = mine
    return rows, failures, tables, used


def _evaluations(exp: Experiment, rows: list[dict], out: Path) -> list[dict]:
    """Every evaluation of the runs of `rows` (an experiment's, for one reading): (run,
    track entry, success rate, ...)."""
    found = []
    for row in rows:
        for rel in row["runs"]:
            path = out / rel / EVALUATION
            if not path.is_file():
                continue
            for entry, result in _read_evaluation(path).items():
                found.append(
                    {
                        "experiment": exp.id,
                        "reading": row["reading"],
                        "run": rel,
                        "track": entry,
                        "tracks": result["tracks"],
                        "success": result["success_rate"] == 1.0,
                        "success_rate": result["success_rate"],
                        "progress_fraction": result["mean_progress_fraction"],
                    }
                )
    return found


def _read_evaluation(path: Path) -> dict:
    """A run's evaluation.json, {entry: {"tracks", "success_rate", "mean_progress_fraction",
    ...}}, checked; ReportError naming the file and the field otherwise."""
    f = ReportReader(path)
    data = f.mapping((), read_json(path, "an evaluation"), closed=False)
    for entry, result in data.items():
        f.mapping((entry,), result, closed=False)
        result["tracks"] = f.whole((entry, "tracks"), result.get("tracks"), minimum=1)
        for key in ("success_rate", "mean_progress_fraction"):
            f.number((entry, key), result.get(key), minimum=0, maximum=1)
    return data


def _judge(claim_rule: dict, table: dict, evaluations: list[dict]) -> Judgement:
    if claim_rule.get("test") == "success_rate_at_least":
        chosen = [e for e in evaluations if e["track"] in claim_rule.get("tracks", [])]
        if claim_rule.get("each_run"):
            return _judge_each_run(claim_rule, chosen)
        drives = sum(e["success_rate"] * e["tracks"] for e in chosen)
        count = sum(e["tracks"] for e in chosen)
        rate = drives / count if count else 0.0
        return judge_rate(claim_rule, rate, count)
    return judge(claim_rule, table)


def _judge_each_run(claim_rule: dict, chosen: list[dict]) -> Judgement:
    """A success_rate_at_least rule with each_run: every run's rate on the rule's tracks must
    reach the value; holds when all do, partly when some do, does not hold when none does."""
    runs: dict[str, list[dict]] = {}
    for e in chosen:
        runs.setdefault(e["run"], []).append(e)
    if not runs:
        return judge_rate(claim_rule, 0.0, 0)
    rates = {run: sum(e["success_rate"] * e["tracks"] for e in es) / sum(e["tracks"] for e in es)
             for run, es in runs.items()}  # fmt: skip
    value = claim_rule["value"]
    reached = [rate >= value for rate in rates.values()]
    verdict = HOLDS if all(reached) else PARTLY if any(reached) else FAILS
    listed = ", ".join(f"{run.rsplit('/', 1)[-1]} {rate:.3g}" for run, rate in rates.items())
    measured = f"{sum(reached)} of {len(rates)} runs reach {value:g}: {listed}"
    return Judgement(verdict, measured)


def _curve(exp: Experiment, rows: list[dict], out: Path, failures: list[dict]) -> list[dict]:
    """A curve experiment's lines: per evaluate entry and kind, per setting (in the suite's
    order) its x, the seeds' held-out success rates, their mean and a 95 % bootstrap interval
    of the mean over seeds; a run without its evaluation is listed in `failures`, and a
    setting no run of which was evaluated is left out."""
    found = _evaluations(exp, rows, out)
    evaluated = {(e["run"], e["track"]) for e in found}
    for row in rows:
        for rel in row["runs"]:
            missing = [t for t in exp.evaluate if (rel, t) not in evaluated]
            if missing:
                failures.append({"run": rel, "message": f"not evaluated on {', '.join(missing)} "
                                 f"(no {EVALUATION} entry): left out of the curve"})  # fmt: skip
    lines = []
    for entry in exp.evaluate:
        for kind in exp.kinds:
            points = []
            for setting in exp.settings:
                runs = [rel for r in rows if (r["setting"], r["kind"]) == (setting.name, kind)
                        for rel in r["runs"]]  # fmt: skip
                rates = [e["success_rate"] for e in found
                         if e["track"] == entry and e["run"] in runs]  # fmt: skip
                if not rates:
                    continue
                mean, low, high = mean_interval(rates)
                points.append({"setting": setting.name, "x": setting.x, "rates": rates,
                               "mean": mean, "low": low, "high": high})  # fmt: skip
            lines.append({"track": entry, "kind": kind, "points": points})
    return lines


# ---------------------------------------------------------------- figures


# ---------------------------------------------------------------- the model


def build_model(out: Path, *, videos: bool = True) -> dict:
    """The report of the suite reproduced in `out`, as data (results.json's content); writes
    the figures (and missing films) on the way."""
    if not (out / "suite.yaml").is_file():
        raise ReportError(f"{out} holds no reproduced suite (no suite.yaml)")
    suite = load_suite(out / "suite.yaml")
    (out / "figures").mkdir(exist_ok=True)
    if not (out / "runs").is_dir():
        raise ReportError(f"{out / 'runs'}: missing: the folder holds no run of its suite")
    timings = {}
    if (out / "reproduce.json").is_file():
        timings = read_timings(out / "reproduce.json")
    seconds_of = {r["folder"]: r["seconds"] for r in timings.get("runs", [])}
    suite = suite.with_readings(str(timings.get("readings") or _readings_on_disk(suite, out)))
    rows, failures, tables, used = _results(suite, out)
    total = sum(seconds_of.values()) or 1.0
    experiments, evaluations = [], []
    for exp in suite.experiments:
        readings = suite.readings_of(exp)
        found = {r.id: _evaluations(exp, used[exp.id][r.id], out) for r in readings}
        evaluations += [e for r in readings for e in found[r.id]
                        if r.id == DEFAULT or e["reading"] == r.id]  # fmt: skip
        claims = _claims(exp, readings, tables[exp.id], found, out, failures)
        mine = [r for r in rows if r["experiment"] == exp.id]  # every reading's own runs
        spent = sum(seconds_of.get(rel, 0.0) for r in mine for rel in r["runs"])
        verdicts = {r.id: overall([c["readings"][k]["verdict"] for c in claims])
                    for k, r in enumerate(readings)}  # fmt: skip
        for row in mine:
            row["verdict"] = verdicts[row["reading"]]
        mine = used[exp.id][DEFAULT]  # the figures below show the suite's own settings
        figures, curve = _figures(suite, exp, mine, out, failures)
        experiments.append(
            {
                "id": exp.id,
                "title": exp.title,
                "section": exp.section,
                "readings": [r.id for r in readings],
                "seconds": spent,
                "share": spent / total,
                "claims": claims,
                "figures": figures,
                "curve": {"label": exp.curve, "lines": curve} if exp.curve else None,
                "video": _video(exp, out, mine, videos),
            }
        )
    return _model(suite, timings, out, experiments, rows, evaluations, failures)


def _first_failure(experiment: str, failures: list[dict], out: Path) -> str:
    """'; the first: RUN: WHY' of the first run of `experiment` that could not be counted."""
    mine = [f for f in failures if Path(f["run"]).parts[1:2] == (experiment,)]
    if not mine:
        return ""
    run, message = str(out / mine[0]["run"]), mine[0]["message"]
    return f"; the first: {message if message.startswith(run) else f'{run}: {message}'}"


def _claims(
    exp: Experiment,
    readings: list[Reading],
    tables: dict,
    found: dict[str, list[dict]],
    out: Path,
    failures: list[dict],
) -> list[dict]:
    """Every claim of `exp` judged under each of its `readings`, on that reading's table of
    summaries and `found` evaluations; ReportError for a claim its runs cannot judge, naming
    the first of its runs that could not be counted (from `failures`)."""
    claims = []
    for claim in exp.claims:
        try:
            judged = {r.id: _judge(claim.rule, tables[r.id], found[r.id]) for r in readings}
        except RuleError as exc:
            first = _first_failure(exp.id, failures, out)
            raise ReportError(
                f"{out / 'runs' / exp.id}: {exp.id}'s claim {claim.quote!r} cannot be "
                f"judged ({exc}): its runs are missing or unfinished{first}; run the suite again"
            ) from None
        claims.append(
            {
                "section": claim.section,
                "quote": claim.quote,
                "paper": claim.paper,
                "measured": judged[DEFAULT].measured,
                "verdict": judged[DEFAULT].verdict,
                "rule": describe(claim.rule),
                "readings": [
                    {
                        "reading": r.id,
                        "verdict": judged[r.id].verdict,
                        "measured": judged[r.id].measured,
                    }
                    for r in readings
                ],  # fmt: skip
            }
        )
    return claims


def _figures(
    suite: Suite, exp: Experiment, mine: list[dict], out: Path, failures: list[dict]
) -> tuple[list[dict], list[dict]]:
    """The figures of `exp` drawn from the rows `mine` (the suite's own settings), written
    under out/figures/ ({"path", "caption"} each), and its curve's lines ([] but for a curve
    experiment, whose runs without an evaluation are listed in `failures`)."""
    drawn = [
        ("generations", _generations_figure(exp, mine, suite.generations),
         "Generations to success per setting and network, one point a seed"),
        ("fitness", _fitness_figure(exp, out, mine),
         "Best fitness per generation, median and quartiles over seeds"),
    ]  # fmt: skip
    curve = _curve(exp, mine, out, failures) if exp.curve else []
    if curve:
        caption = f"Held-out success against {exp.curve}, per family and network"
        drawn.insert(0, ("curve", _curve_figure(exp, curve), caption))
    if exp.evaluate and not exp.curve:
        trajectory, steering = _drive_figures(exp, out, mine)
        drawn += [
            ("trajectories", trajectory, "A winning chromosome on its track and the others"),
            ("steering", steering, "Its steering angle against tick on each track"),
        ]
    figures = []
    for name, figure, caption in drawn:
        if figure is not None:
            path = f"figures/{exp.id}-{name}.png"
            write_bytes_atomic(out / path, _png(figure))
            figures.append({"path": path, "caption": caption})
    return figures, curve


def _model(
    suite: Suite,
    timings: dict,
    out: Path,
    experiments: list[dict],
    rows: list[dict],
    evaluations: list[dict],
    failures: list[dict],
) -> dict:
    """results.json's content: the suite, the run's facts, the findings, every experiment,
    result, evaluation and noise check, and the failures."""
    jobs, backend = timings.get("jobs", "?"), timings.get("backend", "local")
    return {
        "suite": suite.name,
        "title": suite.title,
        "created": _now(),
        "command": timings.get("command")
        or f"symnav reproduce --suite {suite.name} --jobs {jobs} --backend {backend} --out {out}",
        "wall_seconds": float(timings.get("wall_seconds", 0.0)),
        "machine": timings.get("machine", {}),
        "readings": [
            {"id": r.id, "title": r.title, "quote": r.quote, "literal": r.literal}
            for r in (suite.reading(DEFAULT), *suite.readings)
            if r.id == DEFAULT or suite.chosen is None or r.id in suite.chosen
        ],
        "findings": findings(suite, experiments),
        "experiments": experiments,
        "results": rows,
        "evaluations": evaluations,
        "noise_check": _noise_checks(rows, out),
        "failures": failures,
    }


def _readings_on_disk(suite: Suite, out: Path) -> str:
    """The readings whose runs a folder holds (`default` and any other with a run folder),
    for a folder whose reproduce.json does not say which were run."""
    ran = [r.id for r in suite.readings
           if any((out / "runs" / e.id / r.id).is_dir() for e in suite.experiments)]  # fmt: skip
    return ",".join([DEFAULT, *ran])


def claim_label(experiment: dict, claim: dict) -> str:
    """`exp1 §5.1: the symmetric network ...`: a claim named in the report's words."""
    return f"{experiment['id']} {claim['section']}: {claim['quote']}"


def findings(suite: Suite, experiments: list[dict]) -> dict:
    """Which claims hold under the paper's most literal readings (each literal reading the
    claim's experiment ran, or its default where it ran none), which under none of those,
    which under no reading at all, and which under some readings only."""
    found: dict = {"claims": 0, "literal_holds": [], "literal_fails": [],
                   "holds_under_none": [], "holds_under_some": []}  # fmt: skip
    for experiment in experiments:
        literal = [i for i in experiment["readings"] if suite.reading(i).literal] or [DEFAULT]
        for claim in experiment["claims"]:
            label = claim_label(experiment, claim)
            verdicts = {r["reading"]: r["verdict"] for r in claim["readings"]}
            found["claims"] += 1
            literal_holds = [verdicts[i] == HOLDS for i in literal]
            if all(literal_holds):
                found["literal_holds"].append(label)
            elif not any(literal_holds):
                found["literal_fails"].append(label)
            holding = [v == HOLDS for v in verdicts.values()]
            if not any(holding):
                found["holds_under_none"].append(label)
            elif not all(holding):
                found["holds_under_some"].append(label)
    return found


def _noise_checks(rows: list[dict], out: Path) -> dict:
    """Every noisy success of the suite driven again on fresh noise seeds (NOISE_CHECK)."""
    runs = []
    for row in rows:
        for rel in row["runs"]:
            path = out / rel / NOISE_CHECK
            if not path.is_file():
                continue
            check = read_json(path, "a noise check")
            f = ReportReader(path)
            f.number(("rate",), check.get("rate") if isinstance(check, dict) else None,
                     minimum=0, maximum=1)  # fmt: skip
            f.boolean(("holds",), check.get("holds"))
            runs.append(
                {"run": rel, "experiment": row["experiment"], "reading": row["reading"],
                 "setting": row["setting"], "kind": row["kind"], "rate": float(check["rate"]),
                 "holds": bool(check["holds"])}
            )  # fmt: skip
    passed = sum(r["holds"] for r in runs)
    return {"draws": CHECK_DRAWS, "needed": CHECK_RATE, "runs": runs, "passed": passed,
            "total": len(runs)}  # fmt: skip


def _now() -> str:
    from datetime import datetime, timezone

    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def write(out: Path, *, videos: bool = True) -> list[Path]:
    """results.json, report.md and report.html in `out` (and the figures); returns the paths."""
    from symnav.app.experiments.report_render import write_report

    model = build_model(out, videos=videos)
    results = out / "results.json"
    write_text_atomic(results, json.dumps(model, indent=1, ensure_ascii=False) + "\n")
    return [results, *write_report(model, out)]
