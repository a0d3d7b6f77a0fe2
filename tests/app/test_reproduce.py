"""`symnav reproduce` and `symnav report` end to end on the quick suite: the output folder,
results.json against the run folders, reuse, --jobs 1, Ctrl-C and continuing, the Ray backend,
the report regenerated from the run folders alone, and bad input (exit 2, one line)."""

from __future__ import annotations

import csv
import glob
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from symnav.app.cli.main import main
from symnav.app.experiments.suite import SuiteError
from symnav.app.experiments.suite_file import load_suite, parse_suite, resolve

pytestmark = pytest.mark.slow  # (pyproject.toml: what slow holds)

QUICK = ["reproduce", "--suite", "quick"]
VERDICTS = ("holds", "partly", "inconclusive", "does not hold")
TIMING_KEYS = {"created", "wall_seconds", "seconds", "share"}  # differ from call to call


def _without(value, keys):
    """`value` (results.json's content) with every key in `keys` dropped, at any depth."""
    if isinstance(value, dict):
        return {k: _without(v, keys) for k, v in value.items() if k not in keys}
    if isinstance(value, list):
        return [_without(v, keys) for v in value]
    return value


def _results(folder: Path) -> dict:
    return json.loads((folder / "results.json").read_text(encoding="utf-8"))


def _rows(doc: dict, experiments=None) -> dict:
    """(experiment, setting, kind) -> the figures of its row; provenance.created (when the
    run's best.yaml was written) differs between folders, so only figures are kept."""
    keep = ("seeds", "generations_to_success", "limit", "median", "iqr", "ci95", "verdict",
            "runs")  # fmt: skip
    return {
        (r["experiment"], r["setting"], r["kind"]): {k: r[k] for k in keep}
        for r in doc["results"]
        if experiments is None or r["experiment"] in experiments
    }


def _claims(doc: dict, experiments=None) -> dict:
    return {
        e["id"]: e["claims"]
        for e in doc["experiments"]
        if experiments is None or e["id"] in experiments
    }


def _first_success(history: Path) -> tuple[int | None, int]:
    """(first generation whose success column is 1, or None; generations in the file)."""
    with open(history, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    found = next((int(r["generation"]) for r in rows if r["success"] == "1"), None)
    return found, len(rows)


def _history_rows(history: Path) -> list[list[str]]:
    """history.csv without its wall-clock seconds column."""
    with open(history, newline="", encoding="utf-8") as fh:
        return [row[:-1] for row in csv.reader(fh)]


def _run_folders(out: Path) -> set[str]:
    return {str(p.relative_to(out)) for p in out.glob("runs/*/*/*/*/*") if p.is_dir()}


def _quick_file() -> dict:
    """The quick suite as its file says, read without symnav."""
    return yaml.safe_load(resolve("quick").read_text(encoding="utf-8"))


def _overall(verdicts: list[str]) -> str:
    if verdicts and len(set(verdicts)) == 1:
        return verdicts[0]
    return "partly"


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> dict:
    """The quick suite reproduced once, with videos, into a folder the tests share; what
    it held right after that first call."""
    out = tmp_path_factory.mktemp("quick") / "out"
    status = main([*QUICK, "--out", str(out), "--jobs", "2", "-q"])
    histories = {f: (out / f / "history.csv").read_bytes() for f in _run_folders(out)}
    mtimes = {f: (out / f / "history.csv").stat().st_mtime_ns for f in _run_folders(out)}
    return {
        "out": out,
        "status": status,
        "results": _results(out) if (out / "results.json").is_file() else None,
        "timings": json.loads((out / "reproduce.json").read_text(encoding="utf-8")),
        "histories": histories,
        "mtimes": mtimes,
        "suite_yaml": (out / "suite.yaml").read_bytes(),
    }


# ---------------------------------------------------------------- 1. end to end


def test_quick_suite_end_to_end_writes_every_file(quick):
    out = quick["out"]
    assert quick["status"] == 0
    for name in ("suite.yaml", "reproduce.json", "results.json", "report.md", "report.html"):
        assert (out / name).is_file(), name
    expected = {s.folder for s in load_suite("quick").runs()}
    assert len(expected) == 20  # 18 of the suite's settings, 2 of its reading
    assert _run_folders(out) == expected
    assert {s.folder for s in load_suite(out / "suite.yaml").runs()} == expected
    pngs = sorted(out.glob("figures/*.png"))
    assert pngs
    for png in pngs:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
    doc = quick["results"]
    figures = {f["path"] for e in doc["experiments"] for f in e["figures"]}
    assert figures == {str(p.relative_to(out)) for p in pngs}
    assert doc["suite"] == "quick"
    assert isinstance(doc["wall_seconds"], float) and doc["wall_seconds"] > 0
    assert doc["failures"] == []
    timings = quick["timings"]
    assert timings["suite"] == "quick" and timings["jobs"] == 2
    assert sorted(r["folder"] for r in timings["runs"]) == sorted(expected)
    assert all(r["status"] == 0 and r["message"] == "" for r in timings["runs"])


def test_results_json_agrees_with_every_history_csv(quick):
    out, doc = quick["out"], quick["results"]
    suite = _quick_file()
    keys = {"experiment", "setting", "kind", "seeds", "generations_to_success", "median",
            "iqr", "ci95", "verdict", "runs"}  # fmt: skip
    combos = {(e["id"], "default", s["name"], k) for e in suite["experiments"]
              for s in e["settings"] for k in e["kinds"]}  # fmt: skip
    combos.add(("exp6", "elitism_fill", "elitism", "symmetric"))  # the one run the reading changes
    assert {
        (r["experiment"], r["reading"], r["setting"], r["kind"]) for r in doc["results"]
    } == combos
    assert len(doc["results"]) == 10
    for row in doc["results"]:
        assert keys <= set(row), row
        assert row["seeds"] == [0, 1]
        assert row["limit"] == suite["generations"] == 20
        prefix = f"runs/{row['experiment']}/{row['reading']}/{row['setting']}/{row['kind']}/seed-"
        assert row["runs"] == [f"{prefix}{s}" for s in row["seeds"]]
        assert len(row["generations_to_success"]) == len(row["runs"])
        for rel, found in zip(row["runs"], row["generations_to_success"]):
            assert (out / rel).is_dir(), rel
            first, ran = _first_success(out / rel / "history.csv")
            assert found == first, rel
            if first is None:
                assert ran == 20, rel  # censored only after the whole limit
            else:
                assert ran == first, rel  # a run stops at its first success
        values = row["generations_to_success"]
        if None not in values:  # the median and quartiles of whole numbers, numpy's linear
            assert row["median"] == pytest.approx(float(np.percentile(values, 50)))
            assert row["iqr"] == pytest.approx(list(np.percentile(values, [25, 75])))
            assert min(values) <= row["ci95"][0] <= row["ci95"][1] <= max(values)
        elif all(v is None for v in values):
            assert (row["median"], row["iqr"], row["ci95"]) == (None, [None, None], [None, None])
        else:  # one of two seeds censored: the median interpolates with it
            assert row["median"] is None
    # Every run appears in exactly one row's runs.
    counted = [rel for r in doc["results"] for rel in r["runs"]]
    assert sorted(counted) == sorted(_run_folders(out))


def test_claims_verdicts_and_report_md(quick):
    out, doc = quick["out"], quick["results"]
    suite = _quick_file()
    report_md = (out / "report.md").read_text(encoding="utf-8")
    quotes = [c["quote"] for e in suite["experiments"] for c in e["claims"]]
    assert len(quotes) == 5
    for quote in quotes:
        assert quote in report_md, quote
    assert [e["id"] for e in doc["experiments"]] == [e["id"] for e in suite["experiments"]]
    for exp, written in zip(doc["experiments"], suite["experiments"]):
        assert [c["quote"] for c in exp["claims"]] == [c["quote"] for c in written["claims"]]
        verdicts = [c["verdict"] for c in exp["claims"]]
        assert all(v in VERDICTS for v in verdicts), verdicts
        for c in exp["claims"]:  # the default's verdict first, then each reading's
            assert c["readings"][0] == {"reading": "default", "verdict": c["verdict"],
                                        "measured": c["measured"]}  # fmt: skip
            assert [r["reading"] for r in c["readings"]] == exp["readings"]
        for row in doc["results"]:
            if row["experiment"] == exp["id"]:
                k = exp["readings"].index(row["reading"])
                assert row["verdict"] == _overall(
                    [c["readings"][k]["verdict"] for c in exp["claims"]]
                )


def test_videos_exist_and_report_html_references_them(quick):
    out, doc = quick["out"], quick["results"]
    report_html = (out / "report.html").read_text(encoding="utf-8")
    videos = 0
    for exp in doc["experiments"]:
        rows = [r for r in doc["results"] if r["experiment"] == exp["id"]]
        winners = [rel for r in rows for rel, v in zip(r["runs"], r["generations_to_success"])
                   if v is not None]  # fmt: skip
        # The film of the experiment's first winning run, or none when no run won.
        assert exp["video"] == (f"{winners[0]}/best.mp4" if winners else None)
        if exp["video"] is None:
            continue
        videos += 1
        assert (out / exp["video"]).stat().st_size > 0
        assert f'src="{exp["video"]}"' in report_html
    assert videos == 4  # every quick experiment had a winner in this run


# ---------------------------------------------------------------- 2. reuse


def test_running_again_reuses_every_run(quick):
    out = quick["out"]
    assert main([*QUICK, "--out", str(out), "--jobs", "2", "-q"]) == 0
    for folder, before in quick["histories"].items():
        history = out / folder / "history.csv"
        assert history.read_bytes() == before, folder
        assert history.stat().st_mtime_ns == quick["mtimes"][folder], folder
    assert (out / "suite.yaml").read_bytes() == quick["suite_yaml"]
    assert _without(_results(out), TIMING_KEYS) == _without(quick["results"], TIMING_KEYS)
    timings = json.loads((out / "reproduce.json").read_text(encoding="utf-8"))
    assert timings["wall_seconds"] > quick["timings"]["wall_seconds"]  # the calls add up
    before = {r["folder"]: r["seconds"] for r in quick["timings"]["runs"]}
    assert {r["folder"] for r in timings["runs"]} == set(before)
    for run in timings["runs"]:
        assert run["seconds"] >= before[run["folder"]]


# ---------------------------------------------------------------- 3. --jobs 1


def test_jobs_1_gives_the_same_figures_as_jobs_2(quick, tmp_path):
    out = tmp_path / "serial"
    only = ("exp1", "exp3")
    status = main([*QUICK, "--only", *only, "--out", str(out), "--jobs", "1", "--no-videos",
                   "-q"])  # fmt: skip
    assert status == 0
    doc = _results(out)
    assert _rows(doc) == _rows(quick["results"], only)
    assert _claims(doc) == _claims(quick["results"], only)
    assert _run_folders(out) == {f for f in _run_folders(quick["out"]) if f.split("/")[1] in only}
    assert json.loads((out / "reproduce.json").read_text(encoding="utf-8"))["jobs"] == 1
    assert [e["video"] for e in doc["experiments"]] == [None, None]


# ---------------------------------------------------------------- 4. Ctrl-C


def _started_until_a_checkpoint(argv: list[str], out: Path) -> subprocess.Popen:
    """`symnav ARGV` in a session of its own, once one of its runs has written a checkpoint."""
    child = subprocess.Popen(
        [sys.executable, "-m", "symnav.app", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    end = time.monotonic() + 120
    while not glob.glob(str(out / "runs/*/*/*/*/*/checkpoint.npz")):
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < end, "no run wrote a checkpoint in 120 s"
        time.sleep(0.02)
    return child


@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
def test_ctrl_c_stops_the_suite_and_the_same_command_continues_it(quick, tmp_path):
    out = tmp_path / "stopped"
    argv = [*QUICK, "--out", str(out), "--jobs", "2"]
    child = _started_until_a_checkpoint(argv, out)
    os.killpg(child.pid, signal.SIGINT)  # as a terminal sends Ctrl-C: the whole group
    _, err = child.communicate(timeout=120)
    assert child.returncode == 130, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    stopped = re.fullmatch(
        r"symnav reproduce: stopped after (\d+) of 20 runs; the same command continues the "
        r"others",
        lines[0],
    )
    assert stopped, lines[0]
    done = int(stopped.group(1))
    assert done < 20
    assert not (out / "results.json").exists()  # no report of a suite half run
    timings = json.loads((out / "reproduce.json").read_text(encoding="utf-8"))
    assert len(timings["runs"]) == done

    assert main([*argv, "--no-videos", "-q"]) == 0
    doc = _results(out)
    whole = quick["results"]
    assert [r["generations_to_success"] for r in doc["results"]] == [
        r["generations_to_success"] for r in whole["results"]
    ]
    assert _rows(doc) == _rows(whole)
    assert _claims(doc) == _claims(whole)
    assert doc["failures"] == []
    for folder in _run_folders(quick["out"]):  # continued runs: the uninterrupted histories
        assert _history_rows(out / folder / "history.csv") == _history_rows(
            quick["out"] / folder / "history.csv"
        ), folder


# ---------------------------------------------------------------- 5. bad input

MINI = """\
suite: mini
seeds: 1
generations: 3
set: [ga.population=10]
experiments:
  - id: e1
    title: Tiny
    kinds: [symmetric]
    settings:
      - {name: a, set: [track.name=map1]}
      - {name: b, set: [track.name=map2]}
    claims:
      - quote: a is fastest
        paper: "fewest"
        rule: {test: fewest, kind: symmetric, setting: a}
"""


def _fails(capsys, argv: list[str]) -> str:
    """main(argv) exits 2 with one line on stderr and no traceback; that line."""
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


def _mini(tmp_path: Path, name: str, old: str, new: str) -> Path:
    assert old in MINI
    path = tmp_path / f"{name}.yaml"
    path.write_text(MINI.replace(old, new), encoding="utf-8")
    return path


def test_the_mini_suite_itself_is_valid():
    suite = parse_suite(MINI, "mini.yaml")
    assert [r.folder for r in suite.runs()] == [
        "runs/e1/default/a/symmetric/seed-0",
        "runs/e1/default/b/symmetric/seed-0",
    ]


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("seeds: 1", "seeds: 0", "mini.yaml:2:8: seeds: must be >= 1 (got 0)"),
        ("seeds: 1", "seeds: 1.5", "mini.yaml:2:8: seeds: expected a whole number (got 1.5)"),
        ("generations: 3", "generations: 1000001",
         "mini.yaml:3:14: generations: must be <= 1000000 (got 1000001)"),
        ("experiments:\n", "experiments: []\nx:\n",
         "mini.yaml:6:1: x: unknown key (allowed: suite, seeds, experiments, title, set, "
         "readings, config, generations)"),
        ("kinds: [symmetric]", "kinds: [symetric]",
         "mini.yaml:8:13: experiments[0].kinds[0]: must be one of symmetric, unconstrained "
         "(got 'symetric'); did you mean symmetric?"),
        ("    settings:\n", "    settings: []\n    x:\n",
         "mini.yaml:10:5: experiments[0].x: unknown key (allowed: id, title, kinds, settings, "
         "claims, section, evaluate, set, readings, curve)"),
        ("{name: a, set: [track.name=map1]}", "{name: a, set: [track.name=map1], x: true}",
         "mini.yaml:10:46: experiments[0].settings[0].x: expected a number (got True)"),
    ],
)  # fmt: skip
def test_a_suites_values_are_read_with_the_typed_readers_wordings(old, new, expected):
    with pytest.raises(SuiteError) as caught:
        parse_suite(MINI.replace(old, new, 1), "mini.yaml")
    assert str(caught.value) == expected


def test_a_suites_whole_numbers_may_be_written_as_floats():
    suite = parse_suite(MINI.replace("seeds: 1", "seeds: 2.0").replace("s: 3", "s: 3.0"), "m.yaml")
    assert suite.seeds == (0, 1) and suite.generations == 3 and type(suite.generations) is int


def test_a_suites_lists_must_not_be_empty():
    empty = MINI[: MINI.index("experiments:")] + "experiments: []\n"
    with pytest.raises(SuiteError) as caught:
        parse_suite(empty, "mini.yaml")
    assert str(caught.value) == (
        "mini.yaml:5:14: experiments: expected a non-empty list of experiments (got [])"
    )
    no_settings = MINI.replace(
        "    settings:\n      - {name: a, set: [track.name=map1]}\n"
        "      - {name: b, set: [track.name=map2]}\n",
        "    settings: []\n",
    )
    with pytest.raises(SuiteError) as caught:
        parse_suite(no_settings, "mini.yaml")
    assert str(caught.value) == (
        "mini.yaml:9:15: experiments[0].settings: expected a non-empty list of settings (got [])"
    )


@pytest.mark.parametrize(
    ("name", "old", "new", "expected"),
    [
        ("syntax", "kinds: [symmetric]", "kinds: [symmetric",
         "{p}:9:13: YAML syntax error: expected ',' or ']', but got ':'"),
        ("key", "    title: Tiny\n", "    title: Tiny\n    colour: red\n",
         "{p}:8:5: experiments[0].colour: unknown key (allowed: id, title, kinds, settings, "
         "claims, section, evaluate, set, readings, curve)"),
        ("rule", "setting: a}", "setting: c}",
         "{p}:15:15: experiments[0].claims[0].rule: setting: must be a setting of the "
         "experiment: a, b (got 'c')"),
        ("value", "track.name=map2]", "track.name=map2, ga.population=1]",
         "{p}:11:42: experiments[0].settings[1].set[1]: ga.population: must be >= 2 (got 1)"),
    ],
    ids=["syntax", "unknown-key", "rule-setting", "set-value"],
)  # fmt: skip
def test_a_bad_suite_file_names_its_file_line_and_field(tmp_path, capsys, name, old, new, expected):
    path = _mini(tmp_path, name, old, new)
    out = tmp_path / "out"
    line = _fails(capsys, ["reproduce", "--suite", str(path), "--out", str(out)])
    assert line == expected.format(p=path)
    assert not out.exists()  # checked whole before anything is written


def test_a_bad_shared_set_item_names_the_suites_set_line(tmp_path, capsys):
    path = _mini(tmp_path, "shared", "ga.population=10", "ga.population=1")
    line = _fails(capsys, ["reproduce", "--suite", str(path), "--out", str(tmp_path / "o")])
    # The suite's own `set` is checked first, at its own line.
    assert re.fullmatch(
        rf"{re.escape(str(path))}:4:\d+: set(\[0\])?: ga\.population: must be >= 2 \(got 1\)",
        line,
    ), line


def test_a_set_item_without_a_value_is_named(tmp_path, capsys):
    path = _mini(tmp_path, "item", "track.name=map2]", "track.name=map2, ga.population]")
    line = _fails(capsys, ["reproduce", "--suite", str(path), "--out", str(tmp_path / "o")])
    assert line == (
        f"{path}:11:42: experiments[0].settings[1].set[1]: expected SECTION.KEY=VALUE "
        "(got 'ga.population')"
    )


def test_unknown_only_names_the_known_experiments(tmp_path, capsys):
    out = tmp_path / "out"
    line = _fails(capsys, [*QUICK, "--only", "exp9", "--out", str(out)])
    known = ", ".join(e.id for e in load_suite("quick").experiments)
    assert known == "exp1, exp2, exp3, exp6"
    assert line == f"{resolve('quick')}: experiments: no experiment 'exp9' (the suite has {known})"
    assert not out.exists()


def test_a_missing_suite_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    line = _fails(capsys, ["reproduce", "--suite", "nosuch", "--out", "out"])
    assert line == (
        "nosuch: no shipped suite or file named 'nosuch' (shipped: all-terrain, generalisation, "
        "paper, quick)"
    )
    line = _fails(capsys, ["reproduce", "--suite", "nosuch.yaml", "--out", "out"])
    assert line == "nosuch.yaml: cannot read: the file does not exist"
    assert not (tmp_path / "out").exists()


def test_out_that_is_a_file(tmp_path, capsys):
    out = tmp_path / "a-file"
    out.write_text("x", encoding="utf-8")
    line = _fails(capsys, [*QUICK, "--out", str(out)])
    assert line == f"symnav: reproduce: --out {out} is a file, not a folder"
    assert out.read_text(encoding="utf-8") == "x"


def test_report_on_a_folder_without_a_suite(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    line = _fails(capsys, ["report", str(tmp_path / "empty")])
    assert line == f"symnav: report: {tmp_path / 'empty'} holds no reproduced suite (no suite.yaml)"
    assert list((tmp_path / "empty").iterdir()) == []


def test_address_needs_the_ray_backend(tmp_path, capsys):
    out = tmp_path / "out"
    line = _fails(capsys, [*QUICK, "--address", "127.0.0.1:6379", "--out", str(out)])
    assert line == "symnav: reproduce: --address names a Ray cluster: give it with --backend ray"
    assert not out.exists()


def test_out_holding_another_suite_is_refused(quick, tmp_path, capsys):
    out = quick["out"]
    other = tmp_path / "other.yaml"
    text = resolve("quick").read_text(encoding="utf-8")
    assert text.count("\nsuite: quick\n") == 1
    other.write_text(text.replace("\nsuite: quick\n", "\nsuite: other\n"), encoding="utf-8")
    assert load_suite(other).name == "other"
    before = {p: p.read_bytes() for p in (out / "suite.yaml", out / "results.json")}
    line = _fails(capsys, ["reproduce", "--suite", str(other), "--out", str(out)])
    assert line == f"symnav: reproduce: {out} holds the suite 'quick'; give another --out"
    assert {p: p.read_bytes() for p in before} == before


# ---------------------------------------------------------------- 6. Ray


def test_ray_backend_gives_the_local_figures(quick, tmp_path):
    try:
        import ray  # noqa: F401
    except ImportError as exc:
        pytest.fail(f"the ray backend cannot be tested: import ray failed ({exc}); "
                    "install the test extra: pip install -e '.[test]'")  # fmt: skip
    out = tmp_path / "ray"
    status = main([*QUICK, "--only", "exp3", "--out", str(out), "--jobs", "2", "--backend",
                   "ray", "--no-videos", "-q"])  # fmt: skip
    assert status == 0
    doc = _results(out)
    assert _rows(doc) == _rows(quick["results"], ("exp3",))
    assert _claims(doc) == _claims(quick["results"], ("exp3",))
    assert json.loads((out / "reproduce.json").read_text(encoding="utf-8"))["backend"] == "ray"
    for folder in _run_folders(out):
        assert _history_rows(out / folder / "history.csv") == _history_rows(
            quick["out"] / folder / "history.csv"
        ), folder


# ---------------------------------------------------------------- 7. report from the runs


def test_report_regenerates_the_figures_from_the_run_folders_alone(quick, tmp_path):
    source = quick["out"]
    out = tmp_path / "copy"
    shutil.copytree(source, out)
    for name in ("results.json", "report.md", "report.html", "reproduce.json"):
        (out / name).unlink()
    shutil.rmtree(out / "figures")
    assert main(["report", str(out)]) == 0
    for name in ("results.json", "report.md", "report.html"):
        assert (out / name).is_file(), name
    doc, whole = _results(out), quick["results"]
    # Without reproduce.json there are no timings, no machine and no --jobs to tell.
    ignored = TIMING_KEYS | {"command", "machine"}
    assert _without(doc, ignored) == _without(whole, ignored)
    assert doc["machine"] == {} and doc["wall_seconds"] == 0.0
    pngs = sorted(p.name for p in (source / "figures").glob("*.png"))
    assert sorted(p.name for p in (out / "figures").glob("*.png")) == pngs
    for name in pngs:  # the same figures, byte for byte
        assert (out / "figures" / name).read_bytes() == (source / "figures" / name).read_bytes()


@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
def test_sigterm_stops_a_one_job_suite_after_the_run_in_flight_keeps_its_checkpoint(
    quick, tmp_path
):
    """With one job the runs train in this process: the signal stops the run in flight (its
    checkpoint kept) and no further run starts."""
    out = tmp_path / "one-job"
    argv = [*QUICK, "--out", str(out), "--jobs", "1", "--no-videos", "-q"]
    child = _started_until_a_checkpoint(argv, out)
    os.killpg(child.pid, signal.SIGTERM)
    _, err = child.communicate(timeout=120)
    assert child.returncode == 143, err
    assert "Traceback" not in err
    assert re.search(r"stopped after \d+ of 20 runs; the same command continues", err), err
    timings = json.loads((out / "reproduce.json").read_text(encoding="utf-8"))
    assert timings["runs"][-1]["status"] == 143  # the run in flight, and no run after it
    assert all(r["status"] == 0 for r in timings["runs"][:-1])
    assert len(timings["runs"]) < 20
    assert main(argv) == 0
    assert _rows(_results(out)) == _rows(quick["results"])


def test_a_folder_without_reproduce_json_reports_the_readings_it_holds(quick, tmp_path):
    """No reproduce.json to say which readings ran: the report takes those with run folders,
    so a suite reproduced with --readings default still reports (and no reading is missing)."""
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(quick["out"], out)
    (out / "reproduce.json").unlink()
    shutil.rmtree(out / "runs" / "exp6" / "elitism_fill")
    assert main(["report", str(out), "--no-videos"]) == 0
    doc = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert [r["id"] for r in doc["readings"]] == ["default"]
    assert doc["failures"] == []
    (out / "reproduce.json").write_text("{}", encoding="utf-8")
    shutil.copytree(quick["out"] / "runs" / "exp6" / "elitism_fill", out / "runs/exp6/elitism_fill")
    assert main(["report", str(out), "--no-videos"]) == 0
    doc = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert [r["id"] for r in doc["readings"]] == ["default", "elitism_fill"]


def test_a_non_empty_out_that_is_no_suite_folder_is_refused_before_any_run(tmp_path, capsys):
    from symnav.app.cli.main import main

    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["reproduce", "--suite", "quick", "--out", str(out), "-q"]) == 2
    assert capsys.readouterr().err == (
        f"symnav: reproduce: --out {out} is not empty and not a suite's folder (it holds "
        "notes.txt); give a new folder, or the folder a suite was reproduced into\n"
    )
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_a_stopped_run_says_whether_it_has_a_checkpoint(tmp_path):
    """A run stopped by a signal is told apart: with its last checkpoint kept, or stopped
    before its first one (nothing to continue from but its start)."""
    from symnav.app.experiments.reproduce import RunResult, _describe

    (tmp_path / "runs" / "a").mkdir(parents=True)
    (tmp_path / "runs" / "b").mkdir(parents=True)
    (tmp_path / "runs" / "a" / "checkpoint.npz").write_bytes(b"")
    stopped = [_describe(RunResult(f"runs/{f}", 130, 1.0), tmp_path) for f in "ab"]
    assert stopped == [
        "runs/a: stopped; its last checkpoint is kept",
        "runs/b: stopped before its first checkpoint",
    ]
