"""api.evaluate_policy: any policy on a held-out set, by `symnav evaluate --tracks`'s rules."""

from __future__ import annotations

import numpy as np
import pytest

from symnav.agents.episode import Simulation
from symnav.agents.network import forward
from symnav.agents.seeding import evaluation_seeds
from symnav.app import api
from symnav.app.replay.controller import load_controller
from symnav.app.replay.evaluation import evaluate_on
from symnav.app.setup.build import build_setup
from symnav.tracks import track_file
from symnav.tracks.model import ParamError


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, train_tiny_run):
    return train_tiny_run(tmp_path_factory.mktemp("run") / "run")


def ga_policy(best, overrides=()):
    """The chromosome of `best` as a policy: its network's forward pass on the observation,
    the action its steering (o1 - o2, as the environment reads it)."""
    controller = load_controller(best, None, None, overrides)
    weights = controller.setup.network.expand(controller.genes[None, :])
    odd = controller.setup.network.odd_inputs

    def policy(observation: np.ndarray) -> float:
        inputs = np.asarray(observation, dtype=np.float64)[None, :]
        outputs = forward(weights, inputs, odd_inputs=odd)
        return float(outputs[0, 0] - outputs[0, 1])

    return policy


@pytest.mark.parametrize(
    "spec, overrides, noise_seeds",
    [
        ("generated:3", (), 1),
        ("generated:3", ("sensor.model=lidar",), 1),  # a noisy sensor: the same draws
        ("lists", ("sensor.model=lidar",), 3),
    ],
)
def test_a_ga_driver_as_a_policy_gives_evaluates_results_exactly(
    run_dir, tmp_path, spec, overrides, noise_seeds
):
    if spec == "lists":
        (tmp_path / "set.txt").write_text("map1\nmap2\ngenerated-7.yaml\n", encoding="utf-8")
        track_file.save(track_file.load("map7"), tmp_path / "generated-7.yaml")
        spec = str(tmp_path / "set.txt")
    expected = evaluate_on(run_dir, spec, noise_seeds=noise_seeds, seed=5, overrides=overrides)
    got = api.evaluate_policy(
        ga_policy(run_dir, overrides),
        spec,
        noise_seeds=noise_seeds,
        seed=5,
        config=run_dir / "config.yaml",
        overrides=overrides,
        observation_dtype=np.float64,
    )
    assert got == expected
    assert len(got["per_track"]) == 3 * noise_seeds
    assert len({row["progress_fraction"] for row in got["per_track"]}) > 1
    if noise_seeds > 1:
        assert got["success_rule"] == {"noise_seeds": 3, "rate": 0.8}


def test_float32_observations_are_the_environments(run_dir):
    """By default the policy sees what symnav/Track-v0 gives (float32, as a learner trained
    on it): within its space; the GA driver then ends within rounding of evaluate's."""
    seen = []
    policy = ga_policy(run_dir)

    def watching(observation):
        seen.append(observation)
        return policy(observation)

    got = api.evaluate_policy(watching, "generated:2", config=run_dir / "config.yaml")
    expected = evaluate_on(run_dir, "generated:2", seed=0)
    assert {o.dtype for o in seen} == {np.dtype(np.float32)} and len(seen) > 50
    assert all(o.shape == (7,) and (0 <= o).all() and (o <= 1).all() for o in seen)
    for mine, theirs in zip(got["per_track"], expected["per_track"]):
        assert mine["ticks"] == theirs["ticks"] and mine["success"] == theirs["success"]
        assert mine["progress_fraction"] == pytest.approx(theirs["progress_fraction"], abs=1e-6)


def _straight_on(track: str, config: api.Config, seeds) -> list[dict]:
    """Steering 0 for every draw, driven on the Simulation itself (no environment)."""
    simulation = Simulation(build_setup(config, api.load_track(track)), 1)
    rows = []
    for k, noise in enumerate(seeds):
        episode = simulation.begin(np.zeros((1, simulation.setup.network.n_genes)), [noise])
        while not episode.done:
            simulation.tick(episode, steering=np.zeros(1))
        rows.append(
            {
                "track": track,
                "noise_seed": None if len(seeds) == 1 else k,
                "success": bool(episode.success[0]),
                "progress_fraction": float(episode.best[0] / simulation.total),
                "ticks": int(episode.ticks[0]),
            }
        )
    return rows


def test_a_constant_policy_gives_a_known_result(tmp_path):
    assert api.evaluate_policy(lambda observation: 0.0, "map1") == {
        "tracks": 1,
        "success_rate": 1.0,
        "mean_progress_fraction": 1.0,
        "per_track": [
            {
                "track": "map1",
                "noise_seed": None,
                "success": True,
                "progress_fraction": 1.0,
                "ticks": 213,
            }
        ],
    }
    (tmp_path / "set.txt").write_text("map1\nmap2\n", encoding="utf-8")
    overrides = ["sensor.model=lidar"]
    got = api.evaluate_policy(
        lambda observation: np.zeros(1, dtype=np.float32),
        tmp_path / "set.txt",
        noise_seeds=2,
        seed=3,
        overrides=overrides,
    )
    config = api.load_config(overrides=overrides)
    rows = [r for t in ("map1", "map2") for r in _straight_on(t, config, evaluation_seeds(3, 2))]
    assert rows[0]["ticks"] == 213 and rows[0]["success"] and not rows[2]["success"]
    assert got == {
        "tracks": 2,
        "success_rate": 0.5,  # map1 driven (2 of 2 draws), map2 not (0 of 2)
        "mean_progress_fraction": float(np.mean([r["progress_fraction"] for r in rows])),
        "per_track": rows,
        "drive_success_rate": 0.5,
        "success_rule": {"noise_seeds": 2, "rate": 0.8},
        "goal_rates": [1.0, 0.0],
    }


def test_progress_is_told_before_each_track():
    told = []
    api.evaluate_policy(
        lambda observation: 1.0, "generated:2:7", progress=lambda *a: told.append(a)
    )
    assert told == [(0, 2, "generated-7"), (1, 2, "generated-8")]


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"policy": 3}, TypeError, "policy must be a callable observation -> action (got int)"),
        ({"noise_seeds": 0}, ParamError, "noise_seeds: must be between 1 and 1000 (got 0)"),
        ({"noise_seeds": 1001}, ParamError, "noise_seeds: must be between 1 and 1000 (got 1001)"),
        ({"noise_seeds": True}, TypeError, "noise_seeds must be a whole number (got True)"),
        ({"seed": -1}, ParamError, "seed: must be between 0 and 2**64 - 1 (got -1)"),
        ({"seed": 2**64}, ParamError,
         "seed: must be between 0 and 2**64 - 1 (got 18446744073709551616)"),
        ({"seed": 1.5}, TypeError, "seed must be a whole number (got 1.5)"),
        ({"progress": "yes"}, TypeError, "progress must be a callable or None (got str)"),
        ({"tracks": "generated:0"}, ValueError,
         "tracks: N must be between 1 and 10000 (got 'generated:0')"),
        ({"tracks": "generated:1,lane_widths=50-70"}, ValueError,
         "tracks: generated-4294967296+lane_widths=50-70: lane_widths: the low end 50 px "
         "leaves no room for obstacles; the narrowest lane the generator can use is 68.75 px "
         "(a gap of the car's width 20 px + gap_margin 35 px beside an obstacle 20 % of the "
         "lane deep)"),
        ({"observation_dtype": "int8"}, ValueError,
         "observation_dtype must be np.float32 or np.float64 (got 'int8')"),
        ({"policy": lambda o: "left"}, TypeError,
         "policy must return a number or an array of one (got str)"),
        ({"policy": lambda o: [0.1, 0.2]}, ValueError,
         "policy must return one steering fraction (got 2 numbers)"),
        ({"policy": lambda o: np.nan}, ValueError,
         "policy returned nan on map1: the action must be finite"),
    ],
)  # fmt: skip
def test_bad_arguments_are_refused_in_one_line(kwargs, error, message):
    arguments = {"policy": lambda observation: 0.0, "tracks": "map1"} | kwargs
    with pytest.raises(error) as caught:
        api.evaluate_policy(arguments.pop("policy"), arguments.pop("tracks"), **arguments)
    assert str(caught.value) == message
