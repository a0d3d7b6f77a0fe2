"""Simulation.tick: the one home of a tick's rules, which Simulation.run only loops over."""

from __future__ import annotations

import numpy as np
import pytest

from symnav.agents.episode import EpisodeParams, Setup, Simulation
from symnav.agents.network import NetworkSpec
from symnav.physics.sensors import SensorSpec
from symnav.physics.vehicle import VehicleParams
from symnav.tracks import builtin, track_file

FIELDS = ("fitness", "progress", "ticks", "collided", "success")


def _setup(sensor: str = "lidar", beams: int = 9, **episode) -> Setup:
    track = track_file.load(builtin.resolve("map6"))
    return Setup(
        track=track,
        vehicle=VehicleParams(),
        sensor=SensorSpec.from_model(sensor, track.lane_width, beams=beams),
        network=NetworkSpec((beams, 4, 2), "symmetric"),
        episode=EpisodeParams(**episode),
    )


def _population(setup: Setup, n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (n, setup.network.n_genes))


def test_ticking_by_hand_gives_the_outcome_of_run_exactly():
    setup = _setup(max_ticks=400)
    genes = _population(setup, 12)
    seeds = np.random.SeedSequence(5).spawn(12)
    expected = Simulation(setup, 12).run(genes, seeds)

    sim = Simulation(setup, 12)
    episode = sim.begin(genes, seeds)
    ticks = 0
    while not episode.done:
        step = sim.tick(episode)
        ticks += 1
        assert step.cars.shape == step.steering.shape == step.progress.shape
        assert step.states.shape == (len(step.cars), 4)
    outcome = episode.outcome()
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(outcome, name), getattr(expected, name))
    assert ticks == int(expected.ticks.max())


def test_sense_then_tick_uses_those_readings_and_draws_no_more_noise():
    setup = _setup(max_ticks=300)
    genes = _population(setup, 3, seed=1)
    seeds = np.random.SeedSequence(2).spawn(3)
    expected = Simulation(setup, 3).run(genes, seeds)
    sim = Simulation(setup, 3)
    episode = sim.begin(genes, seeds)
    while not episode.done:
        readings = sim.sense(episode)
        step = sim.tick(episode, ranges=readings)
        assert step.ranges is readings
    np.testing.assert_array_equal(episode.outcome().fitness, expected.fitness)


def test_given_steering_replaces_the_network_and_is_clipped():
    setup = _setup(sensor="basic")
    sim = Simulation(setup, 2)
    episode = sim.begin(_population(setup, 2), np.random.SeedSequence(0).spawn(2))
    step = sim.tick(episode, steering=np.array([10.0, -0.1]))
    limit = setup.vehicle.max_steer
    np.testing.assert_array_equal(step.steering, [limit, -0.1])
    np.testing.assert_array_equal(step.states[:, 3], [limit, -0.1])


def test_the_tick_cap_ends_every_car_and_a_finished_episode_refuses_a_tick():
    setup = _setup(sensor="basic", max_ticks=3)
    sim = Simulation(setup, 4)
    episode = sim.begin(np.zeros((4, setup.network.n_genes)), np.random.SeedSequence(0).spawn(4))
    assert not sim.tick(episode).capped.any()
    sim.tick(episode)
    last = sim.tick(episode)
    assert last.capped.all() and last.ended.all() and episode.done
    np.testing.assert_array_equal(episode.ticks, [3, 3, 3, 3])
    with pytest.raises(ValueError, match="the episode has ended"):
        sim.tick(episode)


def test_begin_checks_capacity_and_seeds():
    setup = _setup(sensor="basic")
    sim = Simulation(setup, 2)
    genes = _population(setup, 3)
    with pytest.raises(ValueError, match="exceeds the world's capacity 2"):
        sim.begin(genes, np.random.SeedSequence(0).spawn(3))
    with pytest.raises(ValueError, match=r"2 chromosomes \(rows of genes\) need 2 noise seeds"):
        sim.begin(genes[:2], np.random.SeedSequence(0).spawn(1))
