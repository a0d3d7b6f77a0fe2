"""The pymunk world: walls, kinematic cars, the collision log, no tunnelling, no interaction,
cars sharded over several spaces."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest
from pymunk._chipmunk_cffi import lib

from symnav.physics.vehicle import VehicleParams, bicycle_step
from symnav.physics.world import CAR, WALL, Collision, World
from symnav.tracks.geometry import box_corners, box_overlaps_rects, box_touches_segments
from symnav.tracks.model import Goal, Obstacle, Start, Track

TOP_WALL = 0  # row of the corridor's y = 20 wall in corridor.segments()
BOTTOM_WALL = 1  # row of the corridor's y = 100 wall in corridor.segments()


def boxes_per_space(world: World) -> list[int]:
    return [sum(isinstance(s, pymunk.Poly) for s in space.shapes) for space in world.spaces]


def body_poses(world: World) -> list[list[tuple[float, float, float]]]:
    """Per space, the sorted poses (x, y, angle) pymunk holds for the car bodies in it."""
    return [
        sorted((*s.body.position, s.body.angle) for s in space.shapes if isinstance(s, pymunk.Poly))
        for space in world.spaces
    ]


def assert_bodies_in_place(world: World) -> None:
    """Each space holds its own active cars (car i in space i // k) at their poses, and its
    walls' static body where it was made."""
    expected: list[list[tuple[float, float, float]]] = [[] for _ in world.spaces]
    for i in np.flatnonzero(world.active):
        expected[i // world.shard_size].append(tuple(world.poses[i].tolist()))
    assert body_poses(world) == [sorted(poses) for poses in expected]
    for space in world.spaces:
        assert (*space.static_body.position, space.static_body.angle) == (0.0, 0.0, 0.0)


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


def big_obstacle_track() -> Track:
    """An open 300 x 300 px room with a 100 x 100 px obstacle in the middle."""
    return Track(
        name="big_obstacle",
        size=(300.0, 300.0),
        start=Start((40.0, 150.0), 0.0),
        goal=Goal((260.0, 150.0), 20.0),
        walls=(),
        obstacles=(Obstacle(100.0, 100.0, 100.0, 100.0),),
    )


def test_touches_wall_inside_an_obstacle() -> None:
    world = World(big_obstacle_track(), 0)
    assert world.touches_wall(150.0, 150.0, 0.3)  # wholly inside: no edge touched
    assert world.touches_wall(150.0, 100.0, 0.0)  # across an edge
    assert not world.touches_wall(50.0, 150.0, 0.0)


def test_touches_wall_outside_the_world(box_track: Track) -> None:
    world = World(box_track, 0)
    assert world.touches_wall(-500.0, -500.0, 0.0)
    assert world.touches_wall(150.0, 340.0, 1.0)  # wholly below the world
    assert world.touches_wall(320.0, 150.0, 0.0)  # wholly right of it
    assert not world.touches_wall(50.0, 50.0, 0.0)


def test_touches_wall_agrees_with_segments_obstacles_and_world(rng: np.random.Generator) -> None:
    """A box that touches no segment lies wholly inside or wholly outside the obstacle and
    the world, so its centre decides. A quarter of the poses are drawn near the obstacle, so
    every case is well represented."""
    track = big_obstacle_track()
    world = World(track, 0)
    segments = track.segments()
    n = 800
    low = np.r_[np.full(600, -60.0), np.full(200, 90.0)]
    high = np.r_[np.full(600, 360.0), np.full(200, 210.0)]
    poses = np.column_stack(
        (rng.uniform(low, high), rng.uniform(low, high), rng.uniform(-np.pi, np.pi, n))
    )
    touching = np.array(
        [box_touches_segments(box_corners(*p, 40.0, 20.0), segments).any() for p in poses]
    )
    x, y = poses[:, 0], poses[:, 1]
    in_obstacle = (x > 100) & (x < 200) & (y > 100) & (y < 200)
    outside = (x < 0) | (x > 300) | (y < 0) | (y > 300)
    got = np.array([world.touches_wall(*p) for p in poses])
    assert np.array_equal(got, touching | in_obstacle | outside)
    for case in (touching, in_obstacle & ~touching, outside & ~touching, ~got):
        assert case.sum() > 30


def test_box_overlaps_rects() -> None:
    rects = np.array([[100.0, 100.0, 200.0, 200.0]])
    box = box_corners(150.0, 150.0, 0.3, 40.0, 20.0)
    assert box_overlaps_rects(box, rects).tolist() == [True]  # inside
    assert box_overlaps_rects(box_corners(150.0, 150.0, 0.0, 300.0, 300.0), rects)[0]  # holds
    assert box_overlaps_rects(box_corners(100.0, 150.0, 0.0, 40.0, 20.0), rects)[0]  # crosses
    assert not box_overlaps_rects(box_corners(80.0, 150.0, 0.0, 40.0, 20.0), rects)[0]  # edge
    assert not box_overlaps_rects(box_corners(50.0, 150.0, 0.0, 40.0, 20.0), rects)[0]
    # Diagonal beside a corner: the bounding boxes overlap, a box axis separates them.
    assert not box_overlaps_rects(box_corners(88.0, 88.0, -math.pi / 4, 60.0, 10.0), rects)[0]
    assert box_overlaps_rects(box, np.zeros((0, 4))).shape == (0,)


@pytest.mark.parametrize("shard_size", [1, 3, None])
def test_cars_do_not_interact_in_one_space_or_across_shards(
    box_track: Track, rng: np.random.Generator, shard_size: int | None
) -> None:
    """N cars driven together give exactly the per-car results of each driven alone, whether
    they share a space or not: shards of 1 and 3 cars, and the default (8: two shards)."""
    n, ticks = 10, 120
    params = VehicleParams(speed=14.0, max_steer_deg=60.0)  # fast: 1 or 2 sub-steps per tick
    start = np.column_stack(
        (np.full(n, 60.0), np.linspace(40.0, 260.0, n), rng.uniform(-0.5, 0.5, n), np.zeros(n))
    )
    steering = rng.uniform(-1.0, 1.0, (ticks, n))

    def run(cars: np.ndarray, shard_size: int | None = None):
        world = World(box_track, len(cars), params, shard_size=shard_size)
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

    together_hits, together_log, together_states = run(np.arange(n), shard_size)
    assert sum(t > 0 for t in together_hits.values()) >= n // 2  # collisions did happen
    for i in range(n):
        alone_hits, alone_log, alone_states = run(np.array([i]))
        assert alone_hits[i] == together_hits[i]
        assert alone_log == {entry for entry in together_log if entry[0] == i}
        np.testing.assert_array_equal(alone_states[0], together_states[i])


def test_shards_hold_every_wall_and_their_own_cars(corridor: Track) -> None:
    world = World(corridor, 5, shard_size=2)
    assert world.shard_size == 2 and len(world.spaces) == 3 and world.space is world.spaces[0]
    rows = sorted(map(tuple, corridor.segments().tolist()))
    for space in world.spaces:
        walls = [s for s in space.shapes if isinstance(s, pymunk.Segment)]
        assert sorted((*w.a, *w.b) for w in walls) == rows
        assert all(w.body.body_type == pymunk.Body.STATIC for w in walls)
    assert boxes_per_space(world) == [2, 2, 1]
    world.reset(np.column_stack((40.0 + 50.0 * np.arange(5), np.full(5, 60.0), np.zeros(5))))
    assert_bodies_in_place(world)
    assert [p[0] for shard in body_poses(world) for p in shard] == [40.0, 90.0, 140.0, 190.0, 240.0]

    assert len(World(corridor, 0).spaces) == 1  # a space (for `space` and queries) even then
    assert len(World(corridor, 16, shard_size=8).spaces) == 2
    assert len(World(corridor, 17, shard_size=8).spaces) == 3
    with pytest.raises(ValueError, match="shard_size"):
        World(corridor, 3, shard_size=0)


def test_collision_log_across_shards(corridor: Track) -> None:
    """Contacts are logged once per contact start in every shard, with the right car and
    tick; within one tick shard by shard (in pymunk's order within a shard)."""
    world = World(corridor, 6, shard_size=2)

    def logged_since(start: int) -> list[Collision]:
        log = world.collisions
        keys = [(c.tick, c.car // world.shard_size) for c in log]
        assert keys == sorted(keys)
        return sorted(log[start:])

    y = np.array([60.0, 92.0, 60.0, 60.0, 92.0, 28.0])  # cars 1, 4 and 5 start on a wall
    world.reset(np.column_stack((np.full(6, 100.0), y, np.zeros(6))))
    assert logged_since(0) == [
        Collision(1, 0, BOTTOM_WALL),
        Collision(4, 0, BOTTOM_WALL),
        Collision(5, 0, TOP_WALL),
    ]
    y = np.array([92.0, 92.0, 60.0, 28.0, 92.0, 28.0])  # cars 0 and 3 reach a wall too
    hits = world.step(np.column_stack((np.full(6, 104.0), y, np.zeros(6))), np.arange(6))
    assert hits.tolist() == [True, True, False, True, True, True]
    assert logged_since(3) == [Collision(0, 1, BOTTOM_WALL), Collision(3, 1, TOP_WALL)]

    world.deactivate([0, 1])  # shard 0 empties
    world.deactivate([4])  # shard 2 keeps car 5
    assert world.active.tolist() == [False, False, True, True, False, True]
    assert boxes_per_space(world) == [0, 2, 1]
    cars = np.array([5, 3, 2])  # any order
    hits = world.step(np.array([[108.0, 60.0, 0.0], [108.0, 60.0, 0.0], [108.0, 93.0, 0.0]]), cars)
    assert hits.tolist() == [False, False, True]
    assert logged_since(5) == [Collision(2, 2, BOTTOM_WALL)]
    hits = world.step(np.array([[112.0, 27.0, 0.0], [112.0, 27.0, 0.0]]), [5, 3])
    assert hits.tolist() == [True, True]  # back on the wall: a new contact, logged again
    assert logged_since(6) == [Collision(3, 3, TOP_WALL), Collision(5, 3, TOP_WALL)]
    assert_bodies_in_place(world)


def test_reset_and_deactivate_across_shards(corridor: Track) -> None:
    world = World(corridor, 5, shard_size=2)
    world.deactivate([0, 1, 4])  # shards 0 and 2 empty
    assert boxes_per_space(world) == [0, 2, 0]
    assert world.active.tolist() == [False, False, True, True, False]
    assert world.step(np.array([[60.0, 60.0, 0.0], [60.0, 92.0, 0.0]]), [2, 3]).tolist() == [
        False,
        True,
    ]
    assert world.collisions == (Collision(3, 1, BOTTOM_WALL),)
    assert_bodies_in_place(world)
    with pytest.raises(ValueError, match="not active"):
        world.step(np.zeros((1, 3)), [4])

    world.reset(n=3)  # cars 0..2: shard 0 full again, shard 1 half, shard 2 empty
    assert boxes_per_space(world) == [2, 1, 0]
    assert world.active.tolist() == [True, True, True, False, False]
    assert world.collisions == () and world.tick == 0
    assert world.step(np.array([[44.0, 60.0, 0.0], [44.0, 91.0, 0.0]]), [0, 2]).tolist() == [
        False,
        True,
    ]
    assert world.collisions == (Collision(2, 1, BOTTOM_WALL),)
    assert_bodies_in_place(world)

    states = np.column_stack((np.full(5, 40.0), [60.0, 60.0, 60.0, 60.0, 91.0], np.zeros(5)))
    world.reset(states)  # every shard again; car 4 (alone in shard 2) starts on the wall
    assert boxes_per_space(world) == [2, 2, 1]
    assert world.collisions == (Collision(4, 0, BOTTOM_WALL),)
    world.deactivate(np.arange(5))
    assert boxes_per_space(world) == [0, 0, 0]
    assert world.step(np.zeros((0, 3)), []).shape == (0,)  # nothing to step
    world.reset()
    assert boxes_per_space(world) == [2, 2, 1] and world.collisions == ()
    assert not world.step(world.poses + [4.0, 0.0, 0.0], np.arange(5)).any()
    assert_bodies_in_place(world)
    world.reset(n=1)  # shards 1 and 2 empty again
    assert boxes_per_space(world) == [1, 0, 0]
    assert world.step(np.array([[50.0, 93.0, 0.0]]), [0])[0]
    assert world.collisions == (Collision(0, 1, BOTTOM_WALL),)
    assert_bodies_in_place(world)


def test_only_shards_with_active_cars_are_stepped(corridor: Track) -> None:
    world = World(corridor, 5, shard_size=2)

    def steps() -> list[int]:
        return [lib.cpSpaceGetTimestamp(space._space) for space in world.spaces]

    assert steps() == [1, 1, 1]  # reset steps once
    world.deactivate([2, 3])
    before = steps()
    world.step(np.array([[44.0, 60.0, 0.0]]), [4])  # shard 0 steps too: its cars stand still
    assert np.subtract(steps(), before).tolist() == [1, 0, 1]
    before = steps()
    world.step(np.array([[100.0, 60.0, 0.0]]), [0])  # 60 px: 6 sub-steps, for every live shard
    assert np.subtract(steps(), before).tolist() == [6, 0, 6]
    world.deactivate([0, 1, 4])
    before = steps()
    world.step(np.zeros((0, 3)), [])
    assert steps() == before
    world.reset(n=3)
    assert np.subtract(steps(), before).tolist() == [1, 1, 0]


def test_a_move_too_long_for_its_collision_checks_is_refused_not_skipped(corridor: Track) -> None:
    """A move of more than MAX_TRAVEL_SUBSTEPS checks would pass through walls: refused."""
    from symnav.physics.world import MAX_TRAVEL_SUBSTEPS

    world = World(corridor, 1)
    far = world.max_substep * (MAX_TRAVEL_SUBSTEPS + 1)
    start = world.step(np.array([[40.0, 60.0, 0.0]]), [0])
    assert not start[0]
    tick, poses = world.tick, world.poses
    with pytest.raises(ValueError, match=r"^a car would move .* px in one tick, more than 1000"):
        world.step(np.array([[40.0 + far, 60.0, 0.0]]), [0])
    assert world.tick == tick  # a refused move is no tick: the world is as it was
    np.testing.assert_array_equal(world.poses, poses)
    world.step(np.array([[41.0, 60.0, 0.0]]), [0])
    assert world.tick == tick + 1


@pytest.mark.parametrize("column", [0, 1, 2])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_a_non_finite_state_is_refused_and_leaves_the_world_as_it_was(
    corridor: Track, column: int, value: float
) -> None:
    world = World(corridor, 2)
    world.step(np.array([[40.0, 60.0, 0.0], [41.0, 60.0, 0.0]]), [0, 1])
    poses, tick, log = world.poses, world.tick, world.collisions
    bad = np.array([[42.0, 60.0, 0.0, 0.0], [43.0, 60.0, 0.0, 0.0]])
    bad[1, column] = value
    for checked in (True, False):
        with pytest.raises(ValueError, match=r"^new_states must be finite$"):
            world.step(bad, [0, 1], checked=checked)
    np.testing.assert_array_equal(world.poses, poses)
    assert (world.tick, world.collisions) == (tick, log)
    bad[1, 3] = value  # the steering column is ignored
    bad[1, column] = 43.0 if column == 0 else 60.0 if column == 1 else 0.0
    assert world.step(bad, [0, 1]).tolist() == [False, False]


def test_activate_puts_a_finished_car_back_and_refuses_an_active_one(corridor):
    world = World(corridor, 2)
    start = np.array([[40.0, 60.0, 0.0], [40.0, 60.0, 0.0]])
    world.reset(start)
    world.deactivate(np.array([0]))
    assert world.active.tolist() == [False, True]
    world.activate(np.array([0]), start[:1])
    assert world.active.tolist() == [True, True]
    hit = world.step(np.array([[40.0, 30.0, 0.0], [60.0, 60.0, 0.0]]), np.array([0, 1]))
    assert hit.tolist() == [True, False]  # the car put back collides as any other
    with pytest.raises(ValueError, match=r"cars \[1\] are already active"):
        world.activate(np.array([1]), start[:1])
    with pytest.raises(ValueError, match="a car is listed twice"):
        world.activate(np.array([0, 0]), start)
