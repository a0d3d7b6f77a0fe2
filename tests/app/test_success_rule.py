"""A noisy success must hold on fresh noise draws; an exact sensor's runs are unchanged."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import yaml

from symnav.agents.episode import Simulation
from symnav.agents.seeding import (
    confirmation_seeds,
    evaluation_seeds,
    individual_seeds,
    on_track,
)
from symnav.agents.success import SuccessRule
from symnav.app.cli.main import main
from symnav.app.runs.best_file import read_best
from symnav.app.runs.history import read_history
from symnav.app.setup.build import build_setup, load_track
from symnav.app.setup.config import load_config, vehicle_params

# The history of these two runs as the version before the success rule wrote it (measured
# with that version: `symnav train --set ga.population=40 --generations 4 --keep-going
# --set run.record=false -q --workers 1`, and the same with `--set sensor.model=lidar --set
# sensor.beams=15`). An exact sensor's history, and a noisy one's under the one-draw rule
# (run.success_noise_seeds=0), must be these to the last bit.
PINNED = {
    "basic": [
        ("1573.466913527485", "993.1829257993566"),
        ("2010.5484685851343", "1162.335477257671"),
        ("2099.0080189167766", "1233.461798289895"),
        ("2410.9538958295593", "1584.7965685580893"),
    ],
    "lidar": [
        ("1435.9513141987518", "1011.8041764071922"),
        ("1523.0025284699661", "1144.4963830130127"),
        ("1595.5600158956315", "1075.6137781353057"),
        ("1705.1120529403954", "1375.2033131684634"),
    ],
}
SMALL = ["--set", "ga.population=40", "--generations", "4", "--keep-going", "--no-record", "-q"]


def _rows(folder):
    with open(folder / "history.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _train(folder, *extra):
    status = main(["train", "--out", str(folder), "--workers", "1", *extra])
    assert status == 0
    return folder


@pytest.mark.parametrize(
    ("model", "extra"),
    [
        ("basic", []),
        ("lidar", ["--set", "sensor.model=lidar", "--set", "sensor.beams=15",
                   "--set", "run.success_noise_seeds=0"]),
    ],
)  # fmt: skip
def test_histories_are_those_of_the_earlier_version(tmp_path, model, extra):
    rows = _rows(_train(tmp_path / model, *SMALL, *extra))
    assert [(r["best_fitness"], r["mean_fitness"]) for r in rows] == PINNED[model]
    assert [r["success_rate"] for r in rows] == ["0.0"] * 4  # none reached the goal


def test_the_rule_is_checked():
    assert SuccessRule() == SuccessRule(10, 0.8)
    with pytest.raises(ValueError, match=r"noise_seeds: must be a whole number from 0 to 1000"):
        SuccessRule(-1)
    with pytest.raises(ValueError, match=r"rate: must be a number in \(0, 1\] \(got 1.5\)"):
        SuccessRule(10, 1.5)
    assert SuccessRule(10, 0.8).confirms(0.8) and not SuccessRule(10, 0.8).confirms(0.7)


def test_confirmation_draws_are_apart_from_every_training_draw():
    """Spawn keys of every stream of a run of seed 5: confirmation, training noise (also on a
    set's later tracks), evaluation; no two equal, so no two streams coincide."""
    confirm = [tuple(s.spawn_key) for s in confirmation_seeds(5, 3, 10)]
    confirm += [tuple(on_track(s, 2).spawn_key) for s in confirmation_seeds(5, 3, 10)]
    training = [tuple(s.spawn_key) for g in range(1, 20) for s in individual_seeds(5, g, 200)]
    training += [tuple(on_track(s, 1).spawn_key) for s in individual_seeds(5, 3, 200)]
    evaluation = [tuple(s.spawn_key) for s in evaluation_seeds(5, 20)]
    assert len(set(confirm)) == 20
    assert not set(confirm) & set(training)
    assert not set(evaluation) & (set(training) | set(confirm))
    assert all(s.entropy == 5 for s in confirmation_seeds(5, 3, 10))
    state = confirmation_seeds(5, 3, 1)[0].generate_state(4)
    assert not any(np.array_equal(state, s.generate_state(4)) for s in individual_seeds(5, 3, 200))


@pytest.fixture(scope="module")
def lidar_run(tmp_path_factory):
    """The paper's lidar (15 beams) on map6, seed 0, until a success the rule confirms."""
    folder = tmp_path_factory.mktemp("lidar") / "run"
    return _train(
        folder, "--set", "sensor.model=lidar", "--set", "sensor.beams=15", "--no-record", "-q"
    )


def test_a_noisy_generation_succeeds_only_when_its_draws_confirm_it(lidar_run):
    rows = read_history(lidar_run / "history.csv")
    rates = [r.success_rate for r in rows]
    assert all(r * 10 == round(r * 10) for r in rates)  # shares of 10 draws
    assert [r.success for r in rows] == [r >= 0.8 for r in rates]
    assert rows[-1].success and not any(r.success for r in rows[:-1])
    # a generation whose best reached the goal in training, but on fewer than 8 of 10 draws
    lucky = [r for r in rows[:-1] if r.best_progress == 1.0]
    assert lucky and all(r.success_rate < 0.8 for r in lucky)


def test_the_rate_is_the_share_of_fresh_draws_that_reach_the_goal(lidar_run):
    """Recomputed independently: the last generation's best (best.yaml) driven on the
    confirmation draws of that generation."""
    rows = read_history(lidar_run / "history.csv")
    best = read_best(lidar_run / "best.yaml")
    assert best.generation == len(rows)  # best.yaml holds the confirmed success
    config = load_config(None, ["sensor.model=lidar", "sensor.beams=15"])
    setup = build_setup(config, load_track("map6", vehicle_params(config)))
    simulation = Simulation(setup, 10)
    outcome = simulation.run(
        np.repeat(best.genes[None], 10, axis=0), confirmation_seeds(0, len(rows), 10)
    )
    assert float(np.mean(outcome.success)) == rows[-1].success_rate
    facts = yaml.safe_load((lidar_run / "best.yaml").read_text())
    assert facts["success"] is True and facts["success_rate"] == rows[-1].success_rate


def test_a_noisy_success_holds_on_other_noise_seeds(lidar_run):
    """The check of a noisy success: 20 draws neither training nor the confirmation used
    (evaluation spawn keys (k,)); at least 70 % reach the goal."""
    from symnav.app.replay.evaluation import evaluate_on

    result = evaluate_on(lidar_run, "map6", noise_seeds=20, seed=0)
    assert result["drive_success_rate"] >= 0.7
    assert result["success_rule"] == {"noise_seeds": 20, "rate": 0.8}
    assert result["goal_rates"] == [result["drive_success_rate"]]
    assert result["success_rate"] == float(result["drive_success_rate"] >= 0.8)


def test_a_one_draw_run_succeeds_on_its_training_draw(tmp_path):
    rows = read_history(
        _train(tmp_path / "one", "--set", "sensor.model=lidar", "--set", "sensor.beams=15",
               "--set", "run.success_noise_seeds=0", "--no-record", "-q") / "history.csv"
    )  # fmt: skip
    assert [r.success for r in rows] == [r.best_progress == 1.0 for r in rows]
    assert [r.success_rate for r in rows] == [float(r.success) for r in rows]


def test_noise_form_and_mean_are_read_and_refused_where_they_mean_nothing():
    c = load_config(None, ["sensor.model=radar_medium", "sensor.noise_form=factor",
                           "sensor.noise_mean=0"])  # fmt: skip
    assert (c.sensor.noise_form, c.sensor.noise_mean) == ("factor", 0.0)
    with pytest.raises(ValueError, match="sensor.noise_form: the basic sensor is noise-free"):
        load_config(None, ["sensor.noise_form=factor"])
    with pytest.raises(ValueError, match="sensor.noise_form: must be one of factor, additive"):
        load_config(None, ["sensor.model=lidar", "sensor.noise_form=pink"])
    with pytest.raises(ValueError, match=r"sensor.noise_mean: must be between -10 and 10"):
        load_config(None, ["sensor.model=lidar", "sensor.noise_mean=11"])
