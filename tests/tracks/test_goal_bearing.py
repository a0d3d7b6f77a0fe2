"""Goal bearing: the angle from a car's heading to the geodesic direction towards the goal."""

from __future__ import annotations

import math

import numpy as np
import pytest

from symnav.physics.sensors import SensorSpec, beam_angles
from symnav.tracks.model import Goal, Start, Track, mirrored
from symnav.tracks.progress import ProgressField

OCTILE = math.radians(22.5)  # the coarsest direction error of the 8-connected grid's metric
CAR_HALF_WIDTH = 10.0  # [px] a car's centre keeps this far from walls unless it has crashed


def _l_track() -> Track:
    """A 320 x 320 px world holding an L: a lane along the top from x = 20 to 300 (y 20..100),
    turning down the right (x 220..300) to the goal near the bottom."""
    outline = ((20.0, 20.0), (300.0, 20.0), (300.0, 300.0), (220.0, 300.0), (220.0, 100.0),
               (20.0, 100.0), (20.0, 20.0))  # fmt: skip
    return Track(
        name="l-bend",
        size=(320.0, 320.0),
        start=Start((60.0, 60.0), 0.0),
        goal=Goal((257.5, 257.5), 20.0),
        walls=(outline,),
    )


def _l_free(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """`n` positions in the L, at least a car's half width from its walls."""
    m = CAR_HALF_WIDTH
    top = rng.random(n) < 0.5
    x = np.where(top, rng.uniform(20 + m, 300 - m, n), rng.uniform(220 + m, 300 - m, n))
    y = np.where(top, rng.uniform(20 + m, 100 - m, n), rng.uniform(100, 300 - m, n))
    return x, y


def test_corridor_bearing_follows_the_heading(corridor):
    field = ProgressField.build(corridor)
    x, y = 100.0, 60.0  # on the centre line, the goal straight ahead along +x
    assert field.goal_bearing(x, y, 0.0) == pytest.approx(0.0, abs=1e-12)
    # Heading 90 deg (+y, down the screen: turned to the right) puts the goal on the side of the
    # negative beam offsets, -pi/2; heading -90 deg on the positive side, +pi/2.
    assert field.goal_bearing(x, y, math.pi / 2) == pytest.approx(-math.pi / 2, abs=1e-12)
    assert field.goal_bearing(x, y, -math.pi / 2) == pytest.approx(math.pi / 2, abs=1e-12)
    # Facing away: +pi, never -pi (the range is (-pi, pi]).
    assert field.goal_bearing(x, y, math.pi) == math.pi
    assert field.goal_bearing(x, y, -math.pi) == math.pi
    # Anywhere a car can be across the lane the goal is ahead, to the grid's resolution.
    ys = np.linspace(20.0 + CAR_HALF_WIDTH, 100.0 - CAR_HALF_WIDTH, 25)
    bearing = field.goal_bearing(np.full_like(ys, 200.0), ys, 0.0)
    assert np.all(np.abs(bearing) <= OCTILE + 1e-9)
    # Symmetric across the centre line of the symmetric corridor.
    np.testing.assert_allclose(bearing, -bearing[::-1], atol=1e-9)


def test_bearing_equal_to_a_beams_offset_points_along_that_beam(corridor):
    field = ProgressField.build(corridor)
    sensor = SensorSpec.from_model("basic", corridor.lane_width)
    offsets = sensor.offsets()
    headings = -offsets  # car k is turned so that its beam k looks straight at the goal (+x)
    bearing = field.goal_bearing(np.full(offsets.size, 100.0), 60.0, headings)
    np.testing.assert_allclose(bearing, offsets, atol=1e-12)
    angles = beam_angles(headings, sensor)
    np.testing.assert_allclose(angles[np.arange(offsets.size), np.arange(offsets.size)], 0.0)


def test_l_bend_points_down_the_lane_not_through_the_wall():
    track = _l_track()
    field = ProgressField.build(track)
    gx, gy = track.goal.position
    for x, y in [(60.0, 40.0), (60.0, 60.0), (100.0, 80.0), (140.0, 60.0)]:
        straight = math.atan2(gy - y, gx - x)  # 40 deg and more: through the lane's lower wall
        bearing = float(field.goal_bearing(x, y, 0.0))
        # Along the lane (+x), turned at most a grid octant towards the inner corner (+y).
        assert -1e-9 <= bearing <= OCTILE + 1e-9, (x, y, bearing)
        assert straight - bearing > math.radians(15.0)
    # Past the corner, the lane runs down (+y) to the goal.
    assert field.goal_bearing(260.0, 180.0, math.pi / 2) == pytest.approx(0.0, abs=OCTILE)
    assert field.goal_bearing(260.0, 180.0, 0.0) == pytest.approx(math.pi / 2, abs=OCTILE)
    assert field.goal_bearing(257.5, 180.0, math.pi / 2) == pytest.approx(0.0, abs=1e-12)


def test_thin_wall_points_round_its_end_not_at_the_goal_behind_it():
    """The goal is straight below, behind a wall: the bearing leads to the wall's far end."""
    track = Track(
        name="thin-wall",
        size=(400.0, 200.0),
        start=Start((60.0, 50.0), 0.0),
        goal=Goal((60.0, 150.0), 20.0),
        walls=(((0.0, 100.0), (300.0, 100.0)),),
    )
    field = ProgressField.build(track)
    xs = np.array([40.0, 60.0, 150.0, 250.0])
    bearing = field.goal_bearing(xs, 50.0, 0.0)
    assert np.all((bearing >= -1e-9) & (bearing <= OCTILE + 1e-9))  # not +pi/2, through the wall
    # Below the wall it points back left, towards the goal.
    below = field.goal_bearing(np.array([150.0, 250.0]), 150.0, 0.0)
    assert np.all(np.abs(np.abs(below) - math.pi) <= OCTILE + 1e-9)


@pytest.mark.parametrize("make", [_l_track, "box"])
def test_mirrored_track_negates_the_bearing(make, box_track):
    track = box_track if make == "box" else make()
    mirror = mirrored(track)
    field, field_m = ProgressField.build(track), ProgressField.build(mirror)
    rng = np.random.default_rng(7)
    if make == "box":
        x = rng.uniform(CAR_HALF_WIDTH, 300.0 - CAR_HALF_WIDTH, 2000)
        y = rng.uniform(CAR_HALF_WIDTH, 300.0 - CAR_HALF_WIDTH, 2000)
        away = (np.abs(x - 150.0) > 20.0 + CAR_HALF_WIDTH) | (np.abs(y - 150.0) > 30.0)
        # The box is symmetric about y = 150: the two ways round the obstacle tie on that line.
        x, y = x[away & (np.abs(y - 150.0) > 1.0)], y[away & (np.abs(y - 150.0) > 1.0)]
    else:
        x, y = _l_free(2000, rng)
    heading = rng.uniform(-math.pi, math.pi, x.size)
    bearing = field.goal_bearing(x, y, heading)
    seen = field_m.goal_bearing(track.size[0] - x, y, math.pi - heading)
    # Compare on the circle (a bearing of pi mirrors to pi, not -pi).
    diff = np.angle(np.exp(1j * (bearing + seen)))
    assert np.max(np.abs(diff)) < 1e-6
    assert np.ptp(bearing) > 3.0  # the poses cover many directions


def test_random_poses_give_finite_bearings_in_range(box_track, corridor):
    rng = np.random.default_rng(3)
    for track in (box_track, corridor, _l_track()):
        field = ProgressField.build(track)
        width, height = track.size
        # Anywhere in the world and a little beyond, walls and obstacles included.
        x = rng.uniform(-20.0, width + 20.0, 3000)
        y = rng.uniform(-20.0, height + 20.0, 3000)
        heading = rng.uniform(-10.0, 10.0, 3000)
        bearing = field.goal_bearing(x, y, heading)
        assert bearing.shape == (3000,)
        assert np.all(np.isfinite(bearing))
        assert np.all((bearing > -math.pi) & (bearing <= math.pi))


def test_flat_or_unknown_gradient_gives_zero(corridor):
    field = ProgressField.build(corridor)
    gx, gy = corridor.goal.position
    # At the goal's centre every neighbour is inside the goal circle: distance 0 all round.
    assert field.goal_bearing(gx, gy, 1.0) == 0.0
    assert field.goal_bearing(np.nan, 60.0, 1.0) == 0.0
    assert field.goal_bearing(100.0, np.inf, 1.0) == 0.0
    assert np.isnan(field.goal_bearing(100.0, 60.0, np.nan))


def test_vectorised_broadcast_and_deterministic(box_track):
    field = ProgressField.build(box_track)
    rng = np.random.default_rng(11)
    x = rng.uniform(0.0, 300.0, (4, 5))
    y = rng.uniform(0.0, 300.0, (4, 5))
    heading = rng.uniform(-math.pi, math.pi, 5)
    bearing = field.goal_bearing(x, y, heading)
    assert bearing.shape == (4, 5)
    assert np.array_equal(field.goal_bearing(x, y, heading), bearing)
    for i in range(4):
        for j in range(5):
            one = field.goal_bearing(x[i, j], y[i, j], heading[j])
            assert one.shape == () and one == bearing[i, j]
    # Same field, built again: same values.
    assert np.array_equal(ProgressField.build(box_track).goal_bearing(x, y, heading), bearing)
