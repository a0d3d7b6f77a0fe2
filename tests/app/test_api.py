"""symnav.app.api: the Python API the command line is a thin layer over."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from symnav.app import api
from symnav.app.cli.main import main
from symnav.app.runs.history import HistoryRow
from symnav.tracks.infra.located_yaml import SourceError

ROOT = Path(__file__).resolve().parents[2]
SMALL = ("ga.population=12", "ga.tournament_size=3", "sensor.beams=7", "episode.max_ticks=150")


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> api.Run:
    config = api.load_config(overrides=SMALL)
    out = tmp_path_factory.mktemp("api") / "run"
    return api.train(
        config, api.load_track("map1"), seed=1, generations=2, keep_going=True, out=out
    )


def test_train_returns_the_run_as_written(small_run):
    assert [row.generation for row in small_run.history] == [1, 2]
    assert all(isinstance(row, HistoryRow) for row in small_run.history)
    best = yaml.safe_load((small_run.folder / "best.yaml").read_text())
    np.testing.assert_array_equal(small_run.best_genes, best["genes"])
    assert small_run.best_fitness == best["fitness"]
    assert small_run.best_fitness == max(row.best_fitness for row in small_run.history)
    found = [row.generation for row in small_run.history if row.success]
    assert small_run.first_success == (found[0] if found else None)
    assert not (small_run.folder / "best.mp4").exists()  # the API films only when asked
    again = api.load_run(small_run.folder)
    assert again.history == small_run.history and again.folder == small_run.folder
    np.testing.assert_array_equal(again.best_genes, small_run.best_genes)


def test_train_equals_the_command_line(small_run, tmp_path):
    folder = tmp_path / "cli"
    argv = ["train", "--track", "map1", "--seed", "1", "--generations", "2", "--keep-going"]
    argv += ["--no-record", "-q", "--out", str(folder), "--workers", "1"]
    for item in SMALL:
        argv += ["--set", item]
    assert main(argv) == 0
    cli_rows = (folder / "history.csv").read_text().splitlines()
    api_rows = (small_run.folder / "history.csv").read_text().splitlines()
    strip = [",".join(r.split(",")[:-1]) for r in cli_rows]  # all but the seconds column
    assert strip == [",".join(r.split(",")[:-1]) for r in api_rows]


def test_evaluate_has_exactly_the_keys_of_the_json_command(small_run, capsys):
    result = api.evaluate(small_run)
    assert tuple(result) == api.EVALUATE_KEYS
    assert main(["evaluate", str(small_run.folder), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == result
    # a best.yaml path, the folder and the Run agree; the training episode is replayed
    assert api.evaluate(small_run.folder / "best.yaml") == result
    assert result["fitness"] == pytest.approx(small_run.best_fitness, rel=0, abs=0)


def test_evaluate_on_another_track_object_or_name(small_run):
    by_name = api.evaluate(small_run, "map2")
    by_object = api.evaluate(small_run, api.load_track("map2"))
    assert by_name == by_object
    assert by_name["progress_fraction"] <= 1.0


def test_simulation_runs_your_own_chromosomes():
    config = api.load_config(overrides=["sensor.beams=5", "network.hidden=[3]"])
    sim = api.simulation(config, api.load_track("map1"), capacity=4)
    genes = np.random.default_rng(0).uniform(-1, 1, (4, sim.setup.network.n_genes))
    outcome = sim.run(genes, np.random.SeedSequence(0).spawn(4))
    assert outcome.fitness.shape == (4,) and np.all(outcome.fitness >= 0)
    with pytest.raises(ValueError, match=r"^capacity: must be between 1 and 20000 cars \(got 0\)"):
        api.simulation(config, api.load_track("map1"), capacity=0)
    with pytest.raises(ValueError, match=r"^capacity: must be between 1 and 20000 cars"):
        api.simulation(config, api.load_track("map1"), capacity=10**9)
    with pytest.raises(TypeError, match=r"^track must be a Track, from load_track \(got str\)"):
        api.simulation(config, "map1", capacity=4)
    with pytest.raises(TypeError, match=r"^config must be a Config, from load_config"):
        api.train(None, api.load_track("map1"))


def test_bad_keyword_values_are_config_errors(tmp_path):
    config = api.load_config()
    with pytest.raises(SourceError, match=r"run\.seed: must be >= 0 \(got -1\)"):
        api.train(config, api.load_track("map1"), seed=-1, out=tmp_path / "x")
    with pytest.raises(SourceError, match=r"run\.generations: must be >= 1"):
        api.train(config, api.load_track("map1"), generations=0, out=tmp_path / "y")
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_load_config_names_the_field_and_load_track_the_name():
    with pytest.raises(SourceError, match=r"ga\.population: must be >= 2"):
        api.load_config(overrides=["ga.population=1"])
    with pytest.raises(SourceError, match="nope"):
        api.load_track("nope")


def _python_blocks(markdown: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", markdown, flags=re.S)


@pytest.mark.slow
def test_the_readme_example_runs(tmp_path, monkeypatch, capsys):
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Python API", 1)[1]
    (block,) = _python_blocks(section)[:1]
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "README.md", "exec"), {"__name__": "__main__"})
    printed = capsys.readouterr().out.splitlines()
    assert (tmp_path / "runs" / "api-demo" / "best.yaml").is_file()
    first, fitness = printed[0].split()
    run = api.load_run(tmp_path / "runs" / "api-demo")
    assert first == str(run.first_success) and float(fitness) == round(run.best_fitness, 1)
    assert set(
        json.loads(printed[1].replace("'", '"').replace("True", "true").replace("False", "false"))
    ) == set(api.EVALUATE_KEYS)


def test_api_arguments_of_the_wrong_type_name_the_argument():
    import pytest

    with pytest.raises(TypeError, match="vehicle must be a VehicleParams"):
        api.load_track("map1", "big")
    with pytest.raises(TypeError, match="name_or_path must be a str or a path"):
        api.load_track(5)
    with pytest.raises(TypeError, match="overrides must be a list"):
        api.load_config(None, "ga.population=50")
    with pytest.raises(TypeError, match="path must be a str or a Path"):
        api.load_config(5)
    with pytest.raises(TypeError, match=r"overrides must be a list .*\(got \{'ga.population'"):
        api.load_config(overrides={"ga.population": 10})


def test_the_environments_and_the_simulation_name_a_wrong_argument():
    """Each refusal is a ValueError or TypeError naming the argument, not a later failure."""
    import pytest

    from symnav.app.gym_env import TrackEnv, TrackVectorEnv
    from symnav.app.training.train import TrainingError

    env, vector = TrackEnv(), TrackVectorEnv(3)
    cases = [
        (lambda: env.reset(seed="a"), TypeError, "seed must be a whole number or None"),
        (lambda: env.reset(seed=-1), ValueError, "seed must be >= 0 (got -1)"),
        (lambda: env.reset(options=5), TypeError, "options must be a dict or None (got 5)"),
        (lambda: vector.reset(options=5), TypeError, "options must be a dict or None (got 5)"),
        (lambda: TrackVectorEnv(2, config=5), TypeError, "config must be a Config, a str or"),
        (lambda: TrackEnv(overrides="x"), TypeError, "overrides must be a list"),
    ]
    cases += [
        (lambda: api.evaluate(5), TypeError, "best must be a best.yaml, a run folder or a Run"),
        (lambda: api.load_run(5), TypeError, "folder must be a str or a path (got int)"),
        (lambda: api.evaluate("b.yaml", overrides="x"), TypeError, "overrides must be a list"),
    ]
    for call, kind, message in cases:
        with pytest.raises(kind) as info:
            call()
        assert str(info.value).startswith(message)
    assert issubclass(TrainingError, ValueError)  # api.train's refusals are ValueErrors too
