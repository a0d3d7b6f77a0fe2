"""The goal bearing as a network input: the mirrored world gives the negated steering."""

from __future__ import annotations

import math

import numpy as np
import pytest

from symnav.agents.episode import EpisodeParams, Setup, Simulation
from symnav.agents.network import NetworkSpec, forward, mirror_inputs
from symnav.physics.sensors import SensorSpec
from symnav.physics.vehicle import VehicleParams, front_centres, steering_from_outputs
from symnav.tracks import track_file
from symnav.tracks.model import mirrored


def _setup(track, beams: int = 7, bearing: bool = True) -> Setup:
    sensor = SensorSpec.from_model("basic", track.lane_width, beams=beams, goal_bearing=bearing)
    network = NetworkSpec((sensor.inputs, 8, 2), "symmetric", odd_inputs=int(bearing))
    return Setup(track, VehicleParams(), sensor, network, EpisodeParams())


def _inputs(simulation: Simulation, states: np.ndarray) -> np.ndarray:
    vehicle = simulation.setup.vehicle
    ranges = simulation.rangefinder.measure(front_centres(states, vehicle), states[:, 2])
    return simulation.network_inputs(states, ranges)


def test_the_mirrored_world_gives_the_mirrored_inputs_and_the_negated_steering(rng):
    track = track_file.load("map6")
    world, mirror = Simulation(_setup(track), 8), Simulation(_setup(mirrored(track)), 8)
    spec = world.setup.network
    # Poses along the start's lane, where the car is clear of every wall.
    x0, y0 = track.start.position
    heading = math.radians(track.start.heading_deg)
    states = np.array(
        [[x0 + d * math.cos(heading), y0 + d * math.sin(heading), heading + t, 0.0]
         for d, t in zip(np.linspace(0.0, 30.0, 8), np.linspace(-0.4, 0.4, 8))]
    )  # fmt: skip
    flipped = states.copy()
    flipped[:, 0] = track.size[0] - states[:, 0]
    flipped[:, 2] = math.pi - states[:, 2]
    seen, seen_mirrored = _inputs(world, states), _inputs(mirror, flipped)
    assert np.all(np.abs(seen[:, -1]) > 0.0)  # the bearing is not trivially 0
    # The mirror world's readings are the reversed readings, its bearing the negated one
    # (to the ray caster's and the grid's rounding).
    np.testing.assert_allclose(seen_mirrored, mirror_inputs(spec, seen), atol=1e-6)
    genes = rng.uniform(-1.0, 1.0, (8, spec.n_genes))
    weights = spec.expand(genes)
    outputs = forward(weights, seen, odd_inputs=1)
    steer = steering_from_outputs(outputs, world.setup.vehicle.max_steer)
    exact = forward(weights, mirror_inputs(spec, seen), odd_inputs=1)
    assert np.array_equal(exact, -outputs)  # exactly, to the bit
    again = steering_from_outputs(forward(weights, seen_mirrored, odd_inputs=1), math.radians(40))
    np.testing.assert_allclose(again, -steer, atol=1e-6)


def test_without_the_bearing_the_inputs_are_the_scaled_ranges(rng):
    track = track_file.load("map1")
    simulation = Simulation(_setup(track, bearing=False), 4)
    states = np.tile([*track.start.position, math.radians(track.start.heading_deg), 0.0], (4, 1))
    inputs = _inputs(simulation, states)
    assert inputs.shape == (4, 7)
    assert np.all((inputs >= 0.0) & (inputs <= 1.0))


def test_a_sensor_and_network_that_disagree_are_refused():
    track = track_file.load("map1")
    sensor = SensorSpec.from_model("basic", track.lane_width, beams=7, goal_bearing=True)
    with pytest.raises(ValueError, match="the sensor gives 8 inputs"):
        Setup(track, VehicleParams(), sensor, NetworkSpec((7, 8, 2)), EpisodeParams())
    with pytest.raises(ValueError, match=r"\(1 odd\), the network takes 8 \(0 odd\)"):
        Setup(track, VehicleParams(), sensor, NetworkSpec((8, 8, 2)), EpisodeParams())


def test_episodes_with_the_bearing_run_and_repeat(rng):
    track = track_file.load("map10")
    setup = _setup(track)
    genes = rng.uniform(-1.0, 1.0, (6, setup.network.n_genes))
    seeds = [np.random.SeedSequence(3, spawn_key=(i,)) for i in range(6)]
    first = Simulation(setup, 6).run(genes, seeds)
    second = Simulation(setup, 6).run(genes, seeds)
    assert np.array_equal(first.fitness, second.fitness)
    assert np.all(first.ticks >= 1)
