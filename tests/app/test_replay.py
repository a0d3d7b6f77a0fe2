"""Saved controllers and whole-episode replays (app/replay/controller.py), with no window or
encoder."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from symnav.agents.episode import Simulation
from symnav.app.cli.main import main
from symnav.app.replay.controller import (
    ControllerError,
    best_yaml_path,
    load_controller,
    measure_at,
    replay,
    result_label,
)
from symnav.app.runs.run_folder import RunFileError
from symnav.app.setup.config import ConfigError


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, train_tiny_run) -> Path:
    return train_tiny_run(tmp_path_factory.mktemp("run") / "run")


def test_a_run_folder_or_its_best_yaml_load_the_same_controller(run_dir):
    assert best_yaml_path(run_dir) == run_dir / "best.yaml"
    assert best_yaml_path(run_dir / "best.yaml") == run_dir / "best.yaml"
    a, b = load_controller(run_dir), load_controller(run_dir / "best.yaml")
    assert a.path == b.path == run_dir / "best.yaml"
    np.testing.assert_array_equal(a.genes, b.genes)
    assert a.setup.track.name == "map1" and a.generation == b.generation
    assert load_controller(run_dir, seed=3).noise.entropy == 3


def test_load_controller_errors(tmp_path):
    with pytest.raises(ControllerError, match="no best.yaml"):
        load_controller(tmp_path)
    with pytest.raises(RunFileError) as info:
        load_controller(tmp_path / "missing.yaml")
    assert str(info.value) == f"{tmp_path / 'missing.yaml'}: cannot read: the file does not exist"
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: 1\n", encoding="utf-8")
    with pytest.raises(RunFileError, match=r"bad.yaml:1:1: network: missing \(required: "):
        load_controller(bad)


def test_a_replay_keeps_every_pose_of_the_episode(run_dir):
    controller = load_controller(run_dir)
    simulation = Simulation(controller.setup, 1)
    run = replay(simulation, controller.genes, controller.noise)
    ticks = int(run.outcome.ticks[0])
    assert run.ticks == ticks > 1
    assert run.poses.shape == (ticks + 1, 4) and run.best.shape == (ticks + 1,)
    assert run.ranges.shape == (ticks + 1, controller.setup.sensor.beams)
    np.testing.assert_array_equal(run.poses[0], simulation.start_state)
    assert run.best[0] == 0.0 and (np.diff(run.best) >= 0).all()
    np.testing.assert_allclose(run.ranges[-1], measure_at(simulation, run.poses[-1]))
    label = result_label(run.outcome, controller.setup.episode.max_ticks)
    assert label in ("goal", "crashed", "tick cap", "stalled")


def test_replay_overrides_change_the_sensor_and_episode(run_dir):
    base = load_controller(run_dir)
    changed = load_controller(
        run_dir,
        overrides=[
            "episode.max_ticks=50",
            "sensor.model=lidar",
            "sensor.noise_std=0",
            "track.progress_cell=4",
            "sensor.backend=batched",
        ],
    )
    assert changed.setup.episode.max_ticks == 50 and changed.setup.episode.progress_cell == 4.0
    assert changed.setup.sensor.model == "lidar" and changed.setup.sensor.noise_std == 0.0
    assert changed.setup.sensor.beams == base.setup.sensor.beams  # the network's input stays
    assert changed.setup.backend == "batched"
    np.testing.assert_array_equal(changed.genes, base.genes)


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("sensor.beams=9", "--set sensor.beams=9: sensor.beams: cannot change when replaying"),
        ("vehicle.speed=2", "--set vehicle.speed=2: vehicle.speed: cannot change when replaying"),
        ("sensor.noise_std=0.1", "sensor.noise_std: the basic sensor is noise-free"),
        ("sensor.max_range=0.1", "sensor.max_range: must be between 1 and 1e+06 px (got 0.1)"),
        ("episode.max_ticks=0", "episode.max_ticks: must be between 1 and 1000000 (got 0)"),
        ("episode.max_ticks=abc", "episode.max_ticks: expected a whole number (got 'abc')"),
    ],
)
def test_replay_overrides_are_checked(run_dir, item, message):
    with pytest.raises(ConfigError) as info:
        load_controller(run_dir, overrides=[item])
    assert message in str(info.value) and "\n" not in str(info.value)


def test_evaluate_takes_set(run_dir, capsys):
    assert main(["evaluate", str(run_dir), "--json", "--set", "episode.max_ticks=5"]) == 0
    assert json.loads(capsys.readouterr().out)["ticks"] == 5
