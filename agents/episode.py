"""One episode for a whole population at once, and the fitness.

All cars of a batch share one world and step together: sensors for every live car in one
call, one batched forward pass, one vehicle update, one pymunk step. A car that finishes
(collision, goal, stall or tick cap) leaves the active set. Each car's sensor noise comes
from its own generator, so a car's episode does not depend on which cars share its batch.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from symnav.agents.bookkeeping import account_kernel
from symnav.agents.network import NetworkSpec, Weights, forward, subset
from symnav.physics.sensors import BeamNoise, SensorSpec, make_rangefinder
from symnav.physics.vehicle import VehicleParams, bicycle_step, front_centres, steering_from_outputs
from symnav.physics.world import World
from symnav.tracks.infra import signals
from symnav.tracks.model import ParamError, Track
from symnav.tracks.progress import (
    DEFAULT_CELL,
    MAX_CELL,
    MIN_CELL,
    progress_field,
    straight_progress,
)
from symnav.tracks.route import route_field

if TYPE_CHECKING:
    from symnav.physics.wall_contact import WallContacts

PROGRESS_KINDS = ("geodesic", "straight")
"""How an episode's distance is measured: around walls and obstacles, or from the start."""


MAX_TICKS = 1_000_000
"""Bound of max_ticks and stall_ticks: a replay keeps every tick (~250 MB for 25 beams)."""

DEFAULT_TICK_CAP_FACTOR = 3.0
"""The default tick cap is this many times the ticks the shortest path takes (see
`EpisodeParams.tick_cap`): the successful best cars of docs/reports/paper's exp1 (map1-map9,
both networks, seeds 0-4) needed 1.00-1.12 of them."""
MAX_TICK_CAP_FACTOR = 1000.0


@dataclass(frozen=True)
class EpisodeParams:
    """When an episode ends and how its distance is measured."""

    max_ticks: int | None = None  # [ticks] tick cap; None: tick_cap_factor x the shortest path
    stall_ticks: int = 150  # [ticks] end when best progress has not grown for this long
    progress: str = "geodesic"  # one of PROGRESS_KINDS
    progress_cell: float = DEFAULT_CELL  # [px] grid cell of the geodesic field
    tick_cap_factor: float = DEFAULT_TICK_CAP_FACTOR  # [1] the cap when max_ticks is None

    def __post_init__(self) -> None:
        for name in ("max_ticks", "stall_ticks"):
            value = getattr(self, name)
            if value is None and name == "max_ticks":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ParamError(name, f"must be a whole number (got {value!r})")
            if not 1 <= value <= MAX_TICKS:
                raise ParamError(name, f"must be between 1 and {MAX_TICKS} (got {value!r})")
        if self.progress not in PROGRESS_KINDS:
            kinds = ", ".join(PROGRESS_KINDS)
            raise ParamError("progress", f"must be one of {kinds} (got {self.progress!r})")
        factor = self.tick_cap_factor
        if isinstance(factor, bool) or not isinstance(factor, (int, float, np.number)):
            raise ParamError("tick_cap_factor", f"must be a number (got {factor!r})")
        if not 1.0 <= factor <= MAX_TICK_CAP_FACTOR:
            raise ParamError(
                "tick_cap_factor",
                f"must be between 1 and {MAX_TICK_CAP_FACTOR:g} (got {factor!r})",
            )
        cell = self.progress_cell
        if isinstance(cell, bool) or not isinstance(cell, (int, float, np.number)):
            raise ParamError("progress_cell", f"must be a number (got {cell!r})")
        if not MIN_CELL <= cell <= MAX_CELL:
            raise ParamError(
                "progress_cell", f"must be between {MIN_CELL:g} and {MAX_CELL:g} px (got {cell!r})"
            )

    def tick_cap(self, path_length: float, step: float) -> int:
        """[ticks] The episode's tick cap on a track whose shortest path from start to goal is
        `path_length` [px], for a car covering `step` [px] a tick: `max_ticks` when set, else
        ceil(tick_cap_factor x path_length / step), within 1..MAX_TICKS.

        A fixed cap cuts long tracks short and lets short ones run long; one relative to the
        shortest path judges every track alike.
        """
        if self.max_ticks is not None:
            return int(self.max_ticks)
        if step <= 0 or not math.isfinite(path_length / step):
            return MAX_TICKS
        return int(min(MAX_TICKS, max(1, math.ceil(self.tick_cap_factor * path_length / step))))


@dataclass(frozen=True)
class Setup:
    """Everything needed to build a simulation; small and picklable (sent to workers once)."""

    track: Track
    vehicle: VehicleParams
    sensor: SensorSpec
    network: NetworkSpec
    episode: EpisodeParams
    backend: str = "pymunk"

    def __post_init__(self) -> None:
        inputs, odd = self.sensor.inputs, int(self.sensor.goal_bearing)
        if self.network.layers[0] != inputs or self.network.odd_inputs != odd:
            raise ValueError(
                f"the sensor gives {inputs} inputs ({odd} odd), the network takes "
                f"{self.network.layers[0]} ({self.network.odd_inputs} odd)"
            )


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


TICK_PARTS = ("sense", "network", "vehicle", "collision", "bookkeeping")
"""The parts of a tick, in order, as `TickClock` times them."""


class TickClock:
    """Wall time spent in each part of `Simulation.tick` (TICK_PARTS), summed over the ticks
    of a simulation whose `clock` it is (`symnav bench`); None there costs one test a part."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(TICK_PARTS, 0.0)
        self._last = 0.0

    def start(self) -> None:
        self._last = time.perf_counter()

    def lap(self, part: str) -> None:
        now = time.perf_counter()
        self.seconds[part] += now - self._last
        self._last = now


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


@dataclass
class Episode:
    """The running state of one episode of a batch of cars (arrays over the batch's n cars).

    Made by `Simulation.begin`, advanced by `Simulation.tick`; `active` holds the indices of
    the cars still driving.
    """

    weights: Weights  # every car's network weights
    noise: BeamNoise
    states: np.ndarray  # (n, 4) [x px, y px, heading rad, steer rad]
    best: np.ndarray  # (n,) [px] best progress so far
    last_gain: np.ndarray  # (n,) [ticks] tick of the last progress gain
    ticks: np.ndarray  # (n,) [ticks] survived
    collided: np.ndarray  # (n,) bool
    success: np.ndarray  # (n,) bool
    active: np.ndarray  # indices of the cars still driving
    live_weights: Weights | None  # the active cars' weights; None: taken when next needed
    tick: int = 0  # ticks done

    @property
    def done(self) -> bool:
        return self.active.size == 0

    def outcome(self) -> Outcome:
        return Outcome(
            fitness=fitness(self.best, self.ticks),
            progress=self.best.copy(),
            ticks=self.ticks.copy(),
            collided=self.collided.copy(),
            success=self.success.copy(),
        )


def _compiled_available() -> bool:
    """Whether the compiled tick gives the NumPy tick's values here (compiled_tick.available)."""
    from symnav.agents.compiled_tick import available

    return available()


@dataclass
class Tick:
    """What one tick did to the cars that were active at its start (rows = `cars`)."""

    cars: np.ndarray  # indices of the cars that drove this tick
    ranges: np.ndarray  # (k, beams) [px] the readings they steered by (before the move)
    steering: np.ndarray  # (k,) [rad] the steering angle they chose
    states: np.ndarray  # (k, 4) their new states
    progress: np.ndarray  # (k,) [px] their progress at the new pose (0 on a colliding tick)
    collided: np.ndarray  # (k,) bool: touched a wall this tick
    reached: np.ndarray  # (k,) bool: reached the goal this tick without touching anything
    stalled: np.ndarray  # (k,) bool: no progress gain for the stall window
    capped: np.ndarray  # (k,) bool: the tick cap ended their episode

    @property
    def ended(self) -> np.ndarray:
        """(k,) bool: the cars whose episode ended this tick."""
        return self.collided | self.reached | self.stalled | self.capped


class Simulation:
    """A world built once, then any number of episodes for batches of chromosomes.

    The rules of one tick (sense, steer, move, collide, progress, episode end) are
    `tick`; `run` drives a batch to the end with them, and so can anything else that
    steps a simulation (a Gymnasium environment, your own optimiser).

    On the batched backend `tick` and `run` take the compiled path (agents/compiled_tick.py:
    one kernel a tick, one a whole episode, the same values to the bit) unless `compiled` is
    False; `tick_numpy` is the NumPy tick, the pymunk backend's and the reference. The
    compiled path never steps `world` (its pymunk bodies stay where they were built): read the
    cars' poses from the episode's `states`, which every path keeps.
    """

    def __init__(self, setup: Setup, capacity: int, compiled: bool | None = None):
        self.setup = setup
        self.capacity = capacity
        self.world = World(setup.track, capacity, setup.vehicle)
        self.rangefinder = make_rangefinder(self.world, setup.sensor, setup.backend)
        self.progress, self.total = progress_measure(setup.track, setup.episode)
        self.geodesic = progress_field(setup.track, setup.episode.progress_cell)
        """The geodesic field of the track (the tick cap's path length, the goal bearing)."""
        sensor = setup.sensor
        self.route = (
            route_field(setup.track, setup.episode.progress_cell)
            if sensor.goal_bearing and sensor.bearing == "route"
            else None
        )
        """The route field of the track when the network sees the route bearing, else None."""
        self.max_ticks = setup.episode.tick_cap(
            self.geodesic.total, setup.vehicle.speed * setup.vehicle.dt
        )
        """[ticks] This track's tick cap (EpisodeParams.tick_cap)."""
        start = setup.track.start
        self.start_state = np.array([start.position[0], start.position[1], start.heading, 0.0])
        self.clock: TickClock | None = None
        """When set, each tick's parts are timed into it (`symnav bench`)."""
        self._compiled = None
        """`tick`'s compiled path (agents/compiled_tick.py): by default on the batched backend
        where its results are the NumPy tick's (`compiled_tick.available()`); None: the
        NumPy tick (`tick_numpy`), always the pymunk backend's."""
        if compiled is None:
            compiled = setup.backend == "batched" and _compiled_available()
        if compiled:
            if setup.backend != "batched":
                raise ValueError("the compiled tick needs the batched backend")
            from symnav.agents.compiled_tick import CompiledTick  # numba: only when asked for

            self._compiled = CompiledTick(self)

    @property
    def compiled(self) -> bool:
        """True when `tick` runs the compiled path, False when it runs `tick_numpy`."""
        return self._compiled is not None

    def begin(self, genes: np.ndarray, seeds: list[np.random.SeedSequence]) -> Episode:
        """Place one car per chromosome (row of `genes`) on the start pose; noise from `seeds`.
        Genes must be finite numbers (a NaN would surface later as a NaN pose)."""
        try:
            genes = np.atleast_2d(np.asarray(genes, dtype=np.float64))
        except (TypeError, ValueError):
            raise TypeError(
                f"genes must be an array of numbers (got {type(genes).__name__})"
            ) from None
        if genes.ndim == 2 and not np.isfinite(genes).all():
            car, gene = (int(i) for i in np.argwhere(~np.isfinite(genes))[0])
            raise ValueError(f"genes must be finite (got {genes[car, gene]} at [{car}, {gene}])")
        n = len(genes)
        if n > self.capacity:
            raise ValueError(f"batch of {n} cars exceeds the world's capacity {self.capacity}")
        if len(seeds) != n:
            raise ValueError(
                f"{n} chromosomes (rows of genes) need {n} noise seeds (got {len(seeds)})"
            )
        weights = self.setup.network.expand(genes)
        states = np.tile(self.start_state, (n, 1))
        self._walls().reset(states, n)
        return Episode(
            weights=weights,
            noise=BeamNoise(self.setup.sensor, self._generators(seeds)),
            states=states,
            best=np.zeros(n),
            last_gain=np.zeros(n, dtype=np.int64),
            ticks=np.zeros(n, dtype=np.int64),
            collided=np.zeros(n, dtype=bool),
            success=np.zeros(n, dtype=bool),
            active=np.arange(n),
            live_weights=weights,
        )

    def restart(
        self, episode: Episode, cars: np.ndarray, seeds: list[np.random.SeedSequence]
    ) -> None:
        """Start `cars` (k,), whose episodes have ended, again from the start pose with fresh
        noise from `seeds` while the others drive on (a vector environment's autoreset). Each
        car then counts its ticks from 0, as a car of a new episode does."""
        given = np.asarray(cars, dtype=np.intp).reshape(-1)
        if len(seeds) != given.size:
            raise ValueError(f"{given.size} cars need as many noise seeds (got {len(seeds)})")
        if np.unique(given).size != given.size:
            raise ValueError("a car is listed twice")
        order = np.argsort(given, kind="stable")
        cars, seeds = given[order], [seeds[i] for i in order]
        if np.isin(cars, episode.active).any():
            raise ValueError("only cars whose episode has ended can start again")
        episode.states[cars] = self.start_state
        episode.best[cars] = 0.0
        episode.last_gain[cars] = 0
        episode.ticks[cars] = 0
        episode.collided[cars] = False
        episode.success[cars] = False
        episode.noise.replace(cars, self._generators(seeds))
        self._walls().activate(cars, episode.states[cars])
        episode.active = np.union1d(episode.active, cars)
        episode.live_weights = None

    def _walls(self) -> World | WallContacts:
        """What tests the cars against the walls: the World, or on the compiled path its
        compiled twin (the World's spaces then stay as they were built)."""
        return self.world if self._compiled is None else self._compiled.walls

    def _generators(self, seeds: list[np.random.SeedSequence]) -> list:
        """The noise generators of cars with these seeds; a noise-free sensor draws nothing,
        so it gets none (making 200 generators costs about as much as 10 ticks)."""
        if self.setup.sensor.noise_free:
            return [None] * len(seeds)
        return [np.random.default_rng(s) for s in seeds]

    def network_inputs(self, states: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        """(k, inputs) what the networks of cars at `states` (k, 4) see: each beam's range over
        the sensor's range in [0, 1], then, with `sensor.goal_bearing`, the bearing to the goal
        (`sensor.bearing`: the geodesic gradient's or the route's) over pi, times
        `sensor.bearing_gain`, in [-gain, gain] (an odd input: mirrored, it negates)."""
        sensor = self.setup.sensor
        scaled = ranges * (1.0 / sensor.max_range)
        if not sensor.goal_bearing:
            return scaled
        bearing = self.goal_bearing(states)
        # (a gain of 1 multiplies exactly: the input is today's, to the bit)
        return np.column_stack([scaled, bearing * (1.0 / math.pi) * sensor.bearing_gain])

    def goal_bearing(self, states: np.ndarray) -> np.ndarray:
        """(k,) [rad] the bearing to the goal of cars at `states` (k, 4), by `sensor.bearing`:
        the geodesic gradient's or the route's (network_inputs' last input before scaling)."""
        x, y, heading = states[:, 0], states[:, 1], states[:, 2]
        if self.route is None:
            return self.geodesic.goal_bearing(x, y, heading)
        return self.route.bearing(x, y, heading)

    def measure(self, states: np.ndarray) -> np.ndarray:
        """(k, beams) [px] noise-free readings of cars at `states` (k, 4), e.g. at an episode's
        end, where no noise is drawn."""
        return self.rangefinder.measure(front_centres(states, self.setup.vehicle), states[:, 2])

    def sense(self, episode: Episode, states: np.ndarray | None = None) -> np.ndarray:
        """(k, beams) [px] readings of the active cars at their poses, noise drawn; `states`
        are those cars' states when the caller already gathered them."""
        if states is None:
            states = episode.states[episode.active]
        ranges = self.measure(states)
        if self.setup.sensor.noise_free:  # readings lie in [0, max_range] already: clip is a no-op
            return ranges
        return episode.noise.apply(ranges, episode.active)

    def tick(
        self,
        episode: Episode,
        ranges: np.ndarray | None = None,
        steering: np.ndarray | None = None,
    ) -> Tick:
        """Advance every active car one tick under the episode rules.

        `ranges` are the active cars' readings when the caller already took them with
        `sense` (each call of `sense` draws noise); `steering` [rad] replaces the networks'
        choice (one angle per active car, clipped to the vehicle's limit). Runs the compiled
        path when `compiled`, else `tick_numpy`; both give the same results.
        """
        if self._compiled is not None:
            return Tick(*self._compiled(episode, ranges, steering))
        return self.tick_numpy(episode, ranges, steering)

    def tick_numpy(
        self,
        episode: Episode,
        ranges: np.ndarray | None = None,
        steering: np.ndarray | None = None,
    ) -> Tick:
        """`tick` as a chain of NumPy calls and small kernels: the reference of the compiled
        path, and the path of the pymunk backend."""
        if episode.done:
            raise ValueError("the episode has ended: no car is active")
        setup, params, clock = self.setup, self.setup.vehicle, self.clock
        if clock is not None:
            clock.start()
        active = episode.active
        tick = episode.tick + 1
        current = episode.states[active]
        if ranges is None:
            ranges = self.sense(episode, current)
        if clock is not None:
            clock.lap("sense")
        if steering is None:
            if episode.live_weights is None:  # (a vector environment's steering never needs them)
                episode.live_weights = subset(episode.weights, episode.active)
            outputs = forward(
                episode.live_weights,
                self.network_inputs(current, ranges),
                odd_inputs=setup.network.odd_inputs,
            )
            steering = steering_from_outputs(outputs, params.max_steer)
        else:
            steering = np.clip(
                np.asarray(steering, dtype=float), -params.max_steer, params.max_steer
            )
        if clock is not None:
            clock.lap("network")
        new = bicycle_step(current, steering, params, clipped=True)
        if clock is not None:
            clock.lap("vehicle")
        hit = self.world.step(new, active, checked=False)  # (active: distinct and active)
        if clock is not None:
            clock.lap("collision")
        episode.states[active] = new
        # Each car counts its own ticks (equal to the batch's for cars that began together;
        # a car started again mid-episode, as a vector environment does, counts from 0).
        # The pose of a colliding tick is inside a wall: it earns no progress ("distance
        # before the first collision"), and a thin wall's far side is never counted.
        k = len(active)
        now, ended = np.empty(k), np.empty(k, dtype=bool)
        at_goal, stalled, capped = (np.empty(k, dtype=bool) for _ in range(3))
        goal = setup.track.goal
        account_kernel()(
            active, new[:, 0], new[:, 1], hit, self.progress(new[:, 0], new[:, 1]),
            float(self.total), float(goal.position[0]), float(goal.position[1]),
            float(goal.radius * goal.radius), episode.best, episode.last_gain, episode.ticks,
            setup.episode.stall_ticks, self.max_ticks, episode.collided, episode.success,
            now, at_goal, stalled, capped, ended,
        )  # fmt: skip
        result = Tick(active, ranges, steering, new, now, hit, at_goal, stalled, capped)
        done = ended
        if done.any():
            self.world.deactivate(active[done])
            episode.active = active[~done]
            episode.live_weights = None
        episode.tick = tick
        if clock is not None:
            clock.lap("bookkeeping")
        return result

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
        episode = self.begin(genes, seeds)
        n = len(episode.states)
        if self._compiled is not None and trace is None and on_tick is None and self.clock is None:
            self._compiled.run(episode)  # the same ticks in compiled loops
        while not episode.done:
            step = self.tick(episode)
            if trace is not None or on_tick is not None:
                full = np.full((n, 4), np.nan)
                full[step.cars] = step.states
                rng_full = np.full((n, step.ranges.shape[1]), np.nan)
                rng_full[step.cars] = step.ranges
                prog_full = np.full(n, np.nan)
                prog_full[step.cars] = step.progress
                if trace is not None:
                    trace.states.append(full)
                    trace.ranges.append(rng_full)
                    trace.progress.append(prog_full)
                if on_tick is not None:
                    on_tick(episode.tick, full, rng_full, prog_full)
        signals.raise_if_swallowed()  # (the compiled path steps no pymunk world)
        return episode.outcome()
