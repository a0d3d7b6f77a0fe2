"""The direct Chipmunk calls of physics/ against pymunk's public API, result for result.

physics/world.py and physics/sensors.py call pymunk's cffi internals for speed; pyproject.toml
bounds pymunk to the releases tested here. These tests are the tripwire: a pymunk release
that moves those internals makes the fast paths disagree with the plain ones, and fails here
rather than training wrongly.
"""

from __future__ import annotations

import numpy as np
import pymunk
import pytest

from symnav.physics.sensors import PymunkRangefinder, SensorSpec, naive_measure
from symnav.physics.vehicle import VehicleParams, bicycle_step, front_centres
from symnav.physics.world import World
from symnav.tracks import builtin, track_file


def _drive(world: World, seed: int, ticks: int) -> tuple[list[np.ndarray], list]:
    """Random steering for every car; returns each tick's hits and the collision log."""
    rng = np.random.default_rng(seed)
    vehicle = world.vehicle
    start = world.track.start
    states = np.tile([*start.position, start.heading, 0.0], (world.n_cars, 1))
    world.reset(states)
    active = np.arange(world.n_cars)
    hits = []
    for _ in range(ticks):
        if active.size == 0:
            break
        steer = rng.uniform(-vehicle.max_steer, vehicle.max_steer, active.size)
        new = bicycle_step(states[active], steer, vehicle)
        hit = world.step(new, active)
        states[active] = new
        hits.append(hit.copy())
        world.deactivate(active[hit])
        active = active[~hit]
    return hits, list(world.collisions)


@pytest.mark.parametrize(("track", "cars"), [("map6", 20), ("map10", 9), ("map3", 1)])
def test_direct_calls_move_and_collide_exactly_as_the_public_api(track: str, cars: int):
    loaded = track_file.load(builtin.resolve(track))
    fast = _drive(World(loaded, cars, VehicleParams()), seed=3, ticks=120)
    plain = _drive(World(loaded, cars, VehicleParams(), plain_pymunk=True), seed=3, ticks=120)
    assert len(fast[0]) == len(plain[0]) > 5
    for a, b in zip(fast[0], plain[0]):
        np.testing.assert_array_equal(a, b)
    assert fast[1] == plain[1] and len(fast[1]) > 0


def test_direct_segment_queries_read_as_the_public_api():
    track = track_file.load(builtin.resolve("map6"))
    world = World(track, 1, VehicleParams())
    spec = SensorSpec.from_model("basic", track.lane_width, beams=25)
    rng = np.random.default_rng(0)
    states = np.column_stack(
        [rng.uniform(60, 1100, 50), rng.uniform(60, 700, 50), rng.uniform(-3, 3, 50), np.zeros(50)]
    )
    origins = front_centres(states, VehicleParams())
    fast = PymunkRangefinder(world, spec).measure(origins, states[:, 2])
    np.testing.assert_array_equal(fast, naive_measure(world.space, origins, states[:, 2], spec))


def test_pymunk_is_a_tested_release():
    major, minor = (int(part) for part in pymunk.version.split(".")[:2])
    assert (major, minor) == (7, 4), f"pymunk {pymunk.version}: test it, then widen the bound"
