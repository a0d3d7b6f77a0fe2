"""Rangefinders against an independent ray-segment computation; symmetry; noise; isolation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from symnav.physics import chipmunk_query
from symnav.physics.sensors import (
    DEFAULT_BEAMS,
    MAX_BEAMS,
    MODELS,
    BeamNoise,
    PymunkRangefinder,
    SensorSpec,
    make_rangefinder,
    naive_measure,
)
from symnav.physics.vehicle import VehicleParams, front_centres
from symnav.physics.world import WALLS_ONLY, World, wall_space
from symnav.tracks import builtin
from symnav.tracks.model import Goal, Obstacle, ParamError, Start, Track
from symnav.tracks.track_file import load as load_track


def obstacle_track() -> Track:
    """A room with several obstacles and a diagonal wall (a segment at no special angle)."""
    return Track(
        name="obstacles",
        size=(500.0, 400.0),
        start=Start((40.0, 200.0), 0.0),
        goal=Goal((460.0, 200.0), 20.0),
        walls=(((100.0, 50.0), (180.0, 120.0), (260.0, 60.0)), ((300.0, 380.0), (480.0, 250.0))),
        obstacles=(
            Obstacle(120.0, 180.0, 40.0, 60.0),
            Obstacle(230.0, 150.0, 25.0, 25.0),
            Obstacle(330.0, 100.0, 60.0, 20.0),
            Obstacle(250.0, 280.0, 30.0, 50.0),
        ),
    )


def reference_ranges(segments: np.ndarray, origins: np.ndarray, angles: np.ndarray, r: float):
    """Plain parametric ray-segment intersection: (N, B) distance [px] to the nearest hit."""
    d = r * np.stack((np.cos(angles), np.sin(angles)), axis=-1)[:, :, None, :]  # (N, B, 1, 2)
    q = segments[None, None, :, :2]
    s = segments[None, None, :, 2:] - segments[None, None, :, :2]  # (1, 1, M, 2)
    qp = q - origins[:, None, None, :]

    def cross(a, b):
        return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]

    den = cross(d, s)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross(qp, s) / den  # along the ray, 0..1
        u = cross(qp, d) / den  # along the segment, 0..1
    hit = (den != 0) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    return np.where(hit, t, 1.0).min(axis=-1) * r


def random_poses(track: Track, rng: np.random.Generator, n: int):
    w, h = track.size
    origins = np.column_stack((rng.uniform(1, w - 1, n), rng.uniform(1, h - 1, n)))
    return origins, rng.uniform(-np.pi, np.pi, n)


# -- the spec ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "model, fov, lanes, noise, std",
    [
        ("basic", 180, 3.0, "none", 0.0),
        ("camera", 100, 1.5, "none", 0.0),
        ("lidar", 145, 3.0, "factor", 0.05),
        ("radar_long", 110, 5.0, "factor", 0.10),
        ("radar_medium", 160, 2.5, "additive", 0.15),
    ],
)
def test_from_model_fills_the_method_table(model, fov, lanes, noise, std) -> None:
    spec = SensorSpec.from_model(model, lane_width=80.0)
    assert spec == SensorSpec(model, 25, fov, lanes * 80.0, noise, std)
    assert SensorSpec(**dataclasses.asdict(spec)) == spec


def test_from_model_overrides_and_errors() -> None:
    spec = SensorSpec.from_model("lidar", 60.0, beams=7, fov_deg=90, max_range=100, noise_std=0.2)
    assert (spec.beams, spec.fov_deg, spec.max_range, spec.noise_std) == (7, 90.0, 100.0, 0.2)
    with pytest.raises(ValueError) as error:
        SensorSpec.from_model("sonar", 80.0)
    assert "sonar" in str(error.value) and all(name in str(error.value) for name in MODELS)
    for bad in ({"beams": 0}, {"fov_deg": 0.0}, {"max_range": -1.0}, {"noise_std": math.nan}):
        with pytest.raises(ValueError):
            dataclasses.replace(SensorSpec.from_model("basic", 80.0), **bad)
    with pytest.raises(ValueError, match="backend"):
        make_rangefinder(wall_space(np.zeros((0, 4)))[0], SensorSpec.from_model("basic", 80), "x")


@pytest.mark.parametrize("beams", [1, 2, 5, 7, 10, 15, 20, 25])
def test_offsets_span_the_fov_evenly_and_symmetrically(beams: int) -> None:
    spec = SensorSpec.from_model("lidar", 80.0, beams=beams)
    offsets = spec.offsets()
    assert offsets.shape == (beams,)
    if beams == 1:
        assert offsets.tolist() == [0.0]
        return
    half = math.radians(145.0) / 2
    assert (offsets[0], offsets[-1]) == (-half, half)
    np.testing.assert_allclose(np.diff(offsets), 2 * half / (beams - 1), rtol=1e-12)
    np.testing.assert_array_equal(offsets, -offsets[::-1])


# -- readings ---------------------------------------------------------------------------


@pytest.mark.parametrize("track_name", ["corridor", "box_track", "obstacles"])
@pytest.mark.parametrize("model", ["basic", "radar_long"])
def test_readings_match_an_independent_ray_segment_computation(
    request: pytest.FixtureRequest, track_name: str, model: str, rng: np.random.Generator
) -> None:
    track = obstacle_track() if track_name == "obstacles" else request.getfixturevalue(track_name)
    spec = SensorSpec.from_model(model, track.lane_width)
    origins, headings = random_poses(track, rng, 300)
    got = PymunkRangefinder(World(track, 0), spec).measure(origins, headings)
    angles = headings[:, None] + spec.offsets()[None, :]
    expected = reference_ranges(track.segments(), origins, angles, spec.max_range)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)
    assert (got < spec.max_range).mean() > 0.3  # plenty of beams hit something
    assert got.min() >= 0 and got.max() <= spec.max_range


def test_beams_aimed_at_obstacle_corners_do_not_slip_through(rng: np.random.Generator) -> None:
    """A beam entering an obstacle exactly through a corner stops at that corner.

    (A beam that only grazes a corner may read hit or miss: which one is float rounding.)
    """
    track = obstacle_track()
    spec = SensorSpec("basic", 1, 10.0, 1000.0, "none", 0.0)
    rangefinder = PymunkRangefinder(World(track, 0), spec)
    entering = 0
    for o in track.obstacles:
        for corner in np.array(o.corners()):
            origins, _ = random_poses(track, rng, 500)
            headings = np.arctan2(*(corner - origins).T[::-1])
            dist = np.hypot(*(corner - origins).T)
            beyond = corner + 0.5 * np.column_stack((np.cos(headings), np.sin(headings)))
            inside = (
                (o.x < beyond[:, 0])
                & (beyond[:, 0] < o.x + o.width)
                & (o.y < beyond[:, 1])
                & (beyond[:, 1] < o.y + o.height)
            )
            clear = reference_ranges(track.segments(), origins, headings[:, None], 1000.0)[:, 0]
            sel = inside & (clear >= dist - 1e-6)  # nothing else in front of the corner
            got = rangefinder.measure(origins[sel], headings[sel])[:, 0]
            np.testing.assert_allclose(got, dist[sel], rtol=0, atol=1e-6)
            entering += sel.sum()
    assert entering > 500


COMPILED_LOOP = pytest.mark.skipif(
    not chipmunk_query.available(), reason="the compiled query loop needs x86-64 Linux or macOS"
)


@pytest.mark.parametrize("compiled", [pytest.param(True, marks=COMPILED_LOOP), False])
def test_lean_path_equals_the_naive_loop_exactly(rng: np.random.Generator, compiled: bool) -> None:
    track = obstacle_track()
    world = World(track, 30)
    spec = SensorSpec.from_model("basic", track.lane_width, beams=15)
    lean = PymunkRangefinder(world, spec, compiled=compiled)
    in_world = PymunkRangefinder(world.space, spec, compiled=compiled)
    assert (lean._compiled is not None) is compiled
    for n in (30, 7, 30, 1, 0, 60):  # shrinking and growing batches reuse buffers
        origins, headings = random_poses(track, rng, n)
        world.reset(np.column_stack((origins, headings))[:30])
        expected = naive_measure(world.space, origins, headings, spec)
        assert expected.shape == (n, 15)
        np.testing.assert_array_equal(lean.measure(origins, headings), expected)
        np.testing.assert_array_equal(in_world.measure(origins, headings), expected)


@COMPILED_LOOP
def test_the_compiled_loop_reads_what_the_cffi_loop_reads_on_every_built_in_track() -> None:
    """Same bits on real tracks, beams from walls' own points and non-finite poses included."""
    rng = np.random.default_rng(11)
    for name in builtin.names():
        track = load_track(name)
        world = World(track, 0)
        spec = SensorSpec.from_model("basic", track.lane_width, beams=25)
        compiled = PymunkRangefinder(world, spec)
        loop = PymunkRangefinder(world, spec, compiled=False)
        assert compiled._compiled is not None and loop._compiled is None
        w, h = track.size
        origins = np.column_stack((rng.uniform(-50, w + 50, 400), rng.uniform(-50, h + 50, 400)))
        on_walls = min(40, len(world.segments))
        origins[:on_walls] = world.segments[:on_walls, :2]  # beams from a wall's end point
        origins[40, 0], origins[41, 1], origins[42] = np.nan, np.inf, -np.inf
        headings = rng.uniform(-4, 4, 400)
        got = compiled.measure(origins, headings)
        np.testing.assert_array_equal(got, loop.measure(origins, headings))
        assert np.isfinite(got[43:]).all() and (got[43:] < spec.max_range).any()


@pytest.mark.parametrize("backend", ["pymunk", "batched"])
def test_readings_lie_in_zero_to_max_range_without_a_negative_zero(backend: str) -> None:
    """What lets a noise-free sensor skip BeamNoise's clip (Simulation.sense): clipping these
    readings to [0, max_range] changes no bit."""
    rng = np.random.default_rng(5)
    for name in builtin.names():
        track = load_track(name)
        world = World(track, 0)
        spec = SensorSpec.from_model("camera", track.lane_width, beams=31)
        rangefinder = make_rangefinder(world, spec, backend)
        w, h = track.size
        origins = np.column_stack((rng.uniform(0, w, 300), rng.uniform(0, h, 300)))
        on_walls = min(100, len(world.segments))
        origins[:on_walls] = world.segments[:on_walls, 2:]  # beams from a wall's end point
        ranges = rangefinder.measure(origins, rng.uniform(-4, 4, 300))
        assert ((ranges >= 0) & (ranges <= spec.max_range)).all()
        assert not np.signbit(ranges).any()
        assert (ranges == 0).any() and (ranges < spec.max_range).any()
        assert np.array_equal(np.clip(ranges, 0.0, spec.max_range), ranges)


def test_the_compiled_loop_is_refused_where_its_calling_convention_is_not_known(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(chipmunk_query, "available", lambda: False)
    spec = SensorSpec.from_model("basic", 80.0, beams=5)
    world = World(obstacle_track(), 0)
    assert PymunkRangefinder(world, spec)._compiled is None  # the default falls back
    with pytest.raises(RuntimeError, match="needs x86-64 Linux or macOS"):
        PymunkRangefinder(world, spec, compiled=True)


@COMPILED_LOOP
def test_a_copied_or_pickled_compiled_query_queries_its_own_space() -> None:
    import copy
    import gc
    import pickle

    world = World(obstacle_track(), 0)
    origins = np.array([[40.0, 200.0], [300.0, 200.0]])
    ends = np.array([[[460.0, 200.0], [40.0, -10.0]], [[300.0, 410.0], [510.0, 200.0]]])
    query = chipmunk_query.CompiledQuery(wall_space(world.segments)[0], WALLS_ONLY)
    expected = query.measure(origins, ends, 100.0)
    assert (expected < 100.0).all()
    copies = [copy.deepcopy(query), pickle.loads(pickle.dumps(query))]
    for other in copies:
        assert other.space is not query.space and other._space != query._space
    del query
    gc.collect()  # the original space is freed: a copy holding its address would read garbage
    for other in copies:
        np.testing.assert_array_equal(other.measure(origins, ends, 100.0), expected)


@COMPILED_LOOP
def test_the_compiled_loop_checks_its_arrays() -> None:
    query = chipmunk_query.CompiledQuery(
        wall_space(World(obstacle_track(), 0).segments)[0], WALLS_ONLY
    )
    good = np.zeros((2, 2)), np.zeros((2, 3, 2))
    assert query.measure(*good, 10.0).shape == (2, 3)
    with pytest.raises(ValueError, match="do not match"):
        query.measure(np.zeros((3, 2)), good[1], 10.0)
    with pytest.raises(ValueError, match="C-contiguous float64"):
        query.measure(good[0].astype(np.float32), good[1], 10.0)
    with pytest.raises(ValueError, match="C-contiguous float64"):
        query.measure(good[0], np.zeros((2, 2, 3)).transpose(0, 2, 1).copy(order="F"), 10.0)


@pytest.mark.parametrize("beams", [5, 10, 25])
def test_a_centred_car_in_a_straight_corridor_reads_a_palindrome(corridor: Track, beams: int):
    rangefinder = PymunkRangefinder(World(corridor, 0), SensorSpec.from_model("basic", 80, beams))
    for heading in (0.0, math.pi):
        state = np.array([[200.0, 60.0, heading, 0.0]])
        ranges = rangefinder.measure(front_centres(state, VehicleParams()), state[:, 2])[0]
        # Equal up to rounding only: the beam ends 60 + s and 60 - s [px] round differently.
        np.testing.assert_allclose(ranges, ranges[::-1], rtol=0, atol=1e-9)
        assert ranges.min() < ranges.max()  # walls to the sides, open ahead
    # Any heading: the mirror image of a pose about the corridor's axis reads the reverse.
    rng = np.random.default_rng(3)
    origins = np.column_stack((rng.uniform(50, 350, 50), rng.uniform(30, 90, 50)))
    headings = rng.uniform(-np.pi, np.pi, 50)
    mirrored = np.column_stack((origins[:, 0], 120.0 - origins[:, 1]))
    np.testing.assert_allclose(
        rangefinder.measure(origins, headings),
        rangefinder.measure(mirrored, -headings)[:, ::-1],
        rtol=0,
        atol=1e-9,
    )


def test_cars_do_not_see_each_other(corridor: Track) -> None:
    world = World(corridor, 2)
    spec = SensorSpec.from_model("basic", 80.0, beams=9)
    lone = np.array([[100.0, 60.0, 0.0, 0.0], [300.0, 60.0, 0.0, 0.0]])
    blocked = np.array([[100.0, 60.0, 0.0, 0.0], [150.0, 60.0, math.pi / 2, 0.0]])  # 10 px ahead
    readings = []
    for states in (lone, blocked):
        world.reset(states)
        origin = front_centres(states[:1], VehicleParams())
        for rangefinder in (PymunkRangefinder(world.space, spec), PymunkRangefinder(world, spec)):
            readings.append(rangefinder.measure(origin, states[:1, 2]))
        readings.append(naive_measure(world.space, origin, states[:1, 2], spec))
    for r in readings[1:]:
        np.testing.assert_array_equal(r, readings[0])
    assert readings[0][0, 4] == 240.0  # straight ahead: nothing but the open corridor


# -- noise ------------------------------------------------------------------------------


def censored_normal_moments(mu: float, sigma: float, lo: float, hi: float):
    """Mean and std of clip(N(mu, sigma^2), lo, hi), in closed form."""
    pdf = lambda z: math.exp(-z * z / 2) / math.sqrt(2 * math.pi)  # noqa: E731
    cdf = lambda z: 0.5 * (1 + math.erf(z / math.sqrt(2)))  # noqa: E731
    a, b = (lo - mu) / sigma, (hi - mu) / sigma
    mass = cdf(b) - cdf(a)
    mean = lo * cdf(a) + hi * (1 - cdf(b)) + mu * mass + sigma * (pdf(a) - pdf(b))
    second = (
        lo * lo * cdf(a)
        + hi * hi * (1 - cdf(b))
        + mu * mu * mass
        + 2 * mu * sigma * (pdf(a) - pdf(b))
        + sigma * sigma * (mass + a * pdf(a) - b * pdf(b))
    )
    return mean, math.sqrt(second - mean * mean)


@pytest.mark.parametrize("model", ["lidar", "radar_long", "radar_medium"])
@pytest.mark.parametrize("level", [0.5, 0.9])
def test_noise_statistics(model: str, level: float) -> None:
    """Sample mean and std of n = 40 cars x 50 ticks x 25 beams = 50,000 noisy readings.

    Expected values are those of the clipped normal; tolerances are 5 standard errors,
    sigma / sqrt(n) for the mean and sigma / sqrt(2 n) for the std (normal samples).
    """
    spec = SensorSpec.from_model(model, 80.0)
    true = level * spec.max_range
    sigma = spec.noise_std * (true if spec.noise == "factor" else spec.max_range)
    mean, std = censored_normal_moments(true, sigma, 0.0, spec.max_range)
    cars = 40
    noise = BeamNoise(
        spec, [np.random.default_rng(s) for s in np.random.SeedSequence(9).spawn(cars)]
    )
    ranges = np.full((cars, spec.beams), true)
    samples = np.concatenate([noise.apply(ranges, np.arange(cars)) for _ in range(50)]).ravel()
    n = samples.size
    assert abs(samples.mean() - mean) < 5 * std / math.sqrt(n)
    assert abs(samples.std() - std) < 5 * std / math.sqrt(2 * n)
    assert samples.min() >= 0.0 and samples.max() <= spec.max_range


def test_noise_is_clipped_to_the_range(rng: np.random.Generator) -> None:
    medium = SensorSpec.from_model("radar_medium", 80.0)
    noise = BeamNoise(medium, [np.random.default_rng(1)])
    near = noise.apply(np.full((1, 25), 5.0), [0])
    far = BeamNoise(medium, [np.random.default_rng(2)]).apply(np.full((1, 25), 200.0), [0])
    assert near.min() == 0.0 and far.max() == medium.max_range  # wrongly sensed at zero, etc.
    lidar = SensorSpec.from_model("lidar", 80.0)
    at_max = BeamNoise(lidar, [rng]).apply(np.full((1, 25), lidar.max_range), [0])
    assert at_max.max() == lidar.max_range and at_max.min() < lidar.max_range
    basic = SensorSpec.from_model("basic", 80.0)
    plain = np.linspace(0, 240, 25)[None, :]
    np.testing.assert_array_equal(BeamNoise(basic, []).apply(plain, [0]), plain)


def test_a_cars_noise_does_not_depend_on_its_batch() -> None:
    """Car i's readings are the same in any batch, any order, any block size."""
    spec = SensorSpec.from_model("lidar", 80.0, beams=7)
    seeds = np.random.SeedSequence(42).spawn(6)
    ranges = np.linspace(10.0, 200.0, 6 * 7).reshape(6, 7)
    together = BeamNoise(spec, [np.random.default_rng(s) for s in seeds], block=3)
    active, history = np.arange(6), {i: [] for i in range(6)}
    for tick in range(10):
        order = np.random.default_rng(tick).permutation(active)
        for car, row in zip(order, together.apply(ranges[order], order)):
            history[int(car)].append(row)
        active = active[active != tick % 6] if tick % 2 else active  # cars finish over time
    for i in range(6):
        alone = BeamNoise(spec, [np.random.default_rng(seeds[i])], block=1)
        for row in history[i]:
            np.testing.assert_array_equal(alone.apply(ranges[i : i + 1], [0])[0], row)


def test_noise_never_touches_global_random_state() -> None:
    np.random.seed(0)
    before = np.random.get_state()[1].copy()
    spec = SensorSpec.from_model("radar_long", 80.0)
    BeamNoise(spec, [np.random.default_rng(1)]).apply(np.full((1, 25), 100.0), [0])
    np.testing.assert_array_equal(np.random.get_state()[1], before)


def test_noise_std_of_a_noise_free_model_is_refused() -> None:
    with pytest.raises(ParamError) as error:
        SensorSpec.from_model("camera", 80.0, noise_std=0.1)
    assert error.value.name == "noise_std" and error.value.related == ("model",)
    assert error.value.message == (
        "the camera sensor is noise-free; noisy models: lidar, radar_long, radar_medium (got 0.1)"
    )
    assert SensorSpec.from_model("lidar", 80.0, noise_std=0.0).noise_std == 0.0


@pytest.mark.parametrize(
    ("changes", "name", "message"),
    [
        ({"model": "sonar"}, "model", "must be one of basic, camera, lidar, radar_long"),
        ({"beams": 2.0}, "beams", "must be an integer (got 2.0)"),
        ({"beams": 0}, "beams", "must be >= 1 (got 0)"),
        ({"beams": MAX_BEAMS + 1}, "beams", f"must be <= {MAX_BEAMS} (got {MAX_BEAMS + 1})"),
        ({"fov_deg": 361.0}, "fov_deg", "must be in (0, 360] (got 361.0)"),
        ({"max_range": 0.0}, "max_range", "must be between 1 and 1e+06 px (got 0.0)"),
        ({"max_range": math.inf}, "max_range", "must be a finite number (got inf)"),
        ({"noise": "pink"}, "noise", "must be one of none, factor, additive"),
        ({"noise_std": -0.5}, "noise_std", "must be between 0 and 10 (got -0.5)"),
    ],
)
def test_spec_rules_name_the_field(changes: dict, name: str, message: str) -> None:
    spec = SensorSpec.from_model("lidar", 80.0)
    with pytest.raises(ParamError) as error:
        dataclasses.replace(spec, **changes)
    assert error.value.name == name and error.value.message.startswith(message)


def test_default_beams() -> None:
    assert SensorSpec.from_model("basic", 80.0).beams == DEFAULT_BEAMS == 25


def _one_draw(spec: SensorSpec, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(noisy readings, the standard normal variates drawn) of one car's one tick."""
    z = np.random.default_rng(np.random.SeedSequence(4)).standard_normal(64 * spec.beams)
    z = z[: spec.beams]
    noise = BeamNoise(spec, [np.random.default_rng(np.random.SeedSequence(4))])
    return noise.apply(ranges[None, :], np.array([0]))[0], z


@pytest.mark.parametrize("model", ["lidar", "radar_long", "radar_medium"])
def test_every_models_noise_is_the_formula_it_had(model: str) -> None:
    """The defaults give the readings of before noise_form and noise_mean, bit for bit:
    r * (1 + std z) for the factor models, r + (std max_range) z for the medium radar."""
    spec = SensorSpec.from_model(model, 80.0, beams=9)
    r = np.linspace(10.0, spec.max_range - 10.0, 9)
    noisy, z = _one_draw(spec, r)
    if spec.noise == "factor":
        expected = r * (1.0 + spec.noise_std * z)
    else:
        expected = r + (spec.noise_std * spec.max_range) * z
    assert np.array_equal(noisy, np.clip(expected, 0.0, spec.max_range))


def test_a_zero_mean_factor_is_r_times_n_0_std() -> None:
    """The reading radar_zero_mean: r * N(0, 0.15), about zero, clipped at 0."""
    spec = SensorSpec.from_model("radar_medium", 80.0, beams=9, noise_form="factor", noise_mean=0)
    assert (spec.noise, spec.noise_mean, spec.noise_std) == ("factor", 0.0, 0.15)
    r = np.linspace(10.0, 190.0, 9)
    noisy, z = _one_draw(spec, r)
    assert np.array_equal(noisy, np.clip(r * (0.0 + 0.15 * z), 0.0, spec.max_range))
    assert noisy.max() < 0.15 * 4 * 190.0  # never near the true range


def test_an_additive_mean_shifts_by_std_times_max_range() -> None:
    spec = SensorSpec.from_model("radar_medium", 80.0, beams=9, noise_mean=0.5)
    r = np.full(9, 100.0)
    noisy, z = _one_draw(spec, r)
    assert np.array_equal(noisy, np.clip(r + (0.15 * 200.0) * (z + 0.5), 0.0, 200.0))


def test_noise_free_means_exact_readings() -> None:
    lidar = SensorSpec.from_model("lidar", 80.0)
    assert not lidar.noise_free
    assert dataclasses.replace(lidar, noise_std=0.0).noise_free
    biased = dataclasses.replace(lidar, noise_std=0.0, noise_mean=0.5)  # r * 0.5: not exact
    assert not biased.noise_free
    r = np.full(lidar.beams, 100.0)
    noise = BeamNoise(biased, [np.random.default_rng(0)])
    assert np.array_equal(noise.apply(r[None, :], np.array([0]))[0], np.full(lidar.beams, 50.0))


def test_a_legacy_noise_name_reads_as_its_new_one() -> None:
    spec = SensorSpec("lidar", 5, 145.0, 240.0, "multiplicative", 0.05)
    assert (spec.noise, spec.noise_mean) == ("factor", 1.0)


def test_noise_form_of_a_noise_free_model_is_refused() -> None:
    with pytest.raises(ParamError) as error:
        SensorSpec.from_model("camera", 80.0, noise_form="factor")
    assert error.value.name == "noise_form" and error.value.related == ("model",)
    with pytest.raises(ParamError, match=r"noise_form: must be one of factor, additive"):
        SensorSpec.from_model("lidar", 80.0, noise_form="pink")
