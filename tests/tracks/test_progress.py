"""Geodesic progress: a distance field around walls, 0 at the start, total at the goal."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from symnav.tracks import builtin, track_file
from symnav.tracks.model import CarFootprint, Goal, Obstacle, Start, Track
from symnav.tracks.progress import (
    ProgressField,
    blocked_cells,
    is_reachable,
    progress_field,
    straight_progress,
)


@pytest.fixture
def thin_wall() -> Track:
    """A 400 x 200 px room split by a thin wall from the left border to x = 300."""
    return Track(
        name="thin-wall",
        size=(400.0, 200.0),
        start=Start((60.0, 50.0), 0.0),
        goal=Goal((60.0, 150.0), 20.0),
        walls=(((0.0, 100.0), (300.0, 100.0)),),
    )


def test_corridor_total_and_ends(corridor):
    field = ProgressField.build(corridor)
    # Start at x = 40, goal circle edge at x = 360 - 20: 300 px, up to the grid's resolution.
    assert field.total == pytest.approx(300.0, abs=field.cell)
    assert field.progress(*corridor.start.position) == 0.0
    assert field.progress(*corridor.goal.position) == field.total
    assert field.distance_to_goal(*corridor.goal.position) == 0.0
    assert field.progress(345.0, 60.0) == field.total  # inside the goal circle, off its centre


def test_monotone_along_map1():
    track = track_file.load("map1")
    field = progress_field(track)
    sx, sy = track.start.position
    xs = np.linspace(sx, track.goal.position[0], 400)
    p = field.progress(xs, np.full_like(xs, sy))
    assert p[0] == 0.0 and p[-1] == field.total
    assert np.all(np.diff(p) >= -1e-9)
    # Along a straight lane progress grows like the distance driven.
    assert p[200] == pytest.approx(xs[200] - sx, abs=field.cell)


def test_monotone_off_centre_too():
    track = track_file.load("map1")
    field = progress_field(track)
    xs = np.linspace(80.0, 900.0, 300)
    for y in (track.start.position[1] - 25, track.start.position[1] + 25):
        assert np.all(np.diff(field.progress(xs, np.full_like(xs, y))) >= -1e-9)


def test_never_crosses_a_thin_wall(thin_wall):
    field = ProgressField.build(thin_wall)
    above, below = (150.0, 85.0), (150.0, 115.0)
    d_above = float(field.distance_to_goal(*above))
    d_below = float(field.distance_to_goal(*below))
    # 30 px apart in a straight line, but the way round the wall's end at x = 300 is far longer.
    assert d_above - d_below > 250.0
    assert field.total > 4 * math.dist(thin_wall.start.position, thin_wall.goal.position)


def test_u_turn_of_map5_goes_round():
    track = track_file.load("map5")
    field = progress_field(track)
    assert math.dist(track.start.position, track.goal.position) < 200
    assert field.total > 1500  # twice the lane's length
    assert straight_progress(track, *track.goal.position) < 200


def test_open_room_distance_is_close_to_euclidean(box_track, rng):
    field = ProgressField.build(box_track)
    x = rng.uniform(20, 280, 200)
    y = rng.uniform(20, 280, 200)
    away = (np.abs(x - 150) > 45) | (np.abs(y - 150) > 45)  # keep clear of the obstacle
    x, y = x[away], y[away]
    euclid = np.maximum(np.hypot(x - 250, y - 150) - 20, 0)
    d = field.distance_to_goal(x, y)
    # 8-connected steps overestimate straight lines by at most 8 %; one cell for the grid.
    assert np.all(d >= euclid - field.cell)
    assert np.all(d <= 1.09 * euclid + 2 * field.cell)


def test_vectorised_shapes(corridor):
    field = ProgressField.build(corridor)
    x = np.linspace(40, 360, 12).reshape(3, 4)
    y = np.full((3, 4), 60.0)
    assert field.progress(x, y).shape == (3, 4)
    assert field.distance_to_goal(x, 60.0).shape == (3, 4)
    assert field.progress(100.0, 60.0).shape == ()
    assert field.progress([100.0, 200.0], [60.0, 60.0]).shape == (2,)


def test_positions_in_walls_and_outside_are_finite(corridor, rng):
    field = ProgressField.build(corridor)
    on_walls = np.array([[100.0, 20.0], [250.0, 100.0], [0.0, 0.0], [400.0, 120.0]])
    assert np.all(np.isfinite(field.distance_to_goal(on_walls[:, 0], on_walls[:, 1])))
    x = np.concatenate((rng.uniform(-50, 450, 1000), [1e300, -1e300, 1e12]))
    y = np.concatenate((rng.uniform(-50, 170, 1000), [60.0, 1e300, -1e12]))
    d = field.distance_to_goal(x, y)
    p = field.progress(x, y)
    assert np.all(np.isfinite(d)) and np.all(np.isfinite(p))
    assert np.all((p >= 0) & (p <= field.total))


def test_unknown_positions_give_nan(corridor):
    field = ProgressField.build(corridor)
    p = field.progress(np.array([np.nan, 100.0, np.inf, 100.0]), np.array([60.0, np.nan, 60, 60]))
    assert np.isnan(p[:3]).all() and np.isfinite(p[3])


def test_touching_a_wall_takes_the_value_beside_it(corridor):
    field = ProgressField.build(corridor)
    on_wall = float(field.progress(200.0, 20.0))
    inside = float(field.progress(200.0, 28.0))
    assert on_wall == pytest.approx(inside, abs=2 * field.cell)


def test_straight_progress(corridor):
    sx, sy = corridor.start.position
    assert straight_progress(corridor, sx + 30, sy + 40) == pytest.approx(50.0)
    assert straight_progress(corridor, np.array([sx, sx]), np.array([sy, sy])).tolist() == [0, 0]


def test_cache_per_track_and_cell(corridor):
    assert progress_field(corridor) is progress_field(corridor)
    assert progress_field(corridor) is progress_field(corridor, 5.0)
    assert progress_field(corridor) is progress_field(corridor, cell=5)
    assert progress_field(corridor) is progress_field(replace(corridor, source="elsewhere.yaml"))
    assert progress_field(corridor, 10.0) is not progress_field(corridor)
    assert progress_field(corridor, 10.0).cell == 10.0


def test_coarser_grid_agrees(corridor):
    fine = ProgressField.build(corridor, cell=2.5)
    coarse = ProgressField.build(corridor, cell=10.0, clearance=8.0)
    assert fine.total == pytest.approx(coarse.total, abs=10.0)


def test_clearance_must_stop_diagonal_crossings(corridor):
    with pytest.raises(ValueError, match="clearance must be at least 0.75 x cell"):
        ProgressField.build(corridor, cell=5.0, clearance=3.0)
    with pytest.raises(ValueError, match="cell must be a positive"):
        ProgressField.build(corridor, cell=0.0)


def test_build_refuses_an_unreachable_goal(corridor):
    shut = replace(corridor, walls=(*corridor.walls, ((200.0, 20.0), (200.0, 100.0))))
    with pytest.raises(ValueError, match="cannot be reached"):
        ProgressField.build(shut)


def test_blocked_cells_follow_the_clearance(corridor):
    blocked = blocked_cells(corridor, 5.0, 3.75)
    assert blocked.shape == (24, 80)
    column = blocked[:, 40]  # cell centres y = 2.5, 7.5, ...: walls at y = 0, 20, 100, 120
    ys = (np.arange(24) + 0.5) * 5
    near = np.min(np.abs(ys[:, None] - np.array([0, 20, 100, 120])[None, :]), axis=1) < 3.75
    assert np.array_equal(column, near)


def test_blocked_cells_fill_obstacles(box_track):
    """Cells whose centre lies inside the 40 x 40 px obstacle at (130, 130) are blocked too,
    not only those within the clearance of its edges."""
    blocked = blocked_cells(box_track, 5.0, 3.75)
    centres = (np.arange(60) + 0.5) * 5
    inside = (centres > 130) & (centres < 170)
    assert blocked[np.ix_(inside, inside)].all()
    assert not blocked[30, 10]  # open floor


def test_no_path_runs_inside_an_obstacle(box_track):
    """A goal circle reaching into the obstacle gives its interior no distances."""
    track = replace(box_track, goal=Goal((180.0, 150.0), 25.0))
    field = ProgressField.build(track)
    centres = (np.arange(60) + 0.5) * 5
    inside = (centres > 130) & (centres < 170)
    assert np.isinf(field.distance[np.ix_(inside, inside)]).all()
    assert np.isfinite(field.distance[30, 10])


def test_is_reachable_not_inside_an_obstacle():
    """Start and goal inside one 200 x 200 px obstacle: no legal path joins them."""
    track = Track(
        name="inside",
        size=(600.0, 400.0),
        start=Start((250.0, 200.0), 0.0),
        goal=Goal((350.0, 200.0), 20.0),
        walls=(),
        obstacles=(Obstacle(200.0, 100.0, 200.0, 200.0),),
    )
    assert not is_reachable(track, CarFootprint())
    assert is_reachable(replace(track, obstacles=()), CarFootprint())


@pytest.mark.parametrize(
    ("gap", "reachable"), [(17.0, False), (19.0, False), (26.0, True), (40.0, True)]
)
def test_is_reachable_needs_a_car_wide_gap(corridor, gap, reachable):
    # An obstacle from the top wall leaves `gap` px above the bottom wall at y = 100.
    ob = Obstacle(200.0, 20.0, 10.0, 80.0 - gap)
    track = replace(corridor, obstacles=(ob,))
    assert is_reachable(track, CarFootprint()) is reachable


def test_is_reachable_for_a_wider_car(corridor):
    assert is_reachable(corridor, CarFootprint(width=20.0))
    assert is_reachable(corridor, CarFootprint(width=70.0))
    assert not is_reachable(corridor, CarFootprint(width=85.0))


def test_is_reachable_around_a_thin_wall(thin_wall):
    assert is_reachable(thin_wall, CarFootprint())
    shut = replace(thin_wall, walls=(((0.0, 100.0), (400.0, 100.0)),))
    assert not is_reachable(shut, CarFootprint())


@pytest.mark.parametrize("name", builtin.names())
def test_every_builtin_has_a_field(name):
    track = track_file.load(name)
    field = progress_field(track)
    assert field.progress(*track.start.position) == 0.0
    assert field.progress(*track.goal.position) == field.total
    assert field.total > math.dist(track.start.position, track.goal.position) - track.goal.radius


# --- the compiled lookup against the numpy reference ------------------------------------


def _probe_points(track: Track, cell: float, rng: np.random.Generator, n: int):
    """Random points over and around the world, some on cell centres and cell edges, some on
    the goal circle's rim, some far away or not finite."""
    w, h = track.size
    x = rng.uniform(-0.2 * w, 1.2 * w, n)
    y = rng.uniform(-0.2 * h, 1.2 * h, n)
    q = n // 8
    x[:q] = np.round(x[:q] / (0.5 * cell)) * 0.5 * cell  # centres and edges of cells
    y[:q] = np.round(y[:q] / (0.5 * cell)) * 0.5 * cell
    gx, gy = track.goal.position
    angle = rng.uniform(0, 2 * np.pi, q)
    x[q : 2 * q] = gx + track.goal.radius * np.cos(angle)
    y[q : 2 * q] = gy + track.goal.radius * np.sin(angle)
    far = np.array([np.nan, 1.0, np.inf, -np.inf, 1e300, -1e300, 1e12, 0.0, w, -cell, w + cell])
    x = np.concatenate((x, far, np.full(far.size, 10.0)))
    y = np.concatenate((y, far[::-1], far))
    return x, y


@pytest.mark.parametrize("name", builtin.names())
def test_compiled_lookup_is_the_numpy_one_exactly(name):
    track = track_file.load(name)
    field = progress_field(track)
    x, y = _probe_points(track, field.cell, np.random.default_rng(7), 40_000)
    d = field.distance_to_goal(x, y)
    assert np.array_equal(d, field._distance_to_goal_numpy(x, y), equal_nan=True)
    assert np.array_equal(field.progress(x, y), field._progress_numpy(x, y), equal_nan=True)
    # The probes reach every branch: inside the goal, bilinear, the nearest-cell fallback, NaN.
    known = np.isfinite(x) & np.isfinite(y)
    strict = field._interpolate(np.clip(x[known], -5, 1e4), np.clip(y[known], -5, 1e4), True)
    assert np.isinf(strict).sum() > 100 and np.isfinite(strict).sum() > 1000
    assert (d == 0.0).sum() > 100 and np.isnan(d).sum() == (~known).sum() > 0


@pytest.mark.parametrize("fixture", ["corridor", "box_track", "thin_wall"])
def test_compiled_lookup_on_small_tracks_and_coarse_grids(fixture, request):
    track = request.getfixturevalue(fixture)
    for cell, clearance in ((5.0, None), (10.0, 8.0), (2.5, None)):
        field = ProgressField.build(track, cell=cell, clearance=clearance)
        x, y = _probe_points(track, cell, np.random.default_rng(8), 5_000)
        assert np.array_equal(
            field.distance_to_goal(x, y), field._distance_to_goal_numpy(x, y), equal_nan=True
        )
        assert np.array_equal(field.progress(x, y), field._progress_numpy(x, y), equal_nan=True)


def test_distance_to_goal_of_unknown_positions_is_nan(corridor):
    field = ProgressField.build(corridor)
    x = np.array([np.nan, 100.0, np.inf, -np.inf, 100.0, 100.0])
    y = np.array([60.0, np.nan, 60.0, 60.0, np.inf, 60.0])
    d = field.distance_to_goal(x, y)
    assert np.isnan(d[:5]).all() and np.isfinite(d[5])
    assert np.isnan(field.distance_to_goal(np.nan, np.nan))


def test_lookup_shapes_and_input_kinds(corridor):
    field = ProgressField.build(corridor)
    states = np.column_stack([np.linspace(40, 360, 9), np.full(9, 60.0), np.zeros((9, 2))])
    columns = field.progress(states[:, 0], states[:, 1])  # strided views, as episodes pass
    assert np.array_equal(columns, field._progress_numpy(states[:, 0], states[:, 1]))
    assert np.array_equal(
        field.progress([100, 200], 60), field.progress([100.0, 200.0], [60.0] * 2)
    )
    assert field.distance_to_goal(100, 60).shape == ()
    assert field.distance_to_goal(np.zeros((2, 0)), 60.0).shape == (2, 0)
    grid = field.progress(np.linspace(40, 360, 5)[None, :], np.linspace(30, 90, 3)[:, None])
    assert grid.shape == (3, 5)
