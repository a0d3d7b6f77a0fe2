"""The compiled tick (agents/compiled_tick.py) against the NumPy tick: identical values.

Every comparison is exact (np.array_equal, NaN never arises): the compiled path repeats the
NumPy path's floating-point operations in their order, so no summation order changes and no
tolerance is needed.
"""

from __future__ import annotations

import numpy as np
import pytest

from symnav.agents import compiled_tick
from symnav.agents.episode import EpisodeParams, Setup, Simulation, TickClock, Trace
from symnav.agents.network import NetworkSpec
from symnav.physics.sensors import SensorSpec
from symnav.physics.vehicle import VehicleParams
from symnav.tracks import track_file
from symnav.tracks.generate import generate
from symnav.tracks.model import Track

pytestmark = pytest.mark.skipif(
    not compiled_tick.available(), reason="NumPy's AVX-512 loops: the compiled tick is off here"
)

TICK_FIELDS = ("cars", "ranges", "steering", "states", "progress", "collided", "reached",
               "stalled", "capped")  # fmt: skip
OUTCOME_FIELDS = ("fitness", "progress", "ticks", "collided", "success")

CONFIGS = {
    "symmetric": dict(),
    "symmetric-lidar": dict(model="lidar"),
    "unconstrained-bias-additive": dict(model="radar_medium", kind="unconstrained", bias=True),
    "unconstrained-camera": dict(model="camera", kind="unconstrained"),
    "gradient-bearing-lidar": dict(bearing="gradient", model="lidar"),
    "route-bearing-bias": dict(bearing="route", kind="unconstrained", bias=True, gain=2.5),
    "straight-radar-long": dict(progress="straight", model="radar_long"),
}


def _setup(
    track: Track, model: str = "basic", beams: int = 9, kind: str = "symmetric",
    bias: bool = False, bearing: str | None = None, gain: float = 1.0, **episode,
) -> Setup:  # fmt: skip
    sensor = SensorSpec.from_model(
        model, track.lane_width, beams=beams, goal_bearing=bearing is not None,
        bearing=bearing or "gradient", bearing_gain=gain,
    )  # fmt: skip
    network = NetworkSpec((sensor.inputs, 8, 2), kind, bias=bias, odd_inputs=sensor.inputs - beams)
    return Setup(track, VehicleParams(), sensor, network, EpisodeParams(**episode), "batched")


def _track(name: str) -> Track:
    return generate(int(name[3:])) if name.startswith("gen") else track_file.load(name)


def _genes(setup: Setup, n: int, seed: int) -> tuple[np.ndarray, list]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (n, setup.network.n_genes)), np.random.SeedSequence(seed).spawn(n)


def _assert_ticks_equal(setup: Setup, n: int, seed: int, reference: Setup | None = None) -> int:
    """Tick the same batch by the compiled path and the NumPy tick of `reference` (default:
    `setup`'s own, not compiled) until done; every Tick field equal. Returns ticks."""
    genes, seeds = _genes(setup, n, seed)
    numpy_sim = Simulation(reference or setup, n, compiled=False)
    compiled_sim = Simulation(setup, n)
    assert compiled_sim.compiled and not numpy_sim.compiled
    a, b = numpy_sim.begin(genes, seeds), compiled_sim.begin(genes, seeds)
    ticks = 0
    while not a.done:
        ta, tb = numpy_sim.tick(a), compiled_sim.tick(b)
        for name in TICK_FIELDS:
            assert np.array_equal(getattr(ta, name), getattr(tb, name)), (ticks, name)
        np.testing.assert_array_equal(a.active, b.active)
        ticks += 1
    assert b.done
    for name in OUTCOME_FIELDS:
        assert np.array_equal(getattr(a.outcome(), name), getattr(b.outcome(), name)), name
    return ticks


CASES = [(f"map{i}", list(CONFIGS)[i % len(CONFIGS)]) for i in range(1, 11)]
CASES += [("gen2", "symmetric-lidar"), ("gen5", "route-bearing-bias"), ("gen8", "symmetric")]
CASES += [("map6", config) for config in CONFIGS]


@pytest.mark.parametrize(("name", "config"), CASES)
def test_the_compiled_tick_gives_the_numpy_ticks_values_tick_for_tick(name, config) -> None:
    setup = _setup(_track(name), max_ticks=250, **CONFIGS[config])
    assert _assert_ticks_equal(setup, n=16, seed=7) > 20


@pytest.mark.parametrize("name", ["map1", "map6", "map9", "gen3"])
@pytest.mark.parametrize("config", list(CONFIGS))
def test_whole_runs_give_the_same_outcomes(name: str, config: str) -> None:
    """Simulation.run: the NumPy ticks, the compiled episode loop (twice, the walls' state
    carried over from one episode to the next) and the compiled ticks with a Trace."""
    setup = _setup(_track(name), max_ticks=400, **CONFIGS[config])
    genes, seeds = _genes(setup, 30, seed=11)
    expected, expected_trace = Simulation(setup, 30, compiled=False), Trace()
    want = expected.run(genes, seeds, trace=expected_trace)
    compiled = Simulation(setup, 30)
    for got in (compiled.run(genes, seeds), compiled.run(genes, seeds)):
        for field in OUTCOME_FIELDS:
            assert np.array_equal(getattr(got, field), getattr(want, field)), field
    trace = Trace()
    traced = compiled.run(genes, seeds, trace=trace)
    np.testing.assert_array_equal(traced.fitness, want.fitness)
    for part in ("states", "ranges", "progress"):
        assert len(getattr(trace, part)) == len(getattr(expected_trace, part))
        for got_row, want_row in zip(getattr(trace, part), getattr(expected_trace, part)):
            assert np.array_equal(got_row, want_row, equal_nan=True), part


def test_a_larger_population_with_the_default_sensor() -> None:
    """The bench's shape: 25 beams, the symmetric 25-8-2 network, many cars."""
    setup = _setup(track_file.load("map6"), beams=25)
    genes, seeds = _genes(setup, 120, seed=0)
    want = Simulation(setup, 120, compiled=False).run(genes, seeds)
    got = Simulation(setup, 120).run(genes, seeds)
    for field in OUTCOME_FIELDS:
        assert np.array_equal(getattr(got, field), getattr(want, field)), field


def test_given_readings_and_steering_restarts_and_a_clock(rng: np.random.Generator) -> None:
    """A vector environment's use: sense, then tick with the readings and chosen steering,
    cars started again mid-episode; and ticks timed by a TickClock. Same values."""
    setup = _setup(track_file.load("map3"), model="lidar", max_ticks=120)
    genes, seeds = _genes(setup, 6, seed=2)
    sims = Simulation(setup, 6, compiled=False), Simulation(setup, 6)
    sims[1].clock = TickClock()
    episodes = [sim.begin(genes, seeds) for sim in sims]
    restarts = np.random.SeedSequence(99).spawn(200)
    for t in range(150):
        steering = rng.uniform(-1.0, 1.0, episodes[0].active.size) if t % 3 else None
        ticks = []
        for sim, episode in zip(sims, episodes):
            readings = sim.sense(episode)
            ticks.append(sim.tick(episode, ranges=readings, steering=steering))
        for name in TICK_FIELDS:
            assert np.array_equal(getattr(ticks[0], name), getattr(ticks[1], name)), (t, name)
        ended = ticks[0].cars[ticks[0].ended]
        if ended.size:
            fresh = [restarts.pop() for _ in ended]
            for sim, episode in zip(sims, episodes):
                sim.restart(episode, ended, fresh)
    assert sum(sims[1].clock.seconds.values()) > 0.0


def test_the_batched_backend_is_compiled_by_default_and_the_pymunk_one_never() -> None:
    track = track_file.load("map1")
    batched = _setup(track)
    assert Simulation(batched, 2).compiled
    assert not Simulation(batched, 2, compiled=False).compiled
    pymunk = Setup(batched.track, batched.vehicle, batched.sensor, batched.network,
                   batched.episode)  # fmt: skip
    assert not Simulation(pymunk, 2).compiled
    with pytest.raises(ValueError, match="needs the batched backend"):
        Simulation(pymunk, 2, compiled=True)


def test_non_finite_genes_are_refused_by_name_on_either_tick() -> None:
    setup = _setup(track_file.load("map1"))
    genes, seeds = _genes(setup, 3, seed=0)
    genes[1, 4] = np.nan
    for compiled in (False, True):
        sim = Simulation(setup, 3, compiled=compiled)
        with pytest.raises(ValueError, match=r"^genes must be finite \(got nan at \[1, 4\]\)$"):
            sim.run(genes, seeds)
        with pytest.raises(TypeError, match=r"^genes must be an array of numbers \(got str\)$"):
            sim.run("x", seeds)


@pytest.mark.parametrize("name", [*(f"map{i}" for i in range(1, 11)), "gen3", "gen11"])
def test_the_compiled_tick_equals_the_pymunk_reference(name: str) -> None:
    """The batched backend's compiled tick against the pymunk backend (pymunk's segment
    queries for the beams, pymunk's step for the walls), tick for tick, with noise."""
    import dataclasses

    batched = _setup(_track(name), model="lidar")
    reference = dataclasses.replace(batched, backend="pymunk")
    assert _assert_ticks_equal(batched, 24, 5, reference) > 10
