"""Curve experiments: settings with an x, held-out success against it in the report, and the
car-tick budget that gives every setting the same compute."""

from __future__ import annotations

import json

import pytest

from symnav.app.cli.main import main
from symnav.app.experiments.report_render import render_markdown, render_tables
from symnav.app.experiments.report_tables import _curve_table
from symnav.app.experiments.suite import SuiteError
from symnav.app.experiments.suite_file import load_suite, parse_suite
from symnav.app.experiments.suite_stats import mean_interval

CURVE = """\
suite: curve
seeds: 2
generations: 1000
set: [ga.population=10, sensor.beams=7, run.stop_on_success=false, run.car_tick_budget=3000,
      "episode.max_ticks=150"]
experiments:
  - id: size
    title: set size
    curve: training tracks
    kinds: [symmetric]
    settings:
      - {name: n1, x: 1, set: ["track.names=[generated:1]"]}
      - {name: n2, x: 2, set: ["track.names=[generated:2]"]}
    evaluate: ["generated:2:7"]
    claims: []
"""


def test_a_curve_experiment_is_parsed_with_its_x_values():
    exp = parse_suite(CURVE, "curve.yaml").experiments[0]
    assert exp.curve == "training tracks"
    assert [(s.name, s.x) for s in exp.settings] == [("n1", 1.0), ("n2", 2.0)]


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("{name: n2, x: 2,", "{name: n2,", "a curve experiment's settings each need an x"),
        (
            "x: 2,",
            "x: .inf,",
            "curve.yaml:13:23: experiments[0].settings[1].x: expected a finite number (got inf)",
        ),
        ("x: 2,", "x: two,", "experiments[0].settings[1].x: expected a number (got 'two')"),
        ("    curve: training tracks\n", "", "x is drawn only by a curve: experiment"),
        ('    evaluate: ["generated:2:7"]\n', "", "a curve draws held-out success"),
        ("x: 2,", "x: 1,", "experiments[0].settings[1].x: a second setting at x = 1"),
        (
            "    claims: []",
            "    claims:\n      - {quote: q, paper: p, rule: {test: median_at_most, "
            "kind: symmetric, value: 3}}",
            "claims[0].rule: runs a car-tick budget ends stop at different generations",
        ),
    ],
)
def test_a_bad_curve_experiment_is_refused_with_its_field(old, new, message):
    assert old in CURVE
    with pytest.raises(SuiteError) as err:
        parse_suite(CURVE.replace(old, new), "curve.yaml")
    assert message in str(err.value)


def test_the_generalisation_suite_is_valid():
    suite = load_suite("generalisation")
    (exp,) = suite.experiments
    assert [s.x for s in exp.settings] == [1.0, 4.0, 16.0, 64.0]
    assert exp.kinds == ("symmetric", "unconstrained")
    assert len(suite.runs()) == 4 * 2 * 5


def test_mean_interval_is_the_mean_and_a_deterministic_bootstrap():
    assert mean_interval([0.25]) == (0.25, 0.25, 0.25)
    assert mean_interval([0.5, 0.5, 0.5]) == (0.5, 0.5, 0.5)
    mean, low, high = mean_interval([0.0, 1.0, 1.0, 1.0])
    assert mean == 0.75 and 0.0 <= low < mean < high == 1.0
    assert mean_interval([0.0, 1.0, 1.0, 1.0]) == (mean, low, high)
    with pytest.raises(ValueError, match="one or more finite numbers"):
        mean_interval([])
    with pytest.raises(ValueError, match="one or more finite numbers"):
        mean_interval([0.5, float("nan")])


def test_the_curve_table_has_a_column_per_x():
    curve = {
        "label": "training tracks",
        "lines": [
            {"track": "generated:20", "kind": "symmetric", "points": [
                {"setting": "n1", "x": 1.0, "mean": 0.5, "low": 0.25, "high": 0.75},
                {"setting": "n4", "x": 4.0, "mean": 1.0, "low": 1.0, "high": 1.0}]},
            {"track": "generated:20", "kind": "unconstrained", "points": [
                {"setting": "n4", "x": 4.0, "mean": 0.0, "low": 0.0, "high": 0.0}]},
            {"track": "map7", "kind": "symmetric", "points": []},
        ],
    }  # fmt: skip
    table = _curve_table(curve)
    assert list(table.headers) == [
        "held-out set", "network", "training tracks = 1", "training tracks = 4",
    ]  # fmt: skip
    assert [list(r) for r in table.rows] == [
        ["generated:20", "symmetric", "50 % [25 %, 75 %]", "100 % [100 %, 100 %]"],
        ["generated:20", "unconstrained", "-", "0 % [0 %, 0 %]"],
    ]
    assert _curve_table({"label": "x", "lines": []}) is None


@pytest.mark.slow
def test_a_curve_suite_runs_and_its_report_draws_the_curve(tmp_path):
    suite = tmp_path / "curve.yaml"
    suite.write_text(CURVE)
    out = tmp_path / "out"
    assert main(["reproduce", "--suite", str(suite), "--out", str(out), "--jobs", "1",
                 "--no-videos", "-q"]) == 0  # fmt: skip
    model = json.loads((out / "results.json").read_text())
    (exp,) = model["experiments"]
    assert [f["path"] for f in exp["figures"]][0] == "figures/size-curve.png"
    assert (out / "figures/size-curve.png").stat().st_size > 0
    (line,) = exp["curve"]["lines"]
    assert (line["track"], line["kind"]) == ("generated:2:7", "symmetric")
    assert [p["x"] for p in line["points"]] == [1.0, 2.0]
    for point in line["points"]:
        rates = []
        for seed in (0, 1):
            run = out / f"runs/size/default/{point['setting']}/symmetric/seed-{seed}"
            history = (run / "history.csv").read_text().splitlines()[1:]
            assert sum(int(r.split(",")[7]) for r in history) >= 3000  # the budget, spent
            assert sum(int(r.split(",")[7]) for r in history[:-1]) < 3000  # in the last one
            evaluation = json.loads((run / "evaluation.json").read_text())
            rates.append(evaluation["generated:2:7"]["success_rate"])
        assert point["rates"] == rates
        assert point["mean"] == sum(rates) / 2
    assert model["failures"] == []  # budget-stopped runs count as finished
    assert [r["car_tick_budget"] for r in model["results"]] == [3000, 3000]  # (their >budget)
    assert "### Held-out success" in render_markdown(model)
    tables = render_tables(model)  # what docs copy: the curve's table holds its evaluations
    assert "held-out set | network | training tracks = 1" in tables
    assert "### Evaluations" not in tables and "Claims under each reading" not in tables


@pytest.mark.slow
def test_a_damaged_or_missing_evaluation_is_one_line_or_a_failure(tmp_path, capsys):
    suite = tmp_path / "curve.yaml"
    suite.write_text(CURVE.replace("seeds: 2", "seeds: 1"))
    out = tmp_path / "out"
    assert main(["reproduce", "--suite", str(suite), "--out", str(out), "--jobs", "1",
                 "--no-videos", "-q"]) == 0  # fmt: skip
    n1 = out / "runs/size/default/n1/symmetric/seed-0/evaluation.json"
    n2 = out / "runs/size/default/n2/symmetric/seed-0/evaluation.json"
    n2.unlink()
    assert main(["report", str(out)]) == 0
    model = json.loads((out / "results.json").read_text())
    assert [f["run"] for f in model["failures"]] == ["runs/size/default/n2/symmetric/seed-0"]
    assert "left out of the curve" in model["failures"][0]["message"]
    (line,) = model["experiments"][0]["curve"]["lines"]
    assert [p["setting"] for p in line["points"]] == ["n1"]
    capsys.readouterr()
    good = json.loads(n1.read_text())
    n1.write_text("{")
    assert main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"symnav: report: {n1}: not an evaluation (") and err.count("\n") == 1
    for damaged, field in [
        ("[1]", "expected a mapping (got [1])"),
        (json.dumps({"generated:2:7": 3}), "generated:2:7: expected a mapping (got 3)"),
        (json.dumps({"generated:2:7": {**good["generated:2:7"], "success_rate": float("nan")}}),
         "generated:2:7.success_rate: expected a finite number (got nan)"),
        (json.dumps({"generated:2:7": {**good["generated:2:7"], "success_rate": 1.5}}),
         "generated:2:7.success_rate: must be <= 1 (got 1.5)"),
        (json.dumps({"generated:2:7": {**good["generated:2:7"], "mean_progress_fraction": -1}}),
         "generated:2:7.mean_progress_fraction: must be >= 0 (got -1)"),
        (json.dumps({"generated:2:7": {"tracks": 2}}),
         "generated:2:7.success_rate: expected a number (got None)"),
        (json.dumps({"generated:2:7": {**good["generated:2:7"], "tracks": 0}}),
         "generated:2:7.tracks: must be >= 1 (got 0)"),
        (json.dumps({"generated:2:7": {**good["generated:2:7"], "tracks": True}}),
         "generated:2:7.tracks: expected a whole number (got True)"),
    ]:  # fmt: skip
        n1.write_text(damaged)
        assert main(["report", str(out)]) == 2
        err = capsys.readouterr().err
        assert err == f"symnav: report: {n1}: {field}\n", err


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ("map99", "no built-in track or file named 'map99'; did you mean map9?"),
        ('"generated:abc"', "expected generated:N or generated:N:SEED"),
        ('"generated:5,colour=red"', "unknown generator option 'colour'"),
        ("/dev/zero", "/dev/zero is a character device, not a track file, a list file or a folder"),
    ],
)
def test_an_evaluate_entry_naming_nothing_is_refused_before_any_run(entry, message):
    text = CURVE.replace('evaluate: ["generated:2:7"]', f"evaluate: [{entry}]")
    with pytest.raises(SuiteError) as err:
        parse_suite(text, "curve.yaml")
    assert f"experiments[0].evaluate[0]: {message}" in str(err.value)
    parse_suite(CURVE.replace('evaluate: ["generated:2:7"]', "evaluate: [map7, hand]"), "c.yaml")


@pytest.mark.parametrize(
    ("items", "key"), [('"track.names=[map99]"', "names"), ('"track.name=map99"', "name")]
)
def test_a_setting_that_trains_on_no_track_is_refused_before_any_run(items, key):
    """track.names (else track.name) of a setting's runs must name tracks, as evaluate's do."""
    text = CURVE.replace('set: ["track.names=[generated:1]"]', f"set: [{items}]")
    with pytest.raises(SuiteError) as err:
        parse_suite(text, "curve.yaml")
    expected = f"experiments[0].settings[0].set: track.{key}: no built-in track or file named"
    assert expected in str(err.value)


def test_an_experiment_of_no_kind_is_refused_at_its_kinds():
    text = CURVE.replace("kinds: [symmetric]", "kinds: []")
    assert text != CURVE
    with pytest.raises(SuiteError) as err:
        parse_suite(text, "curve.yaml")
    expected = "experiments[0].kinds: expected at least one kind of symmetric, unconstrained"
    assert f"{expected} (got [])" in str(err.value)
