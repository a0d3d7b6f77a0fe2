"""`--set optimizer.kind=cmaes` end to end: the run folder, resume, workers, errors."""

from __future__ import annotations

import io
import sys

import numpy as np
import pytest
import yaml

from symnav.app.cli.main import main
from symnav.app.runs.checkpoint import read_checkpoint
from symnav.app.runs.history import HISTORY_HEADER

pytestmark = pytest.mark.slow  # (pyproject.toml: what slow holds)


@pytest.fixture
def tiny_options(tiny_options):
    """The tiny run, with CMA-ES for the optimizer."""
    return ["--set", "optimizer.kind=cmaes", *tiny_options]


def _rows(folder):
    lines = (folder / "history.csv").read_text().splitlines()
    return lines[0], [line.rsplit(",", 1)[0] for line in lines[1:]]  # without the seconds


def test_a_cmaes_run_writes_the_same_run_folder(train_map6):
    status, out = train_map6("run", "--generations", "4", "--keep-going")
    assert status == 0
    header, rows = _rows(out)
    assert tuple(header.split(",")) == HISTORY_HEADER
    assert [int(r.split(",")[0]) for r in rows] == [1, 2, 3, 4]
    assert yaml.safe_load((out / "config.yaml").read_text())["optimizer"]["kind"] == "cmaes"
    checkpoint = read_checkpoint(out)
    assert checkpoint.generation == 4 and checkpoint.population.shape == (12, 32)
    state = checkpoint.optimizer
    assert state["C"].shape == (32, 32) and state["mean"].shape == (32,)
    assert int(state["countiter"]) == 3 and float(state["sigma"]) > 0
    best = yaml.safe_load((out / "best.yaml").read_text())
    assert len(best["genes"]) == 32
    assert max(float(r.split(",")[1]) for r in rows) == pytest.approx(best["fitness"])
    text = (out / "checkpoint.yaml").read_text()
    assert "optimizer.sigma" in text and "optimizer.C" in text


def test_resume_equals_uninterrupted(train_map6):
    _, whole = train_map6("whole", "--generations", "6", "--keep-going")
    _, part = train_map6("part", "--generations", "3", "--keep-going")
    assert main(["train", "--resume", str(part), "--set", "run.generations=6", "-q"]) == 0
    assert _rows(whole) == _rows(part)
    a, b = read_checkpoint(whole), read_checkpoint(part)
    assert np.array_equal(a.population, b.population) and set(a.optimizer) == set(b.optimizer)
    assert all(np.array_equal(a.optimizer[k], b.optimizer[k]) for k in a.optimizer)


def test_same_history_whatever_the_workers(train_map6):
    _, one = train_map6("one", "--generations", "3", "--keep-going", "--workers", "1")
    _, two = train_map6("two", "--generations", "3", "--keep-going", "--workers", "2")
    assert _rows(one) == _rows(two)


def test_the_ga_and_cmaes_differ_from_the_first_generation_on(tmp_path, train_map6, tiny_options):
    _, es = train_map6("es", "--generations", "2", "--keep-going")
    ga = tmp_path / "ga"
    tiny_ga = [
        item if item != "optimizer.kind=cmaes" else "optimizer.kind=ga" for item in tiny_options
    ]
    tiny_ga += ["--set", "ga.tournament_size=3"]
    args = ["train", "--track", "map6", "--seed", "3", "--out", str(ga), *tiny_ga]
    assert main([*args, "--generations", "2", "--keep-going"]) == 0
    assert read_checkpoint(ga).optimizer == {}
    assert not np.array_equal(read_checkpoint(ga).population, read_checkpoint(es).population)


def test_resume_refuses_another_optimizer(capsys, train_map6):
    _, out = train_map6("run", "--generations", "2", "--keep-going")
    config = out / "config.yaml"
    config.write_text(config.read_text().replace("kind: cmaes", "kind: ga"))
    capsys.readouterr()
    assert main(["train", "--resume", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "optimizer.kind was 'cmaes', is now 'ga'" in err and "Traceback" not in err


def test_a_damaged_optimizer_array_is_one_line(capsys, train_map6):
    _, out = train_map6("run", "--generations", "2", "--keep-going")
    path = out / "checkpoint.npz"
    with np.load(path) as loaded:
        arrays = {name: loaded[name] for name in loaded.files}
    arrays["optimizer.C"] = np.zeros((3, 3))
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    path.write_bytes(buffer.getvalue())
    capsys.readouterr()
    assert main(["train", "--resume", str(out), "--set", "run.generations=3", "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(
        "checkpoint.npz: CMA-ES array 'C': expected numbers of shape (32, 32) (got shape "
        "(3, 3) of float64) (optimizer.kind is cmaes)"
    )
    assert len(err.splitlines()) == 1


@pytest.mark.parametrize(
    ("items", "message"),
    [
        (["optimizer.kind=pso"], "optimizer.kind: must be one of ga, cmaes (got 'pso')"),
        (["optimizer.sigma0=0"], "optimizer.sigma0: must be > 0 (got 0.0)"),
        (["optimizer.sigma0=.nan"], "optimizer.sigma0: expected a finite number"),
        (
            ["optimizer.kind=cmaes", "ga.population=2", "ga.tournament_size=2"],
            "ga.population: must be between 3 and 20000 for CMA-ES (got 2)",
        ),
        (
            ["optimizer.kind=cmaes", "network.hidden=[200, 200]"],
            "network.hidden: CMA-ES takes at most 2000 genes",
        ),
        (
            ["optimizer.kind=cmaes", "ga.gene_low=1", "ga.gene_high=1"],
            "ga.gene_high: must be > gene_low = 1.0",
        ),
    ],
    ids=["kind", "sigma0", "nan", "population", "genes", "range"],
)
def test_bad_optimizer_settings_are_one_line_errors(tmp_path, capsys, items, message):
    args = ["train", "--out", str(tmp_path / "x"), "--no-record", "-q"]
    for item in items:
        args += ["--set", item]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_without_pycma_the_error_says_how_to_install_it(capsys, monkeypatch, train_map6):
    monkeypatch.setitem(sys.modules, "cma", None)  # `import cma` raises ImportError
    status, out = train_map6("run", "--generations", "1")
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(
        "optimizer.kind=cmaes: CMA-ES needs pycma: pip install 'symnav[cmaes]' "
        "(or pip install 'cma~=4.6.0')"
    )
    assert not out.exists()


def test_a_ga_only_setting_does_not_bind_cmaes(tmp_path):
    """tournament_size 10 (the GA's default) and a population of 3: a valid CMA-ES run."""
    out = tmp_path / "small"
    argv = ["train", "--track", "map6", "--set", "optimizer.kind=cmaes", "--set",
            "ga.population=3", "--set", "sensor.beams=7", "--set", "episode.max_ticks=60",
            "--generations", "1", "--no-record", "-q", "--workers", "1",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert (out / "checkpoint.npz").is_file()
    assert main([*argv[:-1], str(tmp_path / "ga"), "--set", "optimizer.kind=ga"]) == 2
