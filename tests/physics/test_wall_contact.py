"""WallContacts, the compiled wall test, against World's pymunk spaces: the same hits and the
same touching counts after every step, exactly (booleans and counts; no tolerance)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from symnav.physics.vehicle import VehicleParams, bicycle_step
from symnav.physics.wall_contact import WallContacts
from symnav.physics.world import World
from symnav.tracks import track_file
from symnav.tracks.generate import generate
from symnav.tracks.model import Track

MAPS = [f"map{i}" for i in range(1, 11)]


def _pair(track: Track, n: int, vehicle: VehicleParams) -> tuple[World, WallContacts]:
    world = World(track, n, vehicle)
    start = track.start
    walls = WallContacts(
        world.segments, n, vehicle, (*start.position, start.heading), world.max_substep
    )
    return world, walls


def _assert_same(world: World, walls: WallContacts, a: np.ndarray, b: np.ndarray, at: str):
    assert np.array_equal(a, b), f"hits differ at {at}: cars {np.flatnonzero(a != b)}"
    assert np.array_equal(world._touching, walls.touching), f"touching differs at {at}"


def _drive(track: Track, n: int, ticks: int, seed: int, speed: float = 4.0) -> int:
    """Random steering for `n` cars; hit cars drive on (into and through walls), some leave
    and some come back at the start: World and WallContacts see every call alike."""
    vehicle = VehicleParams(speed=speed)
    world, walls = _pair(track, n, vehicle)
    rng = np.random.default_rng(seed)
    start = np.array([*track.start.position, track.start.heading, 0.0])
    states = np.tile(start, (n, 1))
    world.reset(states, n)
    walls.reset(states, n)
    assert np.array_equal(world._touching, walls.touching)
    active, hits = np.arange(n), 0
    for t in range(ticks):
        steer = rng.uniform(-vehicle.max_steer, vehicle.max_steer, active.size)
        new = bicycle_step(states[active], steer, vehicle)
        a, b = world.step(new, active, checked=False), walls.step(new, active)
        _assert_same(world, walls, a, b, f"tick {t}")
        hits += int(a.sum())
        states[active] = new
        if t % 7 == 6:
            gone = active[rng.random(active.size) < 0.15]
            world.deactivate(gone)
            walls.deactivate(gone)
            active = np.setdiff1d(active, gone)
        if t % 11 == 10:
            back = np.setdiff1d(np.arange(n), active)[:3]
            states[back] = start
            world.activate(back, states[back])
            walls.activate(back, states[back])
            active = np.union1d(active, back)
        if active.size == 0:
            break
    return hits


@pytest.mark.parametrize("name", MAPS)
def test_random_drives_on_the_built_in_tracks_hit_as_pymunk_does(name: str) -> None:
    assert _drive(track_file.load(name), n=24, ticks=160, seed=3) > 100


@pytest.mark.parametrize("seed", [1, 4, 9])
def test_random_drives_on_generated_tracks_hit_as_pymunk_does(seed: int) -> None:
    assert _drive(generate(seed), n=24, ticks=160, seed=seed) > 100


@pytest.mark.parametrize("speed", [0.7, 12.0, 35.0])
def test_fast_and_slow_cars_with_several_sub_steps_hit_as_pymunk_does(speed: float) -> None:
    assert _drive(track_file.load("map6"), n=16, ticks=120, seed=5, speed=speed) >= 0


@pytest.mark.parametrize("name", ["map1", "map6", "map10"])
@pytest.mark.parametrize("eps", [0.0, 1e-12, 1e-9, 1e-6])
def test_boxes_grazing_walls_hit_as_pymunk_does(name: str, eps: float) -> None:
    """Boxes placed with a side or an end on a wall (to within eps px), nudged along it,
    turned by tiny angles: the cases where only Chipmunk's own operations decide."""
    track, vehicle, n = track_file.load(name), VehicleParams(), 48
    world, walls = _pair(track, n, vehicle)
    rng = np.random.default_rng(17)
    seg = world.segments
    s = rng.integers(0, len(seg), n)
    d = seg[s, 2:] - seg[s, :2]
    u = d / np.hypot(d[:, 0], d[:, 1])[:, None]
    side = rng.choice([-1.0, 1.0], n)[:, None] * np.stack([-u[:, 1], u[:, 0]], axis=1)
    along = rng.random(n) < 0.5  # a long side on the wall, else an end
    half = np.where(along, vehicle.width / 2.0, vehicle.length / 2.0)
    gap = half + rng.choice([-1.0, 0.0, 1.0], n) * eps
    centre = seg[s, :2] + rng.random(n)[:, None] * d + side * gap[:, None]
    heading = np.arctan2(u[:, 1], u[:, 0]) + np.where(along, 0.0, math.pi / 2.0)
    heading += rng.choice([0.0, 1e-12, -1e-12, 1e-4], n)
    states = np.column_stack([centre, heading, np.zeros(n)])
    world.reset(states, n)
    walls.reset(states, n)
    assert np.array_equal(world._touching, walls.touching)
    cars = np.arange(n)
    for t in range(40):
        scale = rng.choice([1e-9, 1e-3, 1.0, 3.0], (n, 1))
        new = states.copy()
        new[:, :2] += rng.normal(0.0, 1.0, (n, 1)) * u * scale
        new[:, 2] += rng.choice([0.0, 1e-10, 1e-4, 0.05], n) * rng.choice([-1.0, 1.0], n)
        a, b = world.step(new, cars, checked=False), walls.step(new, cars)
        _assert_same(world, walls, a, b, f"step {t}")
        states = new


def test_a_car_starting_on_a_wall_is_reported_as_world_reports_it(corridor: Track) -> None:
    world, walls = _pair(corridor, 2, VehicleParams())
    states = np.array([[60.0, 28.0, 0.0, 0.0], [60.0, 60.0, 0.0, 0.0]])  # car 0 on a wall
    world.reset(states, 2)
    walls.reset(states, 2)
    np.testing.assert_array_equal(walls.touching, [1, 0])
    away = states.copy()
    away[0, 1] = 60.0  # off the wall in the first tick: no new contact, none left
    for target in (states, away, states):
        _assert_same(world, walls, world.step(target, [0, 1]), walls.step(target, [0, 1]), "")


def test_refused_moves_raise_worlds_errors_and_change_nothing(corridor: Track) -> None:
    world, walls = _pair(corridor, 1, VehicleParams())
    state = np.array([[60.0, 60.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="new_states must be finite"):
        walls.step(np.array([[np.nan, 60.0, 0.0, 0.0]]), [0])
    far = np.array([[60.0 + 20_000.0, 60.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="more than 1000 collision checks") as refused:
        walls.step(far, [0])
    with pytest.raises(ValueError) as reference:
        world.step(far, [0])
    assert str(refused.value) == str(reference.value)
    assert walls.tick == 0
    _assert_same(world, walls, world.step(state, [0]), walls.step(state, [0]), "after")
