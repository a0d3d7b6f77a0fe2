"""One episode for a whole population at once, and the fitness.

All cars of a batch share one world and step together: sensors for every live car in one
call, one batched forward pass, one vehicle update, one pymunk step. A car that finishes
(collision, goal, stall or tick cap) leaves the active set. Each car's sensor noise comes
from its own generator, so a car's episode does not depend on which cars share its batch.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from symnav.agents.network import NetworkSpec, forward, subset
from symnav.physics.sensors import BeamNoise, SensorSpec, make_rangefinder
from symnav.physics.vehicle import VehicleParams, bicycle_step, front_centres, steering_from_outputs
from symnav.physics.world import World
from symnav.tracks.model import Track
from symnav.tracks.progress import progress_field, straight_progress


@dataclass(frozen=True)
class EpisodeParams:
    """When an episode ends and how its distance is measured."""

    max_ticks: int = 3000  # [ticks] tick cap
    stall_ticks: int = 150  # [ticks] end when best progress has not grown for this long
    progress: str = "geodesic"  # 'geodesic' (around walls) or 'straight' (from the start)
    progress_cell: float = 5.0  # [px] grid cell of the geodesic field


@dataclass(frozen=True)
class Setup:
    """Everything needed to build a simulation; small and picklable (sent to workers once)."""

    track: Track
    vehicle: VehicleParams
    sensor: SensorSpec
    network: NetworkSpec
    episode: EpisodeParams
    backend: str = "pymunk"


@dataclass
class Outcome:
    """Per-car results of one episode, arrays of shape (cars,)."""

    fitness: np.ndarray  # [px^2/tick] distance^2 / time
    progress: np.ndarray  # [px] best distance along the track before the episode ended
    ticks: np.ndarray  # [ticks] survived
    collided: np.ndarray  # bool
    success: np.ndarray  # bool: reached the goal without touching anything


TickCallback = Callable[[int, np.ndarray, np.ndarray, np.ndarray], None]
"""`on_tick(tick, states (cars, 4), ranges (cars, beams) [px], progress (cars,) [px])`."""


@dataclass
class Trace:
    """Tick-by-tick record of the cars of an episode (for video, plots and the viewer)."""

    states: list[np.ndarray] = field(default_factory=list)  # per tick (cars, 4), NaN when done
    ranges: list[np.ndarray] = field(default_factory=list)  # per tick (cars, beams) [px]
    progress: list[np.ndarray] = field(default_factory=list)  # per tick (cars,) [px]


def fitness(distance: np.ndarray, ticks: np.ndarray) -> np.ndarray:
    """The paper's fitness distance^2 / time [px^2/tick]; 0 for a car that never moved."""
    ticks = np.asarray(ticks, dtype=float)
    return np.where(ticks > 0, np.square(distance) / np.maximum(ticks, 1.0), 0.0)


def progress_measure(track: Track, params: EpisodeParams):
    """`(progress(x, y) -> px, total px)`: how far along the track positions are."""
    if params.progress == "geodesic":
        field_ = progress_field(track, params.progress_cell)
        return field_.progress, field_.total
    total = float(np.hypot(*np.subtract(track.goal.position, track.start.position)))
    return (lambda x, y: straight_progress(track, x, y)), total


class Simulation:
    """A world built once, then any number of episodes for batches of chromosomes."""

    def __init__(self, setup: Setup, capacity: int):
        self.setup = setup
        self.capacity = capacity
        self.world = World(setup.track, capacity, setup.vehicle)
        self.rangefinder = make_rangefinder(self.world, setup.sensor, setup.backend)
        self.progress, self.total = progress_measure(setup.track, setup.episode)
        start = setup.track.start
        self.start_state = np.array([start.position[0], start.position[1], start.heading, 0.0])

    def run(
        self,
        genes: np.ndarray,
        seeds: list[np.random.SeedSequence],
        trace: Trace | None = None,
        on_tick: TickCallback | None = None,
    ) -> Outcome:
        """Drive one episode for each chromosome (row of `genes`) and return per-car outcomes.

        `on_tick`, when given, is called after every tick with the rows a `Trace` would get:
        the new states, the ranges the cars steered by (measured before the step) and the
        progress, NaN for cars already done. It must not modify the arrays.
        """
        n = len(genes)
        if n > self.capacity:
            raise ValueError(f"batch of {n} cars exceeds the world's capacity {self.capacity}")
        setup, params = self.setup, self.setup.vehicle
        weights = setup.network.expand(np.atleast_2d(genes))
        noise = BeamNoise(setup.sensor, [np.random.default_rng(s) for s in seeds])
        goal = setup.track.goal
        inv_range = 1.0 / setup.sensor.max_range

        states = np.tile(self.start_state, (n, 1))
        self.world.reset(states, n)
        best = np.zeros(n)
        last_gain = np.zeros(n, dtype=np.int64)
        ticks = np.zeros(n, dtype=np.int64)
        collided = np.zeros(n, dtype=bool)
        success = np.zeros(n, dtype=bool)
        active = np.arange(n)
        live_weights = weights

        for tick in range(1, setup.episode.max_ticks + 1):
            if active.size == 0:
                break
            current = states[active]
            ranges = noise.apply(
                self.rangefinder.measure(front_centres(current, params), current[:, 2]), active
            )
            outputs = forward(live_weights, ranges * inv_range)
            new = bicycle_step(current, steering_from_outputs(outputs, params.max_steer), params)
            hit = self.world.step(new, active)
            states[active] = new
            ticks[active] = tick

            at_goal = goal.contains(new[:, 0], new[:, 1]) & ~hit
            # The pose of a colliding tick is inside a wall: it earns no progress ("distance
            # before the first collision"), and a thin wall's far side is never counted.
            now = np.where(at_goal, self.total, self.progress(new[:, 0], new[:, 1]))
            now[hit] = 0.0
            gained = now > best[active]
            best[active] = np.maximum(best[active], now)
            last_gain[active[gained]] = tick
            stalled = tick - last_gain[active] >= setup.episode.stall_ticks
            if trace is not None or on_tick is not None:
                full = np.full((n, 4), np.nan)
                full[active] = new
                rng_full = np.full((n, ranges.shape[1]), np.nan)
                rng_full[active] = ranges
                prog_full = np.full(n, np.nan)
                prog_full[active] = now
                if trace is not None:
                    trace.states.append(full)
                    trace.ranges.append(rng_full)
                    trace.progress.append(prog_full)
                if on_tick is not None:
                    on_tick(tick, full, rng_full, prog_full)

            collided[active[hit]] = True
            success[active[at_goal]] = True
            done = hit | at_goal | stalled
            if done.any():
                self.world.deactivate(active[done])
                active = active[~done]
                live_weights = subset(weights, active)

        return Outcome(
            fitness=fitness(best, ticks),
            progress=best,
            ticks=ticks,
            collided=collided,
            success=success,
        )
