"""The batched ray kernel against pymunk's own segment query, beam by beam."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from symnav.physics.raycast import BatchedRaycaster, segment_normals
from symnav.tracks import builtin, track_file

R = 240.0  # [px] max range of most tests
FAN = np.linspace(-math.pi / 2, math.pi / 2, 25)  # the basic sensor's 25 beams [rad]
ANY = pymunk.ShapeFilter()


def _space(segments: np.ndarray) -> pymunk.Space:
    space = pymunk.Space()
    for x0, y0, x1, y1 in np.asarray(segments, dtype=float).tolist():
        space.add(pymunk.Segment(space.static_body, (x0, y0), (x1, y1), 0.0))
    return space


def _reference(
    segments: np.ndarray,
    origins: np.ndarray,
    headings: np.ndarray,
    offsets: np.ndarray,
    max_range: float = R,
) -> np.ndarray:
    """One `segment_query_first` per beam: alpha * max_range, or max_range on no hit."""
    space = _space(segments)
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    angles = np.asarray(headings, dtype=float).reshape(-1, 1) + np.asarray(offsets)[None, :]
    ex = origins[:, :1] + max_range * np.cos(angles)
    ey = origins[:, 1:] + max_range * np.sin(angles)
    out = np.empty(angles.shape)
    for n, b in np.ndindex(*angles.shape):
        start = (float(origins[n, 0]), float(origins[n, 1]))
        info = space.segment_query_first(start, (float(ex[n, b]), float(ey[n, b])), 0.0, ANY)
        out[n, b] = max_range if info is None else info.alpha * max_range
    return out


def _check(segments, origins, headings, offsets=FAN, max_range=R, **kw) -> np.ndarray:
    """Measure, compare with pymunk to 1e-6 px on every beam, return the readings."""
    rc = BatchedRaycaster(np.asarray(segments, dtype=float), max_range, offsets, **kw)
    got = rc.measure(origins, headings)
    want = _reference(segments, origins, headings, offsets, max_range)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-6)
    return got


def _box(w: float, h: float) -> list[tuple[float, float, float, float]]:
    return [(0, 0, w, 0), (w, 0, w, h), (w, h, 0, h), (0, h, 0, 0)]


def _random_segments(rng: np.random.Generator, w: float, h: float, m: int) -> np.ndarray:
    """A border, axis-aligned walls on a coarse lattice, random-angle walls, polylines with
    shared corners, and a few zero-length ones."""
    rows = list(_box(w, h))
    for _ in range(m):
        kind = rng.integers(4)
        x, y = rng.uniform(0, w), rng.uniform(0, h)
        if kind == 0:  # axis-aligned, on a 40 px lattice so walls meet and overlap exactly
            x, y = 40.0 * round(x / 40), 40.0 * round(y / 40)
            length = 40.0 * rng.integers(1, 6)
            rows.append((x, y, x + length, y) if rng.random() < 0.5 else (x, y, x, y + length))
        elif kind == 1:  # any angle
            a, length = rng.uniform(-math.pi, math.pi), rng.uniform(5, 300)
            rows.append((x, y, x + length * math.cos(a), y + length * math.sin(a)))
        elif kind == 2:  # a polyline: consecutive walls share an endpoint
            for _ in range(3):
                a, length = rng.uniform(-math.pi, math.pi), rng.uniform(10, 120)
                nx, ny = x + length * math.cos(a), y + length * math.sin(a)
                rows.append((x, y, nx, ny))
                x, y = nx, ny
        else:  # zero length
            rows.append((x, y, x, y))
    return np.array(rows, dtype=float)


def _poses_on(segments: np.ndarray, rng: np.random.Generator, n: int) -> np.ndarray:
    """Origins exactly at segment endpoints and at (rounded) points along segments."""
    rows = segments[rng.integers(len(segments), size=n)]
    t = rng.choice([0.0, 1.0, 0.5, 0.25, rng.uniform()], size=(n, 1))
    return rows[:, :2] + t * (rows[:, 2:] - rows[:, :2])


# --- agreement with pymunk -------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_tracks_match_pymunk(seed: int) -> None:
    rng = np.random.default_rng(seed)
    w, h = 1160.0, 760.0
    segments = _random_segments(rng, w, h, 60)
    origins = np.vstack((rng.uniform(0, 1, (60, 2)) * (w, h), _poses_on(segments, rng, 40)))
    headings = rng.uniform(-math.pi, math.pi, len(origins))
    headings[::4] = rng.integers(-4, 5, len(headings[::4])) * (math.pi / 4)  # along the axes
    got = _check(segments, origins, headings)
    assert (got < R).any() and (got == R).any() and (got == 0.0).any()


@pytest.mark.parametrize("name", builtin.names())
def test_builtin_tracks_match_pymunk(name: str) -> None:
    track = track_file.load(name)
    rng = np.random.default_rng(builtin.names().index(name))
    w, h = track.size
    segments = track.segments()
    origins = np.vstack((rng.uniform(0, 1, (40, 2)) * (w, h), _poses_on(segments, rng, 10)))
    headings = rng.uniform(-math.pi, math.pi, len(origins))
    headings[:10] = rng.integers(-4, 5, 10) * (math.pi / 2)
    _check(segments, origins, headings, max_range=3 * track.lane_width)


def test_a_track_of_split_walls_matches_pymunk() -> None:
    # every wall cut into short collinear pieces: beams through their shared endpoints abound
    from symnav.tracks.generate import generate

    track = generate(1, min_segments=500)
    segments = track.segments()
    rng = np.random.default_rng(10)
    sx, sy = track.start.position
    origins = np.vstack(
        (
            rng.uniform(0, 1, (40, 2)) * track.size,
            np.column_stack((sx + rng.uniform(-30, 30, 20), sy + rng.uniform(-20, 20, 20))),
            np.round(_poses_on(segments, rng, 20)),
        )
    )
    headings = rng.uniform(-math.pi, math.pi, len(origins))
    headings[::2] = rng.integers(-4, 5, len(headings[::2])) * (math.pi / 2)  # along the walls
    assert len(segments) >= 500
    _check(segments, origins, headings, max_range=3 * track.lane_width)


@pytest.mark.parametrize("name", ["map10", "map10-tight"])  # the built-ins with most obstacles
def test_builtin_track_matches_the_project_rangefinder(name: str) -> None:
    from symnav.physics.sensors import PymunkRangefinder, SensorSpec
    from symnav.physics.world import World

    track = track_file.load(name)
    world = World(track, 0)
    spec = SensorSpec.from_model("basic", track.lane_width)
    rng = np.random.default_rng(7)
    origins = rng.uniform(0, 1, (50, 2)) * track.size
    headings = rng.uniform(-math.pi, math.pi, 50)
    got = BatchedRaycaster.from_world(world, spec).measure(origins, headings)
    want = PymunkRangefinder(world, spec).measure(origins, headings)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-6)


@pytest.mark.parametrize("cell_size", [3.0, 17.0, 120.0, 5000.0])
def test_any_cell_size_gives_the_same_readings(cell_size: float) -> None:
    rng = np.random.default_rng(11)
    segments = _random_segments(rng, 600.0, 400.0, 40)
    origins = np.vstack((rng.uniform(0, 1, (30, 2)) * (600, 400), _poses_on(segments, rng, 10)))
    _check(segments, origins, rng.uniform(-4, 4, 40), cell_size=cell_size)


@pytest.mark.parametrize(
    "offsets",
    [
        np.array([0.0]),
        np.linspace(0.3, 2.5, 7),  # all to one side of the heading
        np.linspace(-math.pi, math.pi, 36),  # all round
        np.linspace(-4.0, 4.0, 9),  # more than all round
    ],
)
def test_any_fan_gives_the_same_readings(offsets: np.ndarray) -> None:
    rng = np.random.default_rng(5)
    segments = _random_segments(rng, 800.0, 500.0, 40)
    origins = rng.uniform(0, 1, (40, 2)) * (800, 500)
    _check(segments, origins, rng.uniform(-4, 4, 40), offsets=offsets)


def test_origins_outside_the_walls_match_pymunk() -> None:
    rng = np.random.default_rng(3)
    segments = _random_segments(rng, 400.0, 300.0, 10)
    origins = rng.uniform(-300, 700, (60, 2))
    _check(segments, origins, rng.uniform(-4, 4, 60))


def test_one_segment() -> None:
    # a one-shape pymunk space has no bounding-box test: an endpoint graze may count
    rng = np.random.default_rng(9)
    segment = np.array([[100.0, 100.0, 200.0, 160.3]])
    origins = np.vstack((rng.uniform(0, 300, (30, 2)), _poses_on(segment, rng, 10)))
    _check(segment, origins, rng.uniform(-4, 4, 40))
    origins = rng.uniform(0, 300, (2000, 2))
    targets = np.where(rng.random((2000, 1)) < 0.5, segment[:, :2], segment[:, 2:])
    aim = np.arctan2(targets[:, 1] - origins[:, 1], targets[:, 0] - origins[:, 0])
    _check(segment, origins, aim, offsets=ONE)


def test_no_segments_read_max_range() -> None:
    rng = np.random.default_rng(9)
    got = BatchedRaycaster(np.zeros((0, 4)), R, FAN).measure(rng.uniform(0, 9, (5, 2)), [0] * 5)
    assert got.shape == (5, 25) and (got == R).all()


def test_normals_are_chipmunks() -> None:
    rng = np.random.default_rng(2)
    segments = _random_segments(rng, 500.0, 500.0, 30)
    space = _space(segments)
    want = np.array([tuple(s.normal) for s in space.shapes])
    np.testing.assert_array_equal(segment_normals(segments), want)


# --- grazing and corner cases, by hand ---------------------------------------------------

# A 400 x 300 room; a vertical wall x = 100 from y = 50 to 100 meeting a horizontal wall
# y = 100 from x = 100 to 150 at the corner (100, 100); a free wall y = 200 from 200 to 300.
ROOM = np.array(
    [*_box(400, 300), (100, 50, 100, 100), (100, 100, 150, 100), (200, 200, 300, 200)],
    dtype=float,
)
EAST, SOUTH, WEST, NORTH = 0.0, math.pi / 2, math.pi, -math.pi / 2
ONE = np.array([0.0])


@pytest.mark.parametrize(
    ("origin", "heading", "expected"),
    [
        ((50, 100), EAST, 50.0),  # through the corner where two walls meet
        ((50, 50), EAST, 50.0),  # through the free endpoint (100, 50)
        ((50, 49.999), EAST, 240.0),  # just past that endpoint: the border beyond R
        ((20, 200), EAST, 240.0),  # along the free wall's line: not a hit, endpoints or not
        ((150, 200), EAST, 240.0),
        ((210, 200), EAST, 0.0),  # starting on a wall: 0 whatever the direction
        ((210, 200), SOUTH, 0.0),
        ((300, 200), WEST, 0.0),  # starting on a wall's endpoint
        ((320, 200), WEST, 240.0),  # along a wall's line from beyond its end: not hit
        ((100, 120), NORTH, 20.0),  # straight up to the corner, under the vertical wall
        ((100, 40), SOUTH, 60.0),  # along the vertical wall: missed; the corner is hit
        ((120, 100), WEST, 0.0),  # on the horizontal wall, looking at the corner
        ((20, 60), EAST, 80.0),
        ((160, 20), SOUTH, 240.0),  # between the walls, the border beyond reach
        ((250, 10), SOUTH, 190.0),
        ((250, 0), NORTH, 0.0),  # on the border
    ],
)
def test_hand_made_grazing_cases(origin, heading, expected) -> None:
    got = _check(ROOM, np.array([origin], float), np.array([heading]), offsets=ONE)
    assert got[0, 0] == pytest.approx(expected, abs=1e-9)


def test_a_wall_exactly_at_the_tip_is_not_hit() -> None:
    origin = np.array([[250.0, 50.0]])  # the free wall y = 200 is 150 px below
    got = _check(ROOM, origin, np.array([SOUTH]), offsets=ONE, max_range=150.0)
    assert got[0, 0] == 150.0  # and the border is farther still
    longer = _check(ROOM, origin, np.array([SOUTH]), offsets=ONE, max_range=150.001)
    assert longer[0, 0] == pytest.approx(150.0, abs=1e-9)  # a hair longer: hit


def test_diagonal_beams_at_corners_match_pymunk() -> None:
    # beams aimed straight at corners and endpoints from many places, many fans
    corners = np.unique(ROOM.reshape(-1, 2), axis=0)
    rng = np.random.default_rng(4)
    origins = rng.uniform(0, 1, (60, 2)) * (400, 300)
    origins[::3] = np.round(origins[::3] / 10) * 10
    targets = corners[rng.integers(len(corners), size=60)]
    headings = np.arctan2(targets[:, 1] - origins[:, 1], targets[:, 0] - origins[:, 0])
    _check(ROOM, origins, headings, offsets=np.array([-1e-15, 0.0, 1e-15, 0.2]))


def test_beams_aimed_at_endpoints_match_pymunk() -> None:
    # within a rounding error of an endpoint: the cross-product and bounding-box tests decide
    rng = np.random.default_rng(8)
    segments = _random_segments(rng, 600.0, 400.0, 40)
    ends = np.vstack((segments[:, :2], segments[:, 2:]))
    origins = rng.uniform(0, 1, (3000, 2)) * (600, 400)
    targets = ends[rng.integers(len(ends), size=3000)]
    headings = np.arctan2(targets[:, 1] - origins[:, 1], targets[:, 0] - origins[:, 0])
    _check(segments, origins, headings, offsets=ONE)


def test_no_hit_reads_max_range_exactly() -> None:
    big = np.array(_box(5000, 5000), dtype=float)
    rng = np.random.default_rng(1)
    origins = rng.uniform(1000, 4000, (50, 2))
    got = BatchedRaycaster(big, 123.456, FAN).measure(origins, rng.uniform(-4, 4, 50))
    assert (got == 123.456).all()


# --- the API ----------------------------------------------------------------------------


def test_shapes_dtypes_and_buffer_reuse() -> None:
    rng = np.random.default_rng(6)
    segments = _random_segments(rng, 800.0, 600.0, 30)
    rc = BatchedRaycaster(segments, R, FAN)
    for n in (50, 3, 120, 0, 1, 7):
        origins = rng.uniform(0, 1, (n, 2)) * (800, 600)
        headings = rng.uniform(-4, 4, n)
        got = rc.measure(origins, headings)
        assert got.shape == (n, 25) and got.dtype == np.float64
        np.testing.assert_allclose(
            got, _reference(segments, origins, headings, FAN), rtol=0.0, atol=1e-6
        )
    origins, headings = rng.uniform(100, 500, (4, 2)), rng.uniform(-4, 4, 4)
    first = rc.measure(origins, headings)
    assert rc.measure(origins[::-1], headings[::-1]) is not first  # a new array each call
    out = np.empty((4, 25))
    assert rc.measure(origins, headings, out=out) is out
    np.testing.assert_array_equal(out, first)
    with pytest.raises(ValueError):
        rc.measure(origins, headings, out=np.empty((4, 24)))
    with pytest.raises(ValueError):
        rc.measure(origins, headings[:3])


def test_inputs_are_converted_and_not_modified() -> None:
    origins = [[50.0, 100.0], [210.0, 200.0]]
    headings = (0, 1)
    got = BatchedRaycaster(ROOM.tolist(), R, [0.0]).measure(origins, headings)
    assert got.shape == (2, 1) and got[0, 0] == 50.0 and got[1, 0] == 0.0


def test_non_finite_poses_read_nan() -> None:
    rc = BatchedRaycaster(ROOM, R, FAN)
    got = rc.measure(np.array([[np.nan, 1.0], [50.0, 100.0], [np.inf, 0.0]]), [0.0, 0.0, 0.0])
    assert np.isnan(got[0]).all() and np.isnan(got[2]).all() and not np.isnan(got[1]).any()
    assert np.isnan(rc.measure([[50.0, 100.0]], [np.inf])).all()


def test_tiny_and_huge_ranges_and_far_origins() -> None:
    rng = np.random.default_rng(12)
    segments = _random_segments(rng, 600.0, 400.0, 30)
    origins = np.vstack((rng.uniform(0, 1, (30, 2)) * (600, 400), _poses_on(segments, rng, 10)))
    headings = rng.uniform(-4, 4, 40)
    for max_range in (1e-3, 0.5, 1e5):
        _check(segments, origins, headings, max_range=max_range)
    # a tiny range would ask for billions of cells: the grid grows its cells instead
    assert BatchedRaycaster(segments, 1e-3, FAN).cell_size > 1.0
    far = np.array([[1e30, 5.0], [-1e300, 1e300], [5e20, -7e20]])
    got = BatchedRaycaster(segments, R, FAN).measure(far, [0.0, 1.0, 2.0])
    assert (got == R).all()


def test_bad_arguments_raise() -> None:
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            BatchedRaycaster(ROOM, bad, FAN)
    with pytest.raises(ValueError):
        BatchedRaycaster(np.array([[0.0, 0.0, math.nan, 1.0]]), R, FAN)
    with pytest.raises(ValueError):
        BatchedRaycaster(ROOM, R, [0.0, math.inf])
    for bad in (0.0, -5.0, math.nan):
        with pytest.raises(ValueError):
            BatchedRaycaster(ROOM, R, FAN, cell_size=bad)


def test_from_world_takes_any_world_and_spec() -> None:
    class World:
        segments = ROOM

    class Spec:
        max_range = 99.0

        def offsets(self) -> np.ndarray:
            return np.array([0.0, 0.5])

    rc = BatchedRaycaster.from_world(World(), Spec())
    assert rc.max_range == 99.0 and rc.n_beams == 2
    assert rc.measure([[50.0, 100.0]], [0.0])[0, 0] == 50.0


@pytest.mark.slow
def test_without_a_writable_cache_folder_numba_compiles_without_its_cache():
    """A read-only install and no writable home: numba finds no cache locator; the kernels
    still compile (uncached) and measure the same ranges."""
    import subprocess
    import sys

    code = (
        "import numba.core.caching as c; c.CacheImpl._locator_classes = []; "
        "import numpy as np; from symnav.physics import raycast; "
        "print(raycast._cp_min(3.0, 2.0), type(raycast._cp_min._cache).__name__)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["2.0", "NullCache"]
