"""A run with the goal bearing: best.yaml describes the extra input and replays as trained."""

from __future__ import annotations

import json

import yaml

from symnav.app.cli.main import main
from symnav.app.runs.best_file import read_best


def test_a_goal_bearing_run_saves_and_replays_its_odd_input(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--track", "map1", "--generations", "2", "--keep-going", "--workers", "1",
            "--set", "ga.population=10", "--set", "sensor.goal_bearing=true", "--no-record",
            "-q", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    doc = yaml.safe_load((out / "best.yaml").read_text())
    assert doc["network"]["layers"] == [26, 8, 2] and doc["network"]["odd_inputs"] == 1
    assert doc["sensor"]["goal_bearing"] is True
    saved = read_best(out / "best.yaml")
    assert saved.network.odd_inputs == 1 and len(saved.genes) == 8 * (12 + 1) + 2 * 4
    capsys.readouterr()
    assert main(["evaluate", str(out), "--json"]) == 0
    replayed = json.loads(capsys.readouterr().out)
    assert replayed["fitness"] == doc["fitness"]  # the training episode, to the bit
    # Another sensor model keeps the bearing input (the chromosome's layout needs it).
    assert main(["evaluate", str(out), "--json", "--set", "sensor.model=camera"]) == 0


def test_a_best_yaml_whose_odd_inputs_disagree_with_its_sensor_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--track", "map1", "--generations", "1", "--workers", "1", "--set",
            "ga.population=10", "--set", "sensor.goal_bearing=true", "--no-record", "-q",
            "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    path = out / "best.yaml"
    path.write_text(path.read_text().replace("goal_bearing: true", "goal_bearing: false"))
    capsys.readouterr()
    assert main(["evaluate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "network.layers: the first layer must be 25, one input a beam" in err
    assert err.count("\n") == 1
