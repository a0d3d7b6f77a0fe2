"""The pymunk world: walls, kinematic cars, the collision log, no tunnelling, no interaction."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from physics.vehicle import VehicleParams, bicycle_step
from physics.world import CAR, WALL, Collision, World
from tracks.geometry import box_corners, box_touches_segments
from tracks.model import Goal, Start, Track

BOTTOM_WALL = 1  # row of the corridor's y = 100 wall in corridor.segments()


def thin_wall_track() -> Track:
    """The conftest corridor with a zero-thickness wall across it at x = 200 px."""
    return Track(
        name="thin_wall",
        size=(400.0, 120.0),
        start=Start((40.0, 60.0), 0.0),
        goal=Goal((360.0, 60.0), 20.0),
        walls=(
            ((0.0, 20.0), (400.0, 20.0)),
            ((0.0, 100.0), (400.0, 100.0)),
            ((200.0, 20.0), (200.0, 100.0)),
        ),
    )


def test_space_holds_static_walls_and_kinematic_boxes(corridor: Track) -> None:
    world = World(corridor, 3)
    walls = [s for s in world.space.shapes if isinstance(s, pymunk.Segment)]
    boxes = [s for s in world.space.shapes if isinstance(s, pymunk.Poly)]
    assert len(walls) == len(corridor.segments()) == len(world.segments)
    assert all(s.radius == 0 and s.body.body_type == pymunk.Body.STATIC for s in walls)
    assert all(s.collision_type == WALL for s in walls)
    assert len(boxes) == 3
    assert all(s.body.body_type == pymunk.Body.KINEMATIC and s.collision_type == CAR for s in boxes)
    bb = boxes[0].bb
    assert (bb.right - bb.left, bb.top - bb.bottom) == pytest.approx((40.0, 20.0))
    np.testing.assert_array_equal(world.segments, corridor.segments())
    assert world.tick == 0 and world.active.all() and world.collisions == ()


def test_kinematic_car_touching_a_static_wall_is_logged(corridor: Track) -> None:
    world = World(corridor, 1)
    assert not world.step(np.array([[40.0, 85.0, 0.0]]), [0])[0]  # 5 px clear
    assert world.step(np.array([[44.0, 90.0, 0.0, 0.3]]), [0])[0]  # edge on the wall
    assert world.collisions == (Collision(car=0, tick=2, segment=BOTTOM_WALL),)
    # Still touching on the next tick: reported again, logged once (the contact began once).
    assert world.step(np.array([[48.0, 91.0, 0.0]]), [0])[0]
    assert len(world.collisions) == 1
    assert not world.step(np.array([[52.0, 60.0, 0.0]]), [0])[0]
    assert world.step(np.array([[56.0, 95.0, 0.0]]), [0])[0]
    assert world.collisions[-1] == Collision(0, 5, BOTTOM_WALL)


def test_reset_clears_the_log_and_places_cars(corridor: Track) -> None:
    world = World(corridor, 4)
    world.step(np.array([[40.0, 95.0, 0.0]]), [0])
    assert world.collisions and world.tick == 1
    world.deactivate([1, 2])
    world.reset()
    assert world.collisions == () and world.tick == 0 and world.active.all()
    np.testing.assert_array_equal(world.poses, np.tile([40.0, 60.0, 0.0], (4, 1)))

    world.reset(np.array([[100.0, 60.0, 0.0, 0.0], [200.0, 60.0, 1.0, 0.0]]), 2)
    assert world.active.tolist() == [True, True, False, False]
    assert sum(isinstance(s, pymunk.Poly) for s in world.space.shapes) == 2
    with pytest.raises(ValueError, match="not active"):
        world.step(np.zeros((1, 4)), [3])
    with pytest.raises(ValueError):
        world.reset(np.zeros((5, 4)))
    assert world.active.tolist() == [True, True, False, False]  # a bad reset changes nothing
    with pytest.raises(ValueError, match="finite"):
        world.step(np.array([[np.nan, 60.0, 0.0]]), [0])


def test_a_car_starting_on_a_wall_is_logged_at_tick_zero(corridor: Track) -> None:
    world = World(corridor, 2)
    world.reset(np.array([[40.0, 60.0, 0.0], [40.0, 90.0, 0.0]]))
    assert world.collisions == (Collision(1, 0, BOTTOM_WALL),)
    assert world.step(np.array([[44.0, 60.0, 0.0], [44.0, 90.0, 0.0]]), [0, 1]).tolist() == [
        False,
        True,
    ]


def test_deactivated_cars_leave_the_space(corridor: Track) -> None:
    world = World(corridor, 3)
    world.deactivate(np.array([0, 2]))
    world.deactivate([0])  # again: ignored
    assert world.active.tolist() == [False, True, False]
    assert sum(isinstance(s, pymunk.Poly) for s in world.space.shapes) == 1
    with pytest.raises(ValueError, match="not active"):
        world.step(np.zeros((1, 3)), [2])
    # The remaining car still moves and collides after pymunk's body order changed.
    assert world.step(np.array([[60.0, 92.0, 0.0]]), [1])[0]
    assert world.collisions == (Collision(1, 1, BOTTOM_WALL),)


def test_cars_never_collide_with_each_other(corridor: Track) -> None:
    world = World(corridor, 5)
    hits = world.step(np.tile([100.0, 60.0, 0.2], (5, 1)), np.arange(5))  # all on one spot
    assert not hits.any() and world.collisions == ()


@pytest.mark.parametrize("speed", [60.0, 100.0, 150.0])
def test_no_tunnelling_through_a_thin_wall(speed: float) -> None:
    """A car moving 3 to 7.5 times its own width per tick cannot skip the wall at x = 200.

    Start and end boxes both clear the wall (checked first): only the swept path meets it.
    """
    params = VehicleParams(speed=speed)
    start = np.array([[200.0 - 20.0 - 1.0, 60.0, 0.0, 0.0]])  # front 1 px short of the wall
    end = bicycle_step(start, np.zeros(1), params)
    corners = [box_corners(*s[:3], 40.0, 20.0) for s in (start[0], end[0])]
    assert all(c[:, 0].max() < 200.0 or c[:, 0].min() > 200.0 for c in corners)

    world = World(thin_wall_track(), 1, params)
    world.reset(start)
    assert world.step(end, [0])[0]
    assert world.collisions == (Collision(0, 1, 2),)  # row 2: the thin wall

    naive = World(thin_wall_track(), 1, params, max_substep=math.inf)  # end poses only
    naive.reset(start)
    assert not naive.step(end, [0])[0]  # the test would catch a tunnelling world


def test_no_tunnelling_when_spinning_past_a_wall(corridor: Track) -> None:
    """A 90 deg turn in one tick sweeps the box's corner (22.4 px from the centre) 21 px down.

    Neither end pose reaches the wall 21 px below the centre (half extents 10 and 20 px).
    """
    world = World(corridor, 1)
    world.reset(np.array([[200.0, 79.0, 0.0]]))
    assert world.collisions == ()
    assert world.step(np.array([[200.0, 79.0, math.pi / 2]]), [0])[0]
    assert world.collisions[0].segment == BOTTOM_WALL
    assert not world.touches_wall(200.0, 79.0, math.pi / 2)


def test_touches_wall_agrees_with_plain_geometry(
    box_track: Track, rng: np.random.Generator
) -> None:
    world = World(box_track, 0)
    segments = box_track.segments()
    poses = np.column_stack(
        (rng.uniform(-10, 310, 400), rng.uniform(-10, 310, 400), rng.uniform(-np.pi, np.pi, 400))
    )
    got = [world.touches_wall(*p) for p in poses]
    expected = [box_touches_segments(box_corners(*p, 40.0, 20.0), segments).any() for p in poses]
    assert got == expected
    assert 50 < sum(got) < 350  # both outcomes well represented


def test_cars_in_one_space_do_not_interact(box_track: Track, rng: np.random.Generator) -> None:
    """N cars driven together give exactly the per-car results of each driven alone."""
    n, ticks = 8, 120
    params = VehicleParams(speed=14.0, max_steer_deg=60.0)  # fast: 1 or 2 sub-steps per tick
    start = np.column_stack(
        (np.full(n, 60.0), np.linspace(40.0, 260.0, n), rng.uniform(-0.5, 0.5, n), np.zeros(n))
    )
    steering = rng.uniform(-1.0, 1.0, (ticks, n))

    def run(cars: np.ndarray):
        world = World(box_track, len(cars), params)
        world.reset(start[cars])
        states, local = start[cars].copy(), np.arange(len(cars))
        hit_tick = np.full(len(cars), -1)
        for t in range(ticks):
            if local.size == 0:
                break
            order = rng.permutation(local)  # order within a batch must not matter either
            new = bicycle_step(states[order], steering[t, cars[order]], params)
            hits = world.step(new, order)
            states[order] = new
            hit_tick[order[hits]] = world.tick
            world.deactivate(order[hits])
            local = np.setdiff1d(local, order[hits])
        log = {(int(cars[c.car]), c.tick, c.segment) for c in world.collisions}
        return {int(cars[i]): hit_tick[i] for i in range(len(cars))}, log, states

    together_hits, together_log, together_states = run(np.arange(n))
    assert sum(t > 0 for t in together_hits.values()) >= n // 2  # collisions did happen
    for i in range(n):
        alone_hits, alone_log, alone_states = run(np.array([i]))
        assert alone_hits[i] == together_hits[i]
        assert alone_log == {entry for entry in together_log if entry[0] == i}
        np.testing.assert_array_equal(alone_states[0], together_states[i])
