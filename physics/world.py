"""The pymunk world of one track: static wall segments, kinematic car boxes, a collision log.

Every wall segment, obstacle edge and border edge of the track is a static
`pymunk.Segment` of radius 0; every car is a kinematic body with a box shape. All cars
share one shape-filter group, so they never touch each other, and their mask lets them
meet walls only. The collision callback only records who touched what and when; episode
rules live elsewhere.

Cars are moved by setting poses (all of a space's at once, as `pymunk.batch` does) and
stepping the space. A move is split into sub-steps, linear in position and heading, so that no point
of a car's box travels more than `max_substep` px between two checks. With the default,
half the box's smaller dimension, consecutive checked boxes overlap, so a wall across the
swept path always meets one of them: a car much faster than its own width still meets a
thin wall (no tunnelling). What a check can miss is only a segment end poking less than
half a sub-step into the side of the swept band. Sub-steps are counted per car from its
own move, so a car's result never depends on which other cars move with it.

The cars are sharded over several spaces, each with its own copy of the walls: car i
lives in shard i // shard_size. Chipmunk's broadphase enumerates every overlapping pair of
car boxes before the shape filter rejects it, and every episode starts with all cars
stacked on the start pose, so one space of n stacked cars pays for n (n - 1) / 2 pairs
each step; shards of k cars pay for k (k - 1) / 2 each, at a small fixed cost per shard
and step. A car meets the same walls in the same sequence of steps whichever shard holds
it, so sharding changes no result. A shard without active cars is not stepped. Stepping
all live shards `most` times per tick (the sub-steps of the car that needs most) keeps every
car's sequence of steps what it was with one space.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pymunk
import pymunk.batch
from pymunk._chipmunk_cffi import ffi, lib

from symnav.physics.vehicle import VehicleParams
from symnav.tracks.geometry import box_corners, box_leaves_rect, box_overlaps_rects, obstacle_rects
from symnav.tracks.infra import signals
from symnav.tracks.infra.jit import kernel
from symnav.tracks.model import Track

WALL = 1  # collision_type of wall segments
CAR = 2  # collision_type of car boxes
WALL_CATEGORY = 0b01
CAR_CATEGORY = 0b10
CAR_GROUP = 1
WALL_FILTER = pymunk.ShapeFilter(categories=WALL_CATEGORY)
CAR_FILTER = pymunk.ShapeFilter(group=CAR_GROUP, categories=CAR_CATEGORY, mask=WALL_CATEGORY)
WALLS_ONLY = pymunk.ShapeFilter(mask=WALL_CATEGORY)
"""Query filter that sees walls and never cars."""

_POSE_FIELDS = pymunk.batch.BodyFields.ANGLE | pymunk.batch.BodyFields.POSITION  # [angle, x, y]
_SET_BODY = ffi.addressof(lib, "pmSpaceBodySetIteratorFuncBatched")  # what set_space_bodies calls
SHARD_SIZE = 8
"""Default cars per space, measured (map6, 2-core machine, best of 8; World.step per tick with
200 cars stacked on the start pose): one space 680 us, shards of 32 cars 132 us, 16: 96 us,
12: 91 us, 8: 88 us, 6: 89 us, 4: 99 us, 2: 122 us, 1: 242 us. Below 8 the fixed cost of
each shard's pose write and step outweighs the pairs saved; whole episodes of an initial and
of a trained population run equally fast (within 3 %) with 6 to 16."""


class Collision(NamedTuple):
    """One contact start: car index, tick, and row of the segment in `World.segments`."""

    car: int
    tick: int
    segment: int


def wall_space(segments: np.ndarray) -> tuple[pymunk.Space, list[pymunk.Segment]]:
    """A space holding `segments` (M, 4) [px] as static walls of radius 0, and those walls in
    row order."""
    space = pymunk.Space()
    walls = []
    for x0, y0, x1, y1 in np.asarray(segments, dtype=float).tolist():
        wall = pymunk.Segment(space.static_body, (x0, y0), (x1, y1), 0.0)
        wall.collision_type = WALL
        wall.filter = WALL_FILTER
        walls.append(wall)
    space.add(*walls)
    return space, walls


MAX_TRAVEL_SUBSTEPS = 1000
"""Collision checks one move may take; a longer move is refused, never skipped (tunnelling)."""


class World:
    """The pymunk spaces holding one track and up to `n_cars` cars.

    Car poses are rows [x, y, theta] ([px], [px], [rad]); methods that take car states
    accept (k, 4) bicycle states [x, y, theta, delta] and ignore delta.
    `max_substep` [px] bounds how far any point of a car's box moves between two
    collision checks (default: half the car's smaller dimension; `math.inf` checks end
    poses only). `shard_size` is the number of cars per space (default SHARD_SIZE).
    `plain_pymunk` moves the cars through pymunk's public API instead of the direct
    Chipmunk calls of `_advance` (slower; the reference those calls are tested against).

    `spaces` holds the shards in order; `space` is the first shard (all walls and cars
    0..shard_size-1, so every car when n_cars <= shard_size). Queries that see walls
    only (`WALLS_ONLY`) give the same answers in any shard.
    """

    def __init__(
        self,
        track: Track,
        n_cars: int,
        vehicle: VehicleParams | None = None,
        *,
        max_substep: float | None = None,
        shard_size: int | None = None,
        plain_pymunk: bool = False,
    ):
        if n_cars < 0:
            raise ValueError(f"n_cars must be >= 0 (got {n_cars})")
        self.track = track
        self.n_cars = n = int(n_cars)
        self.vehicle = vehicle = vehicle or VehicleParams()
        self.max_substep = (
            min(vehicle.length, vehicle.width) / 2.0 if max_substep is None else max_substep
        )
        if not self.max_substep > 0:
            raise ValueError(f"max_substep must be > 0 (got {self.max_substep})")
        self.shard_size = k = SHARD_SIZE if shard_size is None else int(shard_size)
        if k < 1:
            raise ValueError(f"shard_size must be >= 1 (got {shard_size})")
        self._corner_radius = math.hypot(vehicle.length / 2.0, vehicle.width / 2.0)

        self._segments = track.segments()
        self._segments.flags.writeable = False
        self._obstacle_rects = obstacle_rects(track.obstacles)
        self._wall_index: dict[pymunk.Shape, int] = {}
        n_shards = max(1, -(-n // k))
        self.spaces: tuple[pymunk.Space, ...] = tuple(self._wall_space() for _ in range(n_shards))
        self.space = self.spaces[0]

        self._bodies = [self._car_body() for _ in range(n)]
        self._car_index = {}
        for i, body in enumerate(self._bodies):
            (shape,) = body.shapes
            self._car_index[shape] = i
        self._body_car = {body.id: i for i, body in enumerate(self._bodies)}
        self._probe = self._car_body()

        self._poses = np.zeros((n, 3))
        self._active = np.zeros(n, dtype=bool)
        self._touching = np.zeros(n, dtype=np.int64)
        self._hit_tick = np.full(n, -1, dtype=np.int64)
        self._log: list[Collision] = []
        self._tick = 0
        # pymunk batch records [angle, x, y] of every body of every shard: shard j owns rows
        # j * (k + 1) onwards, in pymunk's body order (its cars and its static body).
        self._shard = np.arange(n) // k
        self._block = k + 1
        self._records = np.zeros((n_shards * self._block, 3))
        self._row_car = np.full(len(self._records), -1, dtype=np.intp)
        self._batches = [
            _Batch(space, self._records[j * self._block : (j + 1) * self._block], j * self._block)
            for j, space in enumerate(self.spaces)
        ]
        self._live: list[_Batch] = []  # the batches of the shards holding an active car
        self._read = pymunk.batch.Buffer()
        self.plain_pymunk = plain_pymunk
        self.reset()

    def _wall_space(self) -> pymunk.Space:
        space, walls = wall_space(self._segments)
        for i, wall in enumerate(walls):
            self._wall_index[wall] = i
        space.on_collision(CAR, WALL, begin=self._on_begin, separate=self._on_separate)
        return space

    def _car_body(self) -> pymunk.Body:
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        box = pymunk.Poly.create_box(body, (self.vehicle.length, self.vehicle.width))
        box.collision_type = CAR
        box.filter = CAR_FILTER
        return body

    # -- collision callbacks: record only -------------------------------------------------

    def _pair(self, arbiter: pymunk.Arbiter) -> tuple[int, pymunk.Shape]:
        a, b = arbiter.shapes
        if a.collision_type != CAR:
            a, b = b, a
        return self._car_index[a], b

    def _on_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        car, wall = self._pair(arbiter)
        self._log.append(Collision(car, self._tick, self._wall_index[wall]))
        self._touching[car] += 1
        self._hit_tick[car] = self._tick

    def _on_separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        car, _ = self._pair(arbiter)
        self._touching[car] -= 1

    # -- state ----------------------------------------------------------------------------

    @property
    def segments(self) -> np.ndarray:
        """Every static segment as read-only rows (x0, y0, x1, y1) [px]; log indices refer here."""
        return self._segments

    @property
    def collisions(self) -> tuple[Collision, ...]:
        """Every contact start since the last reset, in tick order; within one sub-step shard
        by shard, each in the order pymunk reported them."""
        return tuple(self._log)

    @property
    def tick(self) -> int:
        """Steps since the last reset."""
        return self._tick

    @property
    def active(self) -> np.ndarray:
        """(n_cars,) True for the cars currently in the spaces."""
        return self._active.copy()

    @property
    def poses(self) -> np.ndarray:
        """(n_cars, 3) last poses [x, y, theta] of all cars, active or not."""
        return self._poses.copy()

    # -- moving cars ----------------------------------------------------------------------

    def reset(self, states: np.ndarray | None = None, n: int | None = None) -> None:
        """Start again: cars 0..n-1 active at `states` (default: all at the track start).

        Clears the log and sets the tick to 0. The spaces are stepped once, so a car that
        starts touching a wall is logged at tick 0 and reported by its first `step`.
        """
        if states is None:
            n = self.n_cars if n is None else n
            start = self.track.start
            states = np.tile([start.position[0], start.position[1], start.heading], (n, 1))
        states = np.asarray(states, dtype=float)
        if states.ndim != 2 or states.shape[1] < 3:
            raise ValueError(f"states must have shape (n, 3) or (n, 4) (got {states.shape})")
        n = len(states) if n is None else n
        if n != len(states) or n > self.n_cars:
            raise ValueError(f"{len(states)} states for n={n} cars in a world of {self.n_cars}")
        was_active = np.flatnonzero(self._active)
        for i in was_active:
            self.spaces[self._shard[i]].remove(self._bodies[i], *self._bodies[i].shapes)
        self._active[:] = False
        self._log.clear()
        self._touching[:] = 0
        self._hit_tick[:] = -1
        self._tick = 0
        self._poses[:n] = states[:, :3]
        for i in range(n):
            self.spaces[self._shard[i]].add(self._bodies[i], *self._bodies[i].shapes)
        self._active[:n] = True
        self._index_bodies(np.union1d(self._shard[was_active], self._shard[:n]))
        self._advance(compiled=False)

    def step(self, new_states: np.ndarray, cars: np.ndarray, *, checked: bool = True) -> np.ndarray:
        """Move active `cars` (k,) to `new_states` (k, 3 or 4) and advance one tick.

        Returns (k,) True for each car that touched a wall at any sub-step of this tick,
        or still touches one. Cars not listed stay where they are. `checked=False` skips
        checking that the cars are active and distinct, for a caller that keeps them so
        (Simulation.tick's episodes); the states are always checked to be finite.
        """
        cars = np.asarray(cars, dtype=np.intp).reshape(-1)
        target = np.asarray(new_states, dtype=float)
        if target.ndim != 2 or target.shape[0] != cars.size or target.shape[1] < 3:
            raise ValueError(
                f"new_states must have shape ({cars.size}, 3 or 4) (got {target.shape})"
            )
        target = target[:, :3]
        if not np.isfinite(target).all():
            raise ValueError("new_states must be finite")
        if checked:
            if cars.size and not self._active[cars].all():
                raise ValueError(f"cars {cars[~self._active[cars]].tolist()} are not active")
            if np.count_nonzero(np.bincount(cars, minlength=1) > 1):
                raise ValueError("a car is listed twice")
        start = self._poses[cars]
        delta = target - start
        delta[:, 2] = (delta[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
        travel = np.hypot(delta[:, 0], delta[:, 1]) + self._corner_radius * np.abs(delta[:, 2])
        steps = np.ceil(travel / self.max_substep)
        most_f = float(steps.max(initial=1.0))
        if not most_f <= MAX_TRAVEL_SUBSTEPS:  # (NaN or inf too) never skip the checks
            raise ValueError(  # VehicleParams bounds speed * dt well below this: a caller's bug
                f"a car would move {travel.max():g} px in one tick, more than "
                f"{MAX_TRAVEL_SUBSTEPS} collision checks of {self.max_substep:g} px"
            )
        self._tick += 1
        most = max(1, int(most_f))
        if most == 1:
            self._poses[cars] = target
            self._advance()
        else:
            substeps = np.maximum(1, steps).astype(np.int64)
            for s in range(1, most + 1):
                fraction = np.minimum(s, substeps) / substeps
                self._poses[cars] = np.where(
                    fraction[:, None] == 1.0, target, start + fraction[:, None] * delta
                )
                self._advance()
        hit = np.empty(cars.size, dtype=bool)
        _kernels().hits(cars, self._hit_tick, self._touching, self._tick, hit)
        return hit

    def activate(self, cars: np.ndarray, states: np.ndarray) -> None:
        """Put inactive `cars` (k,) back into the spaces at `states` (k, 3 or 4): they drive
        again from the next `step` (a car that starts a new episode while others drive on).
        The other cars and the tick are untouched."""
        cars = np.asarray(cars, dtype=np.intp).reshape(-1)
        states = np.asarray(states, dtype=float)
        if states.ndim != 2 or states.shape[0] != cars.size or states.shape[1] < 3:
            raise ValueError(f"states must have shape ({cars.size}, 3 or 4) (got {states.shape})")
        if not np.isfinite(states[:, :3]).all():
            raise ValueError("states must be finite")
        if np.count_nonzero(np.bincount(cars, minlength=1) > 1):
            raise ValueError("a car is listed twice")
        if cars.size and self._active[cars].any():
            raise ValueError(f"cars {cars[self._active[cars]].tolist()} are already active")
        if cars.size == 0:
            return
        self._poses[cars] = states[:, :3]
        self._touching[cars] = 0
        self._hit_tick[cars] = -1
        for i in cars.tolist():
            self.spaces[self._shard[i]].add(self._bodies[i], *self._bodies[i].shapes)
        self._active[cars] = True
        self._index_bodies(np.unique(self._shard[cars]))

    def deactivate(self, cars: np.ndarray) -> None:
        """Take `cars` out of the spaces; inactive ones are ignored. They cost nothing after,
        and a shard whose cars are all inactive is no longer stepped."""
        cars = np.unique(np.asarray(cars, dtype=np.intp))
        cars = cars[self._active[cars]]
        if cars.size == 0:
            return
        for i in cars:
            self.spaces[self._shard[i]].remove(self._bodies[i], *self._bodies[i].shapes)
        self._active[cars] = False
        self._index_bodies(np.unique(self._shard[cars]))

    def touches_wall(self, x: float, y: float, heading: float) -> bool:
        """True when a car box centred at (x, y) [px] with `heading` [rad] is not a legal pose:
        it touches a wall segment, obstacle edge or border edge (a pymunk query), lies inside
        or overlaps an obstacle's interior, or reaches outside the world (plain geometry: a box
        wholly inside an obstacle or outside the world touches no segment)."""
        self._probe.position = (x, y)
        self._probe.angle = heading
        (shape,) = self._probe.shapes
        if self.space.shape_query(shape):
            return True
        corners = box_corners(x, y, heading, self.vehicle.length, self.vehicle.width)
        return box_leaves_rect(corners, (0.0, 0.0, *self.track.size)) or bool(
            box_overlaps_rects(corners, self._obstacle_rects).any()
        )

    # -- pymunk batch I/O -------------------------------------------------------------------

    def _index_bodies(self, shards: np.ndarray) -> None:
        """Learn pymunk's body order in `shards`, which adding and removing bodies changes."""
        data, fields = self._read, pymunk.batch.BodyFields.BODY_ID | _POSE_FIELDS
        for j in shards.tolist():
            first = j * self._block
            data.clear()
            pymunk.batch.get_space_bodies(self.spaces[j], fields, data)
            ids = np.frombuffer(data.int_buf(), dtype=np.uintp).tolist()
            cars = [self._body_car.get(i, -1) for i in ids]
            self._records[first : first + len(ids)] = np.frombuffer(
                data.float_buf(), dtype=float
            ).reshape(-1, 3)
            self._row_car[first : first + self._block] = -1
            self._row_car[first : first + len(ids)] = cars
            self._batches[j].live = max(cars, default=-1) >= 0
            self._batches[j].count = len(ids)
        self._rows = np.flatnonzero(self._row_car >= 0)
        self._row_cars = self._row_car[self._rows]
        self._live = [batch for batch in self._batches if batch.live]

    # With a shard of a few cars, the Python around each of pymunk's calls costs more than
    # the call: `pymunk.batch.set_space_bodies` builds its C arguments anew every time and
    # `Space.step` runs bookkeeping for objects added or removed inside callbacks and for
    # post-step callbacks, none of which World uses. So the same two Chipmunk calls are
    # made directly, with arguments made once per shard.

    def _advance(self, compiled: bool = True) -> None:
        """Write every active car's pose into pymunk and step every shard holding an active
        car once (what `set_space_bodies` and `Space.step` do, minus their Python); `compiled`
        copies the poses with World's compiled loop (`step`), else with numpy (`reset`)."""
        if compiled:
            _kernels().write_records(self._poses, self._row_cars, self._rows, self._records)
        else:  # the same copies in numpy: a process that never steps never loads numba
            poses = self._poses[self._row_cars]
            self._records[self._rows, 0] = poses[:, 2]
            self._records[self._rows, 1:] = poses[:, :2]
        if self.plain_pymunk:
            self._advance_plain()
        else:
            set_bodies, step, dt = lib.cpSpaceEachBody, lib.cpSpaceStep, self.vehicle.dt
            for batch in self._live:
                batch.floats.num = 0
                set_bodies(batch.space, _SET_BODY, batch.data)
                step(batch.space, dt)
        signals.raise_if_swallowed()  # (a stop raised in a collision callback is dropped)

    def _advance_plain(self) -> None:
        """`_advance` through pymunk's public API only: the reference the direct calls are
        tested against, so a pymunk release that moves its internals fails a test."""
        buffer = pymunk.batch.Buffer()
        for batch, space in zip(self._batches, self.spaces):
            if batch.live:
                rows = self._records[batch.first : batch.first + batch.count]
                buffer.set_float_buf(np.ascontiguousarray(rows).tobytes())
                pymunk.batch.set_space_bodies(space, _POSE_FIELDS, buffer)
                space.step(self.vehicle.dt)


def _write_records(
    poses: np.ndarray, row_cars: np.ndarray, rows: np.ndarray, records: np.ndarray
) -> None:
    """records[rows[q]] = [angle, x, y] of car row_cars[q]'s pose [x, y, angle]: copies only."""
    for q in range(rows.shape[0]):
        row, car = rows[q], row_cars[q]
        records[row, 0] = poses[car, 2]
        records[row, 1] = poses[car, 0]
        records[row, 2] = poses[car, 1]


def _hits(
    cars: np.ndarray, hit_tick: np.ndarray, touching: np.ndarray, tick: int, out: np.ndarray
) -> None:
    """out[i]: car cars[i] began touching a wall during `tick` or still touches one."""
    for i in range(cars.shape[0]):
        out[i] = hit_tick[cars[i]] == tick or touching[cars[i]] > 0


class _Kernels(NamedTuple):
    write_records: Callable[..., None]
    hits: Callable[..., None]


@functools.cache
def _kernels() -> _Kernels:
    """World's two per-tick loops compiled by numba on first use (numba is imported only then).
    They copy and compare; no arithmetic, so no result depends on them being compiled."""
    return _Kernels(kernel(_write_records), kernel(_hits))


class _Batch:
    """What `pymunk.batch.set_space_bodies(space, _POSE_FIELDS, buffer)` hands Chipmunk for
    one shard, made once: its records (a view of World._records), read from the start
    (`num` is the read position, reset before each call as set_space_bodies does)."""

    __slots__ = ("space", "floats", "ints", "data", "live", "count", "first", "_keep")

    def __init__(self, space: pymunk.Space, records: np.ndarray, first: int):
        self.space = space._space
        self._keep = ffi.from_buffer("cpFloat[]", records.reshape(-1))
        self.floats = ffi.new("pmFloatArray *")
        self.floats.arr = self._keep
        self.floats.max = self.floats.num = len(self._keep)
        self.ints = ffi.new("pmIntArray *")
        self.data = ffi.new("pmBatchedData *")
        self.data.fields = _POSE_FIELDS.value
        self.data.floatArray = self.floats
        self.data.intArray = self.ints
        self.live = False
        self.count = 0  # bodies in the space, so records in use
        self.first = first  # its first row in World._records
