"""The World's wall test compiled: Chipmunk's box-against-segment contact, repeated exactly.

`World.step` moves kinematic pymunk boxes in sub-steps and lets Chipmunk report which car
begins or keeps touching a static radius-0 segment. `WallContacts` answers the same question
for the same calls (reset, step, activate, deactivate) without pymunk, car by car in a numba
kernel (`cache=True`, no fastmath), by repeating Chipmunk's (Munk2D, pymunk 7) floating-point
operations in Chipmunk's order:

- the box: `cpBoxShapeNew(length, width)`'s vertices and plane normals, moved by the body's
  transform (`cpvforangle`, `cpTransformPoint`, `cpTransformVect`, a centre of gravity at 0)
  and its bounding box (`cpPolyShapeCacheData`); a segment's box and normal as
  `cpSegmentShapeCacheData` keeps them;
- the broadphase: a pair is tested when the two boxes intersect (`QueryReject`);
- the narrow phase: `SegmentToPoly`, that is GJK (`GJKRecurse`), EPA (`EPARecurse`),
  `ClosestPointsNew` and `ContactPoints`, a contact when at least one contact point remains;
- the state Chipmunk carries from step to step: GJK starts from the pair's cached collision
  id, which the bounding-box tree keeps per pair of leaves. A car's leaf holds a box grown by
  a tenth of its size (`GetBB`, coefficient 0.1f); while the car's box stays inside it the
  pairs and their ids live on, and when it leaves it the leaf is reinserted, its pairs start
  again from id 0 and that step's results are not kept (`LeafUpdate`, `MarkLeaf`). A leaf is
  inserted with the box at the body's last pose (`cpSpaceAddShape`);
- the callbacks: a contact that did not exist at the car's previous step begins (World's
  `begin` records the tick); `touching` counts the contacts of the last step (`separate`
  fires for a pair whose contact ended); a car reports a hit when it began a contact during
  the tick or still touches a wall.

The cars never meet each other (World's shape filter), so a car's result depends only on its
own poses, and the shards of the World change nothing. tests/physics/test_wall_contact.py
checks hits and touching counts against World's tick for tick.
"""

from __future__ import annotations

import math

import numpy as np

from symnav.physics.chipmunk_gjk import (
    BB,
    DBL_MIN,
    HULL,
    NORMALS,
    RES,
    fmax,
    fmin,
    gjk,
    touches,
)
from symnav.physics.raycast import segment_normals
from symnav.physics.vehicle import VehicleParams
from symnav.physics.world import MAX_TRAVEL_SUBSTEPS
from symnav.tracks.infra.jit import kernel

_COEF = float(np.float32(0.1))  # GetBB's `cpFloat coef = 0.1f`


@kernel(error_model="numpy")
def _place(x: float, y: float, a: float, local: np.ndarray, local_n: np.ndarray, box: np.ndarray):
    """The box at pose (x, y, a) into `box`: vertices (rows 0-3), normals (NORMALS) and
    bounding box (BB) as Chipmunk caches them."""
    c, s = math.cos(a), math.sin(a)
    ms = -s
    tx = x - (0.0 * c - 0.0 * s)
    ty = y - (0.0 * s + 0.0 * c)
    lo_x, hi_x, lo_y, hi_y = np.inf, -np.inf, np.inf, -np.inf
    for i in range(4):
        vx, vy = local[i, 0], local[i, 1]
        px = c * vx + ms * vy + tx
        py = s * vx + c * vy + ty
        box[i, 0], box[i, 1] = px, py
        nx, ny = local_n[i, 0], local_n[i, 1]
        box[NORMALS + i, 0] = c * nx + ms * ny
        box[NORMALS + i, 1] = s * nx + c * ny
        lo_x = fmin(lo_x, px)
        hi_x = fmax(hi_x, px)
        lo_y = fmin(lo_y, py)
        hi_y = fmax(hi_y, py)
    box[BB, 0], box[BB, 1] = lo_x - 0.0, lo_y - 0.0
    box[BB, 2], box[BB, 3] = hi_x + 0.0, hi_y + 0.0


@kernel(error_model="numpy")
def _grow(box: np.ndarray, coef: float, fat: np.ndarray, car: int) -> None:
    """GetBB of the dynamic tree (a body at rest): fat[car] = box[BB] grown by coef of its
    size."""
    gx = (box[BB, 2] - box[BB, 0]) * coef
    gy = (box[BB, 3] - box[BB, 1]) * coef
    vx, vy = 0.0 * coef, 0.0 * coef
    fat[car, 0] = box[BB, 0] + fmin(-gx, vx)
    fat[car, 1] = box[BB, 1] + fmin(-gy, vy)
    fat[car, 2] = box[BB, 2] + fmax(gx, vx)
    fat[car, 3] = box[BB, 3] + fmax(gy, vy)


@kernel(error_model="numpy")
def _insert(
    cars: np.ndarray, poses: np.ndarray, local: np.ndarray, local_n: np.ndarray, coef: float,
    fat: np.ndarray, gen: np.ndarray, steps: np.ndarray, work: np.ndarray,
) -> None:  # fmt: skip
    """cpSpaceAddShape of each car's box with its body at its last pose: a new leaf, no
    pairs yet, no contact carried over."""
    for car in cars:
        _place(poses[car, 0], poses[car, 1], poses[car, 2], local, local_n, work)
        _grow(work, coef, fat, car)
        gen[car] += 1
        steps[car] += 2


@kernel(error_model="numpy")
def _pair(
    car: int, s: int, moved: bool, g: int, seg: np.ndarray, tn: np.ndarray, sbb: np.ndarray,
    pair_gen: np.ndarray, pair_id: np.ndarray, work: np.ndarray, v: np.ndarray,
    hull: np.ndarray, other: np.ndarray,
) -> bool:  # fmt: skip
    """cpSpaceCollideShapes of segment s and the car's box after QueryReject: GJK from the
    pair's id (kept unless the leaf `moved`), then whether a contact remains."""
    cid = 0 if moved or pair_gen[car, s] != g else int(pair_id[car, s])
    gjk(seg, s, work, sbb, cid, v, hull, other)
    if not moved:
        pair_gen[car, s] = g
        pair_id[car, s] = np.uint32(int(work[RES, 3]))
    return touches(seg, tn, s, work)


@kernel(error_model="numpy")
def _step_car(
    car: int, x: float, y: float, a: float, local: np.ndarray, local_n: np.ndarray,
    coef: float, seg: np.ndarray, tn: np.ndarray, sbb: np.ndarray, g0x: float, g0y: float,
    gcell: float, gnx: int, gny: int, gstart: np.ndarray, gids: np.ndarray, fat: np.ndarray,
    gen: np.ndarray, pair_gen: np.ndarray, pair_id: np.ndarray, steps: np.ndarray,
    contact_step: np.ndarray, seen: np.ndarray, near: np.ndarray, work: np.ndarray,
    v: np.ndarray, hull: np.ndarray, other: np.ndarray,
) -> int:  # fmt: skip
    """One space step for one car at pose (x, y, a): the contacts begun times 2**32 plus
    the contacts now."""
    _place(x, y, a, local, local_n, work)
    lo_x, lo_y, hi_x, hi_y = work[BB, 0], work[BB, 1], work[BB, 2], work[BB, 3]
    moved = not (
        fat[car, 0] <= lo_x and fat[car, 2] >= hi_x and fat[car, 1] <= lo_y and fat[car, 3] >= hi_y
    )
    if moved:  # LeafUpdate: reinserted, new pairs from id 0, this step's ids not kept
        _grow(work, coef, fat, car)
        gen[car] += 1
    prev = steps[car]
    now = prev + 1
    steps[car] = now
    m = seg.shape[0]
    seen[m] += 1
    tag = seen[m]
    i0 = int(min(max(math.floor((lo_x - g0x) / gcell), 0.0), gnx - 1.0))
    i1 = int(min(max(math.floor((hi_x - g0x) / gcell), 0.0), gnx - 1.0))
    j0 = int(min(max(math.floor((lo_y - g0y) / gcell), 0.0), gny - 1.0))
    j1 = int(min(max(math.floor((hi_y - g0y) / gcell), 0.0), gny - 1.0))
    k = 0  # the segments whose box meets the car's (QueryReject passed)
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            c = j * gnx + i
            for q in range(gstart[c], gstart[c + 1]):
                s = gids[q]
                if seen[s] == tag:
                    continue
                seen[s] = tag
                if (sbb[s, 0] <= hi_x and lo_x <= sbb[s, 2]
                        and sbb[s, 1] <= hi_y and lo_y <= sbb[s, 3]):  # fmt: skip
                    near[k] = s
                    k += 1
    begun, touching = 0, 0
    g = gen[car]
    for q in range(k):
        s = near[q]
        if _pair(car, s, moved, g, seg, tn, sbb, pair_gen, pair_id, work, v, hull, other):
            touching += 1
            if contact_step[car, s] != prev:
                begun += 1
            contact_step[car, s] = now
    return begun * 4294967296 + touching


@kernel(error_model="numpy")
def move_cars(
    cars: np.ndarray, targets: np.ndarray, poses: np.ndarray, corner: float, max_substep: float,
    max_steps: float, local: np.ndarray, local_n: np.ndarray, coef: float, seg: np.ndarray,
    tn: np.ndarray, sbb: np.ndarray, g0x: float, g0y: float, gcell: float, gnx: int, gny: int,
    gstart: np.ndarray, gids: np.ndarray, fat: np.ndarray, gen: np.ndarray,
    pair_gen: np.ndarray, pair_id: np.ndarray, steps: np.ndarray, contact_step: np.ndarray,
    seen: np.ndarray, near: np.ndarray, touching: np.ndarray, hit_tick: np.ndarray, tick: int,
    hit: np.ndarray, work: np.ndarray, v: np.ndarray, hull: np.ndarray, other: np.ndarray,
) -> int:  # fmt: skip
    """World.step of `cars` to `targets` (k, >=3): the sub-steps, each car's contacts, the
    hits. Returns 0, 1 (a non-finite target) or 2 (too many sub-steps: nothing moved)."""
    k = cars.shape[0]
    for i in range(k):
        for c in range(3):
            if not math.isfinite(targets[i, c]):
                return 1
    sub = np.empty(k)
    most_f, nan = 1.0, False
    for i in range(k):
        car = cars[i]
        dx = targets[i, 0] - poses[car, 0]
        dy = targets[i, 1] - poses[car, 1]
        da = (targets[i, 2] - poses[car, 2] + math.pi) % (2.0 * math.pi) - math.pi
        travel = math.hypot(dx, dy) + corner * abs(da)
        sub[i] = math.ceil(travel / max_substep)
        nan = nan or sub[i] != sub[i]  # (np.max: a NaN wins)
        most_f = fmax(most_f, sub[i])
    if nan or not most_f <= max_steps:
        return 2
    most = max(1, int(most_f))
    for i in range(k):
        car = cars[i]
        sx, sy, sa = poses[car, 0], poses[car, 1], poses[car, 2]
        tx, ty, ta = targets[i, 0], targets[i, 1], targets[i, 2]
        dx, dy = tx - sx, ty - sy
        da = (ta - sa + math.pi) % (2.0 * math.pi) - math.pi
        n_sub = max(1.0, sub[i])
        for s in range(1, most + 1):
            if most == 1:
                x, y, a = tx, ty, ta
            else:
                fraction = min(float(s), n_sub) / n_sub
                if fraction == 1.0:
                    x, y, a = tx, ty, ta
                else:
                    x, y, a = sx + fraction * dx, sy + fraction * dy, sa + fraction * da
            both = _step_car(
                car, x, y, a, local, local_n, coef, seg, tn, sbb, g0x, g0y, gcell, gnx, gny,
                gstart, gids, fat, gen, pair_gen, pair_id, steps, contact_step, seen, near,
                work, v, hull, other,
            )  # fmt: skip
            if both >= 4294967296:
                hit_tick[car] = tick
            touching[car] = both % 4294967296
        poses[car, 0], poses[car, 1], poses[car, 2] = tx, ty, ta
        hit[i] = hit_tick[car] == tick or touching[car] > 0
    return 0


def _bb_grid(boxes: np.ndarray, cell: float) -> tuple[float, float, float, int, int, np.ndarray,
                                                      np.ndarray]:  # fmt: skip
    """Bin segment bounding boxes (M, 4: l, b, r, t) into square cells: every cell a box
    overlaps lists it (a box meeting another overlaps one of its cells). Row-major."""
    if len(boxes) == 0:
        return 0.0, 0.0, cell, 1, 1, np.zeros(2, np.int64), np.zeros(0, np.int64)
    x0, y0 = float(boxes[:, 0].min()), float(boxes[:, 1].min())
    nx = max(1, int(math.floor((float(boxes[:, 2].max()) - x0) / cell)) + 1)
    ny = max(1, int(math.floor((float(boxes[:, 3].max()) - y0) / cell)) + 1)
    cells, owners = [], []
    for s, (lo_x, lo_y, hi_x, hi_y) in enumerate(boxes.tolist()):
        i0 = min(max(math.floor((lo_x - x0) / cell), 0), nx - 1)
        i1 = min(max(math.floor((hi_x - x0) / cell), 0), nx - 1)
        j0 = min(max(math.floor((lo_y - y0) / cell), 0), ny - 1)
        j1 = min(max(math.floor((hi_y - y0) / cell), 0), ny - 1)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                cells.append(j * nx + i)
                owners.append(s)
    cell_of = np.asarray(cells, dtype=np.int64)
    order = np.argsort(cell_of, kind="stable")
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    np.cumsum(np.bincount(cell_of, minlength=nx * ny), out=start[1:])
    ids = np.ascontiguousarray(np.asarray(owners, dtype=np.int64)[order])
    return x0, y0, float(cell), nx, ny, start, ids


class WallContacts:
    """World's wall test (reset, step, activate, deactivate; the hits) without pymunk.

    Made as a World of `n_cars` cars on `segments` is made: every car placed at the start
    pose `start` (x, y, heading) and the spaces stepped once. `max_substep` as World's.
    """

    def __init__(
        self,
        segments: np.ndarray,
        n_cars: int,
        vehicle: VehicleParams,
        start: tuple[float, float, float],
        max_substep: float | None = None,
    ) -> None:
        seg = np.ascontiguousarray(segments, dtype=np.float64).reshape(-1, 4)
        self.n_cars = n = int(n_cars)
        self.max_substep = (
            min(vehicle.length, vehicle.width) / 2.0 if max_substep is None else max_substep
        )
        self._corner = math.hypot(vehicle.length / 2.0, vehicle.width / 2.0)
        self._seg = seg
        normals = segment_normals(seg)  # cpSegmentShapeInit's n; the static body's transform:
        self._tn = np.stack(
            (1.0 * normals[:, 0] + -0.0 * normals[:, 1], 0.0 * normals[:, 0] + 1.0 * normals[:, 1]),
            axis=1,
        )
        lo = np.minimum(seg[:, :2], seg[:, 2:])  # cpSegmentShapeCacheData (radius 0)
        hi = np.maximum(seg[:, :2], seg[:, 2:])
        self._sbb = np.ascontiguousarray(np.concatenate((lo - 0.0, hi + 0.0), axis=1))
        hw, hh = vehicle.length / 2.0, vehicle.width / 2.0  # cpBoxShapeInit
        local = np.array([[hw, -hh], [hw, hh], [-hw, hh], [-hw, -hh]])
        self._local = local
        self._local_n = np.empty((4, 2))
        for i in range(4):  # SetVerts: cpvnormalize(cpvrperp(b - a))
            a, b = local[(i - 1) % 4], local[i]
            rx, ry = b[1] - a[1], -(b[0] - a[0])
            inv = 1.0 / (math.sqrt(rx * rx + ry * ry) + DBL_MIN)
            self._local_n[i] = (rx * inv, ry * inv)
        cell = 2.0 * max(vehicle.length, vehicle.width)
        self._grid = _bb_grid(self._sbb, cell)
        m = len(seg)
        self._fat = np.zeros((n, 4))
        self._gen = np.zeros(n, dtype=np.int64)
        self._pair_gen = np.full((n, m), -1, dtype=np.int64)
        self._pair_id = np.zeros((n, m), dtype=np.uint32)
        self._steps = np.zeros(n, dtype=np.int64)
        self._contact_step = np.full((n, m), -1, dtype=np.int64)
        self._seen = np.zeros(m + 1, dtype=np.int64)
        self._near = np.zeros(max(m, 1), dtype=np.int64)
        self._work = np.zeros((10, 4))
        self._v = np.zeros((3, 3))
        self._hull = np.zeros((HULL + 1, 3))
        self._other = np.zeros((HULL + 1, 3))
        self._poses = np.zeros((n, 3))  # World._poses: each car's last pose, active or not
        self._active = np.zeros(n, dtype=bool)
        self._touching = np.zeros(n, dtype=np.int64)
        self._hit_tick = np.full(n, -1, dtype=np.int64)
        self.tick = 0
        self.reset(np.tile(np.asarray(start, dtype=float), (n, 1)), n)

    @property
    def touching(self) -> np.ndarray:
        """(n_cars,) the walls each car touched at the last step (World's count)."""
        return self._touching.copy()

    def _remove(self, cars: np.ndarray) -> None:
        """Take distinct `cars` out (`leave` of each)."""
        self._steps[cars] += 2  # no contact of a car's last step carries over
        self._touching[cars] = 0
        self._active[cars] = False

    def _add(self, cars: np.ndarray) -> None:
        _insert(cars, self._poses, self._local, self._local_n, _COEF, self._fat, self._gen,
                self._steps, self._work)  # fmt: skip
        self._active[cars] = True

    def reset(self, states: np.ndarray, n: int) -> None:
        """World.reset(states, n): cars 0..n-1 at `states`, stepped once (tick 0)."""
        self._remove(np.flatnonzero(self._active))
        self._touching[:] = 0
        self._hit_tick[:] = -1
        self.tick = 0
        cars = np.arange(n)
        self._add(cars)  # the bodies are added where they last were, then moved
        self._poses[:n] = np.asarray(states, dtype=float)[:, :3]
        self._step(cars, np.ascontiguousarray(self._poses[:n]))

    def activate(self, cars: np.ndarray, states: np.ndarray) -> None:
        """World.activate: inactive `cars` back at `states`, driving from the next step."""
        cars = np.asarray(cars, dtype=np.intp).reshape(-1)
        self._add(cars)
        self._poses[cars] = np.asarray(states, dtype=float)[:, :3]
        self._touching[cars] = 0
        self._hit_tick[cars] = -1

    def deactivate(self, cars: np.ndarray) -> None:
        """World.deactivate: `cars` leave the spaces."""
        cars = np.asarray(cars, dtype=np.intp).reshape(-1)
        self._remove(cars[self._active[cars]])

    def step(self, new_states: np.ndarray, cars: np.ndarray) -> np.ndarray:
        """World.step(new_states, cars, checked=False) for `cars` (k,), which must be every
        active car: (k,) True where a car began touching a wall this tick or still does."""
        target = np.ascontiguousarray(np.asarray(new_states, dtype=float)[:, :3])
        cars = np.asarray(cars, dtype=np.intp).reshape(-1)
        hit = np.empty(cars.size, dtype=bool)
        head, tail = self.move_args(hit)
        code = move_cars(cars, target, *head, self.tick + 1, *tail)
        self.check(code, cars, target)
        self.tick += 1
        return hit

    def move_args(self, hit: np.ndarray) -> tuple[tuple, tuple]:
        """`move_cars`'s arguments after (cars, targets) and before and after the tick, with `hit`
        for the hits: a compiled caller's way to step (then `check` its code, count the tick)."""
        x0, y0, cell, nx, ny, start, ids = self._grid
        head = (
            self._poses, self._corner, self.max_substep, float(MAX_TRAVEL_SUBSTEPS),
            self._local, self._local_n, _COEF, self._seg, self._tn, self._sbb, x0, y0, cell,
            nx, ny, start, ids, self._fat, self._gen, self._pair_gen, self._pair_id,
            self._steps, self._contact_step, self._seen, self._near, self._touching,
            self._hit_tick,
        )  # fmt: skip
        return head, (hit, self._work, self._v, self._hull, self._other)

    @property
    def leave_args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(steps, touching, active): what `leave` changes when a compiled loop takes cars out."""
        return self._steps, self._touching, self._active

    def check(self, code: int, cars: np.ndarray, target: np.ndarray) -> None:
        """Raise World.step's ValueError for `move_cars`'s error `code` (0: none)."""
        if code == 1:
            raise ValueError("new_states must be finite")
        if code == 2:
            start = self._poses[cars]
            delta = target[:, :3] - start
            delta[:, 2] = (delta[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
            travel = np.hypot(delta[:, 0], delta[:, 1]) + self._corner * np.abs(delta[:, 2])
            raise ValueError(
                f"a car would move {travel.max():g} px in one tick, more than "
                f"{MAX_TRAVEL_SUBSTEPS} collision checks of {self.max_substep:g} px"
            )

    def _step(self, cars: np.ndarray, target: np.ndarray) -> None:
        """The spaces' step of World.reset: the tick stays."""
        hit = np.empty(cars.size, dtype=bool)
        head, tail = self.move_args(hit)
        self.check(move_cars(cars, target, *head, self.tick, *tail), cars, target)


@kernel(error_model="numpy")
def leave(car: int, steps: np.ndarray, touching: np.ndarray, active: np.ndarray) -> None:
    """World.deactivate of one car from compiled code: no contact carries over."""
    steps[car] += 2
    touching[car] = 0
    active[car] = False
