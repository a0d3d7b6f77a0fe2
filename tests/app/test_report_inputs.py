"""`symnav report` trusts none of its inputs: a damaged results.json, reproduce.json or suite
folder is one line naming the file and the field, exit 2."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from symnav.app.cli.main import main
from symnav.app.experiments.report_files import (
    RESULTS_SHAPE,
    ReportError,
    ReportReader,
    read_results,
    read_timings,
)
from symnav.tracks.infra.located_yaml import format_path


@pytest.mark.parametrize(
    ("document", "message"),
    [
        ({"experiments": "hello", "results": []},
         "experiments: expected a list of mappings (got 'hello')"),
        ({"experiments": ["a"], "results": []}, "experiments[0]: expected a mapping (got 'a')"),
        ({"experiments": [{"id": "e", "claims": "x"}], "results": []},
         "experiments[0].claims: expected a list of mappings (got 'x')"),
        ({"experiments": [], "results": ["a"]}, "results[0]: expected a mapping (got 'a')"),
        ({"experiments": [], "results": 5}, "results: expected a list of mappings (got 5)"),
        ({"experiments": [{"id": "e", "claims": [{"verdict": 5}]}], "results": []},
         "experiments[0].claims[0].verdict: expected a string (got 5)"),
        ({"experiments": [{"claims": []}], "results": []},
         "experiments[0].id: missing (required: id)"),
        ({"experiments": [], "results": [], "evaluations": 3},
         "evaluations: expected a list of mappings (got 3)"),
    ],
)  # fmt: skip
def test_a_damaged_results_json_is_one_line_naming_the_field(tmp_path, capsys, document, message):
    path = tmp_path / "results.json"
    path.write_text(json.dumps(document))
    assert main(["report", str(path), "--tables"]) == 2
    err = capsys.readouterr().err
    assert err == f"symnav: report: {path}: {message}\n"


def test_deep_nesting_is_refused_before_it_is_parsed(tmp_path, capsys):
    path = tmp_path / "results.json"
    path.write_text("[" * 100_000)
    assert main(["report", str(path), "--tables"]) == 2
    assert "nested deeper than 64 levels" in capsys.readouterr().err


def test_a_suite_folder_without_runs_or_with_a_garbage_reproduce_json(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "suite.yaml").write_text(
        "suite: s\nseeds: 1\ngenerations: 2\nexperiments:\n  - id: e\n    title: t\n"
        "    kinds: [symmetric]\n    settings: [{name: a}]\n    claims:\n"
        "      - {quote: q, paper: p, rule: {test: median_at_most, kind: symmetric, value: 3}}\n"
    )
    assert main(["report", str(out)]) == 2
    assert capsys.readouterr().err == (
        f"symnav: report: {out / 'runs'}: missing: the folder holds no run of its suite\n"
    )
    (out / "runs").mkdir()
    (out / "reproduce.json").write_bytes(b"\xff\xfe garbage")
    assert main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"symnav: report: {out / 'reproduce.json'}") and "UTF-8" in err
    (out / "reproduce.json").write_text('{"runs": [{"folder": 3, "seconds": 1.0}]}')
    assert main(["report", str(out)]) == 2
    assert "runs[0].folder: expected a string (got 3)" in capsys.readouterr().err
    timings = out / "reproduce.json"
    for document, message in [
        ("[]", "expected a mapping (got [])"),
        ('{"runs": 3}', "runs: expected a list of mappings (got 3)"),
        ('{"runs": [{"folder": "f", "seconds": "1"}]}',
         "runs[0].seconds: expected a number (got '1')"),
        ('{"runs": [{"folder": "f", "seconds": NaN}]}',
         "runs[0].seconds: expected a finite number (got nan)"),
        ('{"readings": 5}', "readings: expected a string (got 5)"),
    ]:  # fmt: skip
        timings.write_text(document)
        assert main(["report", str(out)]) == 2
        assert capsys.readouterr().err == f"symnav: report: {timings}: {message}\n"
    (out / "reproduce.json").unlink()
    assert main(["report", str(out)]) == 2  # no run of the setting: the claim cannot be judged
    err = capsys.readouterr().err
    assert "cannot be judged" in err and "run the suite again" in err and err.count("\n") == 1
    run = out / "runs/e/default/a/symmetric/seed-0"
    assert f"; the first: {run}: never trained (no history.csv);" in err
    run.mkdir(parents=True)
    (run / "history.csv").write_text("generation,best_fitness\n1,x\n", encoding="utf-8")
    assert main(["report", str(out)]) == 2  # its history.csv is damaged: named, with its line
    err = capsys.readouterr().err
    assert f"; the first: {run / 'history.csv'}:" in err and err.count("\n") == 1


def test_a_damaged_noise_check_names_the_file_and_the_field(tmp_path):
    from symnav.app.experiments.report import _noise_checks
    from symnav.app.experiments.report_files import ReportError
    from symnav.app.experiments.reproduce import NOISE_CHECK

    row = {"experiment": "e", "reading": "default", "setting": "a", "kind": "symmetric",
           "runs": ["runs/r"]}  # fmt: skip
    path = tmp_path / "runs/r" / NOISE_CHECK
    path.parent.mkdir(parents=True)
    path.write_text('{"rate": 1, "holds": true}')
    assert _noise_checks([row], tmp_path)["passed"] == 1
    for document, message in [
        ("[]", "rate: expected a number (got None)"),
        ('{"rate": 1.5, "holds": true}', "rate: must be <= 1 (got 1.5)"),
        ('{"rate": -0.5, "holds": true}', "rate: must be >= 0 (got -0.5)"),
        ('{"rate": true, "holds": true}', "rate: expected a number (got True)"),
        ('{"rate": 0.5, "holds": 1}', "holds: expected true or false (got 1)"),
    ]:
        path.write_text(document)
        with pytest.raises(ReportError) as caught:
            _noise_checks([row], tmp_path)
        assert str(caught.value) == f"{path}: {message}"


_REPORTS = sorted((Path(__file__).parents[2] / "docs" / "reports").glob("*/results.json"))


def _leaves(value, path=()):
    """(path, value) of every scalar of a JSON document."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _leaves(item, (*path, key))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _leaves(item, (*path, i))
    else:
        yield path, value


def _wrong(value):
    """A value of another type than `value`'s (null for a field that may be null)."""
    if isinstance(value, str):
        return 5
    if isinstance(value, bool) or value is None:
        return "x"
    return [1]


@pytest.mark.parametrize("results", _REPORTS, ids=lambda p: p.parent.name)
def test_every_field_of_a_written_results_json_of_another_type_is_refused_by_name(results):
    """The reports in docs/ pass; each of their fields (one of each place in the shape)
    made of another type is one ReportError naming that field."""
    model = json.loads(results.read_text(encoding="utf-8"))
    assert read_results(results) == model
    places: dict[tuple, tuple] = {}
    for path, value in _leaves(model):
        shape_place = tuple("[]" if isinstance(p, int) else p for p in path)
        if value is not None and shape_place not in places and shape_place[0] != "machine":
            places[shape_place] = (path, value)
    assert len(places) > 40
    for path, value in places.values():
        broken = copy.deepcopy(model)
        target = broken
        for step in path[:-1]:
            target = target[step]
        target[path[-1]] = _wrong(value)
        with pytest.raises(ReportError) as info:
            ReportReader(results).shaped((), broken, RESULTS_SHAPE)
        assert str(info.value).startswith(f"{results}: {format_path(path)}: expected"), path


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("wall_seconds", "x", "wall_seconds: expected a number (got 'x')"),
        ("machine", 5, "machine: expected a mapping (got 5)"),
        ("machine", {"cores": [2]}, "machine.cores: expected a text, number or boolean (got [2])"),
        ("readings", ["all"], "readings: expected a string (got ['all'])"),
        ("jobs", 1.5, "jobs: expected a whole number (got 1.5)"),
    ],
)
def test_a_damaged_reproduce_json_names_the_field(tmp_path, field, value, message):
    path = tmp_path / "reproduce.json"
    path.write_text(json.dumps({"runs": [], field: value}), encoding="utf-8")
    with pytest.raises(ReportError) as info:
        read_timings(path)
    assert str(info.value) == f"{path}: {message}"
