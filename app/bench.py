"""`symnav bench`: how fast the sensor paths, whole ticks and whole generations are.

Everything is measured in one run on the same random legal poses: rays/s of the naive
per-beam `segment_query_first` loop (the baseline), the default pymunk path and the batched
kernel, with their largest difference from the baseline; car-ticks/s of whole ticks (sense,
forward pass, vehicle update, pymunk step) with each path; the seconds of one generation
(the seeded initial population) with one worker and with all; a worker's peak memory;
env-steps/s of the Gymnasium environments; frames/s of recording (`record_fps`).
The best of several repeats is reported, since other load on the machine only slows runs.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from symnav.agents.episode import Simulation, TickClock
from symnav.agents.evaluate import ProcessEvaluator, SerialEvaluator, default_workers
from symnav.agents.seeding import ga_rng, individual_seeds
from symnav.app.setup.build import build_setup, load_track
from symnav.app.setup.config import Override, load_config, optimizer_of, vehicle_params
from symnav.app.setup.sections import MAX_WORKERS
from symnav.physics.sensors import PymunkRangefinder, SensorSpec, make_rangefinder, naive_measure
from symnav.physics.vehicle import VehicleParams, front_centres
from symnav.physics.world import World
from symnav.tracks.builtin import DEFAULT_TRACK
from symnav.tracks.model import ParamError, Track


def legal_poses(track: Track, world: World, n: int, rng: np.random.Generator) -> np.ndarray:
    """`n` random poses (x, y, heading) [px, rad] whose car box touches nothing."""
    poses: list[tuple[float, float, float]] = []
    w, h = track.size
    for _ in range(1000 * n):
        x, y, heading = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(-np.pi, np.pi)
        if not world.touches_wall(x, y, heading):
            poses.append((x, y, heading))
            if len(poses) == n:
                return np.array(poses)
    raise RuntimeError(f"could not place {n} cars on {track.name}")


def _best_rate(count: int, call, repeats: int) -> float:
    call()  # warm-up (JIT, caches)
    best = min(_timed(call) for _ in range(repeats))
    return count / best


def _timed(call) -> float:
    started = time.perf_counter()
    call()
    return time.perf_counter() - started


def ray_rates(track: Track, cars: int, beams: int, repeats: int, seed: int) -> dict:
    vehicle = VehicleParams()
    world = World(track, cars, vehicle)
    spec = SensorSpec.from_model("basic", track.lane_width, beams=beams)
    poses = legal_poses(track, world, cars, np.random.default_rng(seed))
    world.reset(np.column_stack([poses, np.zeros(cars)]))  # the cars stand where they sense
    states = np.column_stack([poses, np.zeros(cars)])
    origins, headings = front_centres(states, vehicle), poses[:, 2]
    lean, batched = PymunkRangefinder(world, spec), make_rangefinder(world, spec, "batched")
    reference = naive_measure(world.space, origins, headings, spec)
    rays = cars * beams
    return {
        "rays_per_s": {
            "naive": _best_rate(
                rays,
                lambda: naive_measure(world.space, origins, headings, spec),
                max(2, repeats // 4),
            ),
            "pymunk": _best_rate(rays, lambda: lean.measure(origins, headings), repeats),
            "batched": _best_rate(rays, lambda: batched.measure(origins, headings), repeats),
        },
        "max_abs_diff_px": {
            "pymunk": float(np.max(np.abs(lean.measure(origins, headings) - reference))),
            "batched": float(np.max(np.abs(batched.measure(origins, headings) - reference))),
        },
    }


def _generation(config_overrides: list[str], track_name: str):
    config = load_config(
        None, [Override("track", "name", track_name, "--track"), *config_overrides]
    )
    setup = build_setup(config, load_track(config.track.name, vehicle_params(config)))
    optimizer = optimizer_of(config)
    n_genes = setup.network.n_genes
    population = optimizer.ask(optimizer.initialize(ga_rng(config.run.seed, 0), n_genes))
    seeds = individual_seeds(config.run.seed, 1, len(population))
    return setup, population, seeds


RECORD_EPISODES = 20
"""Episodes `record_fps` films: the first chromosomes of the track's seeded initial population."""


def record_rate(
    repeats: int, out_dir: Path, track_name: str = DEFAULT_TRACK, episodes: int = RECORD_EPISODES
) -> dict:
    """Frames/s of `symnav record`'s pipeline (simulate, draw, convert, encode H.264) filming
    `episodes` episodes of the track's seeded initial population at the track's own size into
    one MP4 in `out_dir` without held frames; the best of `repeats`, with the file's size."""
    from symnav.app.media import record

    setup, population, seeds = _generation([], track_name)
    items = [(1, population[i], seeds[i]) for i in range(min(episodes, len(population)))]
    out = out_dir / "symnav-bench.mp4"
    best = None
    try:
        for _ in range(repeats + 1):  # (the first warms the kernels and the font)
            summary = record.record_episodes(setup, items, out, hold=0.0)
            if best is None or summary.seconds < best.seconds:
                best = summary
        size = out.stat().st_size
    finally:
        out.unlink(missing_ok=True)
    return {
        "record_fps": best.frames / best.seconds,
        "record_frames": best.frames,
        "record_size": list(best.size),
        "record_mb": size / 1e6,
    }


def tick_rates(track_name: str, cars: int, beams: int, repeats: int) -> dict:
    """Car-ticks/s of whole episodes of the seeded initial population, per sensor path."""
    rates = {}
    for backend in ("pymunk", "batched"):
        settings = [
            f"ga.population={cars}",
            f"ga.tournament_size={min(10, cars)}",
            f"sensor.beams={beams}",
            f"sensor.backend={backend}",
        ]
        setup, population, seeds = _generation(settings, track_name)
        simulation = Simulation(setup, cars)
        car_ticks = int(simulation.run(population, seeds).ticks.sum())
        rates[backend] = _best_rate(
            car_ticks, lambda s=simulation, p=population, q=seeds: s.run(p, q), repeats
        )
    return rates


def tick_parts(track_name: str, cars: int, beams: int) -> dict:
    """Per sensor path, the microseconds a car-tick spends in each part of the tick
    (agents/episode.py TICK_PARTS), from one timed episode of the seeded initial population;
    "total" is their sum, which the clock's own reads make a little larger than a plain run."""
    parts = {}
    for backend in ("pymunk", "batched"):
        settings = [f"ga.population={cars}", f"ga.tournament_size={min(10, cars)}",
                    f"sensor.beams={beams}", f"sensor.backend={backend}"]  # fmt: skip
        setup, population, seeds = _generation(settings, track_name)
        simulation = Simulation(setup, cars)
        simulation.run(population, seeds)  # kernels compiled, caches warm
        simulation.clock = clock = TickClock()
        car_ticks = int(simulation.run(population, seeds).ticks.sum())
        micro = {part: 1e6 * s / car_ticks for part, s in clock.seconds.items()}
        parts[backend] = {**micro, "total": sum(micro.values())}
    return parts


def generation_seconds(track_name: str, workers: int, repeats: int, backend: str) -> dict:
    setup, population, seeds = _generation([f"sensor.backend={backend}"], track_name)
    serial = SerialEvaluator(setup, len(population))
    one = min(_timed(lambda: serial.evaluate(population, seeds)) for _ in range(repeats))
    started = time.perf_counter()
    pool = ProcessEvaluator(setup, len(population), workers)
    pool.evaluate(population, seeds)  # workers up, worlds built, kernels compiled
    start_up = time.perf_counter() - started
    try:
        many = min(_timed(lambda: pool.evaluate(population, seeds)) for _ in range(repeats))
    finally:
        pool.close()
    return {
        "generation_s": {"one_worker": one, "all_workers": many},
        "workers": workers,
        "pool_start_s": start_up,
        "worker_peak_rss_mb": children_peak_rss_mb(),
    }


def children_peak_rss_mb() -> float | None:
    """Peak resident memory of the largest finished child process [MB]; None where the
    platform cannot tell (Windows has no `resource` module)."""
    try:
        import resource
    except ImportError:
        return None
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0  # B or kB


MAX_CARS = 10_000  # the ray arrays of 10 k cars x 1000 beams hold ~80 MB each
MAX_REPEATS = 1000
MAX_RAYS = 1_000_000  # cars x beams of one measurement: bounds its arrays and its time


ENV_CARS = 256  # environments of the env-steps/s figures (the Gymnasium issue's N)


def env_step_rates(track_name: str, backend: str, n: int = ENV_CARS, seed: int = 0) -> dict:
    """Environment steps/s of symnav/Track-v0 with random actions: one environment, Gymnasium's
    SyncVectorEnv over `n` of them, and the native vector environment of `n` cars in one
    world (each after one warm-up step; steps of ended episodes, autoresets, count)."""
    import gymnasium

    from symnav.app.gym_env import ENV_ID, TrackEnv

    overrides = [f"sensor.backend={backend}"]
    rng = np.random.default_rng(seed)

    def vector_rate(env, steps: int) -> float:
        env.reset(seed=seed)
        actions = rng.uniform(-1, 1, (steps + 1, n, 1)).astype(np.float32)
        env.step(actions[0])
        started = time.perf_counter()
        for action in actions[1:]:
            env.step(action)
        return n * steps / (time.perf_counter() - started)

    single = TrackEnv(track_name, overrides=overrides)
    single.reset(seed=seed)
    actions = rng.uniform(-1, 1, (2000, 1)).astype(np.float32)
    started = time.perf_counter()
    for action in actions:
        if any(single.step(action)[2:4]):
            single.reset()
    one = len(actions) / (time.perf_counter() - started)
    sync = gymnasium.vector.SyncVectorEnv(
        [lambda: TrackEnv(track_name, overrides=overrides) for _ in range(n)]
    )
    native = gymnasium.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", track=track_name,
        overrides=overrides,
    )  # fmt: skip
    return {
        "single": one,
        "sync_vector": vector_rate(sync, 10),
        "native_vector": vector_rate(native, 100),
    }


def measure(
    track_name: str = DEFAULT_TRACK,
    *,
    cars: int = 200,
    beams: int = 25,
    workers: int = 0,
    backend: str = "pymunk",
    repeats: int = 20,
    seed: int = 0,
) -> dict:
    """Every figure of `symnav bench` as one dict (its --json output); ParamError names an
    argument out of its bounds (the sensor's own bound the beams)."""
    for name, value, most in (
        ("cars", cars, MAX_CARS),
        ("repeats", repeats, MAX_REPEATS),
        ("workers", workers, MAX_WORKERS),
    ):
        least = {"workers": 0, "cars": 2}.get(name, 1)  # (a population of cars: at least 2)
        if not least <= value <= most:
            raise ParamError(name, f"must be between {least} and {most} (got {value})")
    SensorSpec.from_model("basic", 80.0, beams=beams)  # the sensor's rules judge the beams
    if cars * beams > MAX_RAYS:
        raise ParamError("cars", f"cars x beams must be <= {MAX_RAYS} (got {cars} x {beams})")
    track = load_track(track_name, VehicleParams())
    result = {
        "track": track.name,
        "segments": int(len(track.segments())),
        "cars": cars,
        "beams": beams,
    }
    result.update(ray_rates(track, cars, beams, repeats, seed))
    result["car_ticks_per_s"] = tick_rates(track_name, cars, beams, max(1, repeats // 4))
    result["tick_parts_us"] = tick_parts(track_name, cars, beams)
    result.update(generation_seconds(track_name, workers or default_workers(), 7, backend))
    result["env_steps_per_s"] = env_step_rates(track_name, backend)
    with tempfile.TemporaryDirectory(prefix="symnav-bench-") as folder:
        result.update(record_rate(max(1, min(3, repeats // 4)), Path(folder), track_name))
    result["backend"] = backend
    return result


def print_report(r: dict) -> None:
    """The figures of `measure` for people."""
    print(f"{r['track']}: {r['segments']} segments, {r['cars']} cars x {r['beams']} beams")
    for name, rate in r["rays_per_s"].items():
        diff = r["max_abs_diff_px"].get(name)
        extra = f"  (max |diff| from naive {diff:.3g} px)" if diff is not None else ""
        print(f"  rays/s {name:>8}: {rate / 1e6:8.2f} M{extra}")
    for name, rate in r["car_ticks_per_s"].items():
        print(f"  car-ticks/s {name:>8}: {rate / 1e3:8.1f} k")
    for name, parts in r["tick_parts_us"].items():
        shown = ", ".join(f"{part} {us:.2f}" for part, us in parts.items() if part != "total")
        print(f"  a car-tick {name:>9}: {parts['total']:.2f} us = {shown}")
    for name, rate in r["env_steps_per_s"].items():
        print(f"  env-steps/s {name:>13}: {rate / 1e3:8.1f} k  ({ENV_CARS} envs for the vectors)")
    width, height = r["record_size"]
    print(
        f"  record: {r['record_fps']:.0f} frames/s at {width}x{height} "
        f"({r['record_frames']} frames, {r['record_mb']:.1f} MB)"
    )
    g = r["generation_s"]
    rss = r["worker_peak_rss_mb"]
    print(
        f"  {r['track']} generation ({r['backend']}): {g['one_worker']:.3f} s on 1 worker, "
        f"{g['all_workers']:.3f} s on {r['workers']} ({g['one_worker'] / g['all_workers']:.2f}x); "
        f"pool start {r['pool_start_s']:.2f} s; worker peak RSS "
        + ("unavailable here" if rss is None else f"{rss:.0f} MB")
    )
