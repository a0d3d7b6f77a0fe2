"""agents/episode.py: how an episode ends, what it earns, and batch independence.

Cars are driven by networks whose steering is known exactly: a symmetric network with all
genes 0 outputs exactly 0 (straight ahead), and an unconstrained network whose first output
neuron has weights +1000 and second -1000 saturates both (tanh rounds to exactly +-1 in
float64), so it steers max_steer every tick, a fixed turn towards +y (down the screen).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from symnav.agents.episode import (
    MAX_TICKS,
    EpisodeParams,
    Outcome,
    Setup,
    Simulation,
    Trace,
    fitness,
    progress_measure,
)
from symnav.agents.network import NetworkSpec
from symnav.physics.sensors import SensorSpec
from symnav.physics.vehicle import VehicleParams, bicycle_step
from symnav.tracks.model import Goal, ParamError, Start, Track
from symnav.tracks.progress import progress_field

BEAMS = 5
SPEED = 4.0  # [px/tick], VehicleParams' default
FIELDS = ("fitness", "progress", "ticks", "collided", "success")

SYMMETRIC = NetworkSpec((BEAMS, 3, 2), "symmetric")
UNCONSTRAINED = NetworkSpec((BEAMS, 2), "unconstrained")  # bias-free
TURN = np.concatenate([np.full(BEAMS, 1000.0), np.full(BEAMS, -1000.0)])  # o1 - o2 == 1
STRAIGHT = np.zeros(UNCONSTRAINED.n_genes)


def _setup(track, network, sensor="basic", vehicle=None, **episode) -> Setup:
    return Setup(
        track=track,
        vehicle=vehicle or VehicleParams(),
        sensor=SensorSpec.from_model(sensor, track.lane_width, beams=BEAMS),
        network=network,
        episode=EpisodeParams(**episode),
    )


def _seeds(n: int, root: int = 0) -> list[np.random.SeedSequence]:
    return np.random.SeedSequence(root).spawn(n)


def _run(setup: Setup, genes, capacity: int | None = None, seeds=None):
    genes = np.atleast_2d(np.asarray(genes, dtype=float))
    sim = Simulation(setup, capacity or len(genes))
    trace = Trace()
    out = sim.run(genes, seeds or _seeds(len(genes)), trace=trace)
    return sim, out, trace


def _replay_turn(setup: Setup, ticks: int) -> np.ndarray:
    """States (ticks, 4) of a car steering max_steer every tick from the track's start."""
    start = setup.track.start
    state = np.array([[start.position[0], start.position[1], start.heading, 0.0]])
    delta = np.array([setup.vehicle.max_steer])
    rows = []
    for _ in range(ticks):
        state = bicycle_step(state, delta, setup.vehicle)
        rows.append(state[0])
    return np.array(rows)


def _assert_fitness(out: Outcome) -> None:
    expected = np.where(out.ticks > 0, out.progress**2 / np.maximum(out.ticks, 1), 0.0)
    np.testing.assert_array_equal(out.fitness, expected)
    np.testing.assert_array_equal(out.fitness, fitness(out.progress, out.ticks))


def _assert_same(a: Outcome, b: Outcome, i: int = 0, j: int = 0) -> None:
    for key in FIELDS:
        assert getattr(a, key)[i] == getattr(b, key)[j], key


@pytest.fixture
def room() -> Track:
    """An open 400 x 400 px room, no walls but the border; start in the middle."""
    return Track(
        name="room",
        size=(400.0, 400.0),
        start=Start((200.0, 200.0), 0.0),
        goal=Goal((360.0, 360.0), 20.0),
        walls=(),
        obstacles=(),
        lane_width=80.0,
    )


@pytest.fixture
def ell() -> Track:
    """An L-shaped 80 px lane: east from the start, then a right turn south to the goal."""
    return Track(
        name="ell",
        size=(300.0, 300.0),
        start=Start((40.0, 60.0), 0.0),
        goal=Goal((240.0, 260.0), 20.0),
        walls=(
            ((0.0, 20.0), (280.0, 20.0), (280.0, 300.0)),
            ((0.0, 100.0), (200.0, 100.0), (200.0, 300.0)),
        ),
        obstacles=(),
        lane_width=80.0,
    )


# ------------------------------------------------------------------------------- fitness


def test_fitness_is_distance_squared_over_ticks():
    got = fitness(np.array([3.0, 10.0, 0.0, 7.0]), np.array([2, 5, 4, 0]))
    np.testing.assert_array_equal(got, [4.5, 20.0, 0.0, 0.0])  # 0 ticks: 0, not inf/nan


def test_geodesic_measure_is_the_progress_field(corridor):
    params = EpisodeParams()
    measure, total = progress_measure(corridor, params)
    field = progress_field(corridor, params.progress_cell)
    assert total == field.total
    xs, ys = np.array([40.0, 120.0, 300.0]), np.array([60.0, 60.0, 50.0])
    np.testing.assert_array_equal(measure(xs, ys), field.progress(xs, ys))
    assert measure(np.array([40.0]), np.array([60.0]))[0] == 0.0


def test_batch_larger_than_capacity_is_refused(corridor):
    sim = Simulation(_setup(corridor, SYMMETRIC), 2)
    with pytest.raises(ValueError, match="capacity"):
        sim.run(np.zeros((3, SYMMETRIC.n_genes)), _seeds(3))


# ------------------------------------------------------------------- how an episode ends


def test_straight_car_reaches_the_goal_at_the_first_tick_inside(corridor):
    setup = _setup(corridor, SYMMETRIC)
    sim, out, trace = _run(setup, np.zeros(SYMMETRIC.n_genes))
    # x = 40 + 4 t exactly; the goal circle (centre 360, radius 20) is entered at x = 340.
    (sx, sy), (gx, _), r = corridor.start.position, corridor.goal.position, corridor.goal.radius
    first_inside = math.ceil((gx - r - sx) / SPEED)
    assert first_inside == 75
    assert out.ticks.tolist() == [first_inside]
    assert out.success.tolist() == [True] and out.collided.tolist() == [False]
    assert out.progress[0] == sim.total == progress_field(corridor, 5.0).total
    assert out.fitness[0] == sim.total**2 / first_inside
    _assert_fitness(out)
    states = np.array(trace.states)[:, 0]
    t = np.arange(1, first_inside + 1)
    np.testing.assert_array_equal(states[:, 0], sx + SPEED * t)
    np.testing.assert_array_equal(states[:, 1:], np.tile([sy, 0.0, 0.0], (first_inside, 1)))
    assert trace.progress[-1][0] == sim.total
    assert len(trace.states) == first_inside  # the episode stops when the last car is done


def test_car_steered_into_a_wall_keeps_the_progress_of_the_tick_before(corridor):
    setup = _setup(corridor, UNCONSTRAINED)
    sim, out, trace = _run(setup, TURN)
    assert out.collided.tolist() == [True] and out.success.tolist() == [False]
    hit = int(out.ticks[0])  # the colliding tick
    assert 1 < hit < 75
    states = np.array(trace.states)[:, 0]
    assert len(states) == hit
    np.testing.assert_array_equal(states, _replay_turn(setup, hit))
    np.testing.assert_array_equal(states[:, 3], setup.vehicle.max_steer)  # saturated turn
    assert states[-1, 1] > corridor.start.position[1]  # turned towards the lower wall (y = 100)
    x, y, heading = states[-1, :3]
    assert sim.world.touches_wall(x, y, heading)
    assert not sim.world.touches_wall(*states[-2, :3])
    progress = np.array(trace.progress)[:, 0]
    before = sim.progress(states[: hit - 1, 0], states[: hit - 1, 1])
    np.testing.assert_array_equal(progress[: hit - 1], before)
    assert progress[-1] == 0.0  # the colliding tick earns nothing...
    colliding = sim.progress(states[-1:, 0], states[-1:, 1])[0]
    assert colliding > before.max()  # ...although its pose is further along
    assert out.progress[0] == before.max() == before[-1]
    assert out.fitness[0] == before[-1] ** 2 / hit
    _assert_fitness(out)


def test_tick_cap_ends_the_episode_exactly(corridor):
    setup = _setup(corridor, SYMMETRIC, max_ticks=50)  # the goal needs 75 ticks
    calls = []
    sim = Simulation(setup, 1)
    out = sim.run(
        np.zeros((1, SYMMETRIC.n_genes)), _seeds(1), on_tick=lambda t, *a: calls.append(t)
    )
    assert out.ticks.tolist() == [50]
    assert calls == list(range(1, 51))
    assert out.collided.tolist() == [False] and out.success.tolist() == [False]
    x = corridor.start.position[0] + 50 * SPEED
    assert out.progress[0] == sim.progress(np.array([x]), np.array([60.0]))[0]
    assert out.progress[0] == pytest.approx(50 * SPEED, abs=5.0)
    _assert_fitness(out)


def test_stall_window_ends_a_circling_car(room):
    stall = 60
    setup = _setup(room, UNCONSTRAINED, max_ticks=2000, stall_ticks=stall)
    sim, out, trace = _run(setup, TURN)
    assert out.collided.tolist() == [False] and out.success.tolist() == [False]
    ticks = int(out.ticks[0])
    states = np.array(trace.states)[:, 0]
    assert len(states) == ticks < setup.episode.max_ticks
    np.testing.assert_array_equal(states, _replay_turn(setup, ticks))
    assert states[-1, 2] > 2 * math.pi  # more than one full lap: really circling
    progress = np.array(trace.progress)[:, 0]
    best = np.maximum.accumulate(progress)
    gains = np.flatnonzero(np.diff(np.concatenate([[0.0], best])) > 0) + 1  # ticks of new best
    last_gain = int(gains[-1])
    assert ticks == last_gain + stall
    assert out.progress[0] == best[-1] > 0.0
    _assert_fitness(out)


def test_motionless_car_stalls_after_exactly_the_window(room):
    setup = _setup(room, SYMMETRIC, vehicle=VehicleParams(speed=0.0), stall_ticks=37)
    _, out, trace = _run(setup, np.zeros(SYMMETRIC.n_genes))
    assert out.ticks.tolist() == [37]
    assert out.progress.tolist() == [0.0] and out.fitness.tolist() == [0.0]
    assert out.collided.tolist() == [False] and out.success.tolist() == [False]
    assert len(trace.states) == 37


def test_straight_progress_is_euclidean_distance_from_the_start(corridor):
    measure, total = progress_measure(corridor, EpisodeParams(progress="straight"))
    assert total == 320.0
    assert measure(np.array([43.0]), np.array([64.0]))[0] == 5.0

    capped = _setup(corridor, SYMMETRIC, max_ticks=30, progress="straight")
    _, out, _ = _run(capped, np.zeros(SYMMETRIC.n_genes))
    assert out.progress.tolist() == [120.0] and out.fitness.tolist() == [480.0]

    whole = _setup(corridor, SYMMETRIC, progress="straight")
    _, out, _ = _run(whole, np.zeros(SYMMETRIC.n_genes))
    assert out.success.tolist() == [True] and out.ticks.tolist() == [75]
    assert out.progress.tolist() == [320.0]

    turning = _setup(corridor, UNCONSTRAINED, progress="straight")
    _, out, trace = _run(turning, TURN)
    hit = int(out.ticks[0])
    assert out.collided.tolist() == [True]
    states = _replay_turn(turning, hit)
    sx, sy = corridor.start.position
    expected = np.hypot(states[: hit - 1, 0] - sx, states[: hit - 1, 1] - sy)
    np.testing.assert_array_equal(np.array(trace.progress)[: hit - 1, 0], expected)
    assert out.progress[0] == expected.max()
    _assert_fitness(out)


# ------------------------------------------------------------------------ batches of cars


def test_finished_car_leaves_the_active_set(corridor):
    setup = _setup(corridor, UNCONSTRAINED)
    sim = Simulation(setup, 2)
    rows = []

    def on_tick(tick, states, ranges, progress):
        rows.append((tick, states.copy(), ranges.copy(), progress.copy()))

    out = sim.run(np.stack([TURN, STRAIGHT]), _seeds(2), on_tick=on_tick)
    hit = int(out.ticks[0])
    assert out.collided.tolist() == [True, False] and out.success.tolist() == [False, True]
    assert out.ticks[1] == 75 and hit < 75
    assert [r[0] for r in rows] == list(range(1, 76))
    for tick, states, ranges, progress in rows:
        assert states.shape == (2, 4) and ranges.shape == (2, BEAMS) and progress.shape == (2,)
        assert np.isfinite(states[1]).all() and np.isfinite(ranges[1]).all()
        if tick <= hit:  # the colliding tick still reports the car's last pose
            assert np.isfinite(states[0]).all() and np.isfinite(ranges[0]).all()
        else:
            assert np.isnan(states[0]).all() and np.isnan(ranges[0]).all()
            assert np.isnan(progress[0])
    assert rows[hit - 1][3][0] == 0.0
    assert not sim.world.active.any()
    # Each car alone gives the same outcome.
    for i, genes in enumerate((TURN, STRAIGHT)):
        alone = Simulation(setup, 1).run(genes[None, :], _seeds(2)[i : i + 1])
        _assert_same(out, alone, i, 0)


def test_batch_equals_each_car_alone_with_noisy_lidar(ell):
    n = 10  # more than one pymunk shard (8 cars)
    setup = _setup(ell, SYMMETRIC, sensor="lidar", max_ticks=150, stall_ticks=40)
    genes = 3.0 * np.random.default_rng(3).uniform(-1, 1, (n, SYMMETRIC.n_genes))
    genes[1] = genes[0]  # same chromosome, other noise
    seeds = _seeds(n, root=11)
    sim, out, trace = _run(setup, genes, seeds=seeds)
    _assert_fitness(out)
    # A mixed batch: cars end at different ticks, some crash, some arrive.
    assert out.collided.any() and out.success.any() and len(set(out.ticks.tolist())) > 2
    assert out.progress[0] != out.progress[1]
    ranges = np.array(trace.ranges)
    assert not np.array_equal(ranges[0, 0], ranges[0, 1])  # the noise is per car
    lone = Simulation(setup, 1)
    for i in range(n):
        alone_trace = Trace()
        alone = lone.run(genes[i : i + 1], seeds[i : i + 1], trace=alone_trace)
        _assert_same(out, alone, i, 0)
        k = int(alone.ticks[0])
        np.testing.assert_array_equal(
            np.array(alone_trace.states)[:, 0], np.array(trace.states)[:k, i]
        )
        np.testing.assert_array_equal(np.array(alone_trace.ranges)[:, 0], ranges[:k, i])
    # The same car in a shuffled, smaller batch of a bigger world: still the same.
    order = [7, 2, 9, 0]
    part = sim.run(genes[order], [seeds[i] for i in order])
    for j, i in enumerate(order):
        _assert_same(out, part, i, j)


def test_the_default_tick_cap_is_three_times_the_shortest_paths_ticks():
    params = EpisodeParams()
    assert params.max_ticks is None and params.tick_cap_factor == 3.0
    assert params.tick_cap(1000.0, 4.0) == 750
    assert params.tick_cap(1001.0, 4.0) == 751  # rounded up
    assert params.tick_cap(0.0, 4.0) == 1
    assert params.tick_cap(1e12, 4.0) == MAX_TICKS
    assert EpisodeParams(max_ticks=10).tick_cap(1000.0, 4.0) == 10
    assert EpisodeParams(tick_cap_factor=1.5).tick_cap(1000.0, 4.0) == 375
    for bad in (0.5, 1001.0, float("nan"), True):
        with pytest.raises(ParamError) as err:
            EpisodeParams(tick_cap_factor=bad)
        assert err.value.name == "tick_cap_factor"


def test_a_long_track_is_not_cut_short_by_a_fixed_cap():
    """A 14,000 px corridor: driven straight it takes ~3,400 ticks, more than the old 3000."""
    length = 14_000.0
    track = Track(
        name="long",
        size=(length, 120.0),
        start=Start((40.0, 60.0), 0.0),
        goal=Goal((length - 40.0, 60.0), 20.0),
        walls=(((0.0, 20.0), (length, 20.0)), ((0.0, 100.0), (length, 100.0))),
        lane_width=80.0,
    )
    sensor = SensorSpec.from_model("basic", 80.0, beams=3)
    network = NetworkSpec((3, 2))
    genes = np.zeros((1, network.n_genes))  # outputs 0: straight ahead
    seeds = [np.random.SeedSequence(0)]
    auto = Simulation(Setup(track, VehicleParams(), sensor, network, EpisodeParams()), 1)
    assert auto.max_ticks == math.ceil(3.0 * auto.geodesic.total / 4.0)
    assert auto.run(genes, seeds).success[0]
    fixed = Setup(track, VehicleParams(), sensor, network, EpisodeParams(max_ticks=3000))
    capped = Simulation(fixed, 1).run(genes, seeds)
    assert not capped.success[0] and capped.ticks[0] == 3000 and not capped.collided[0]


def test_a_tick_clock_times_every_part_and_changes_nothing(corridor):
    """A simulation with a clock drives the same episode as one without; the clock has a
    positive time for every part of the tick."""
    from symnav.agents.episode import TICK_PARTS, TickClock

    setup = _setup(corridor, SYMMETRIC, sensor="lidar")  # (noisy: the draws must match too)
    genes = np.random.default_rng(0).uniform(-1, 1, (4, SYMMETRIC.n_genes))
    plain = Simulation(setup, 4).run(genes, _seeds(4))
    timed = Simulation(setup, 4)
    timed.clock = TickClock()
    outcome = timed.run(genes, _seeds(4))
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(outcome, name), getattr(plain, name))
    assert list(timed.clock.seconds) == list(TICK_PARTS)
    assert all(s > 0 for s in timed.clock.seconds.values())
