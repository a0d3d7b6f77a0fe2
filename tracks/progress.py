"""Geodesic progress: how far along a track a position is, measured around walls and obstacles.

A `ProgressField` is a grid of shortest-path distances [px] from every cell to the goal circle,
8-connected (a side step costs one cell, a diagonal step sqrt(2) cells). A cell is blocked when
its centre lies within `clearance` of any wall segment, obstacle edge or border edge, or inside
an obstacle; with a clearance of at least 0.75 cell no step between two free cells can cross a
wall (a wall that cuts a step passes within sqrt(2)/2 cell of one of its two centres), so no
path enters an obstacle's interior.

Progress is `total - distance_to_goal`, clipped to [0, total], where `total` is the distance
from the start: 0 at the start, `total` inside the goal. Positions between cell centres are
interpolated bilinearly from the free cells around them; positions with no free cell around them
(a car already in a wall) take the value of the nearest free cell a few cells away, and any
position further from every reached cell (beyond a wall, out of the corridor) the largest
distance of the field, so progress there is 0.

`goal_bearing` turns the field into route guidance: the angle from a car's heading to the
direction in which the geodesic distance falls fastest, towards the next point of the shortest
path around the walls (see its docstring).

`is_reachable` answers the solvability question with the same grid: is there a path from the
start to the goal whose every point keeps half the car's width from every segment?

Only numpy and numba here: no pymunk, no pygame, no scipy. The per-tick lookups
(`distance_to_goal`, `progress`) are one call of `field_lookup`, compiled by numba on first use
(`cache=True`, no fastmath), which repeats the numpy reference's floating-point operations in
order: the same values, bit for bit (`_distance_to_goal_numpy`, `_progress_numpy`; tested on
every built-in track).
"""

from __future__ import annotations

import functools
import heapq
import math
from dataclasses import dataclass

import numpy as np

from symnav.tracks.infra.jit import kernel
from symnav.tracks.model import CarFootprint, ParamError, Track

DEFAULT_CELL = 5.0  # [px]
MIN_CELL, MAX_CELL = 0.5, 100.0  # [px] bounds of a cell
MAX_GRID_CELLS = 4_000_000
"""Bound of a field's cells: building one of 4 M cells (2000 x 2000 px at 1 px) peaked at
264 MB and took 6.1 s here (docs/limits.md names the measurement)."""
MIN_CLEARANCE_CELLS = 0.75  # clearance / cell below which a diagonal step could cross a wall
FLAT_SLOPE = 1e-9  # [px/px] a distance slope at most this is flat: goal_bearing gives 0 there


@dataclass(frozen=True)
class _Grid:
    """Cell layout over the world: cell (row j, column i) has its centre at ((i+.5)c, (j+.5)c)."""

    cell: float
    rows: int
    cols: int

    @classmethod
    def over(cls, track: Track, cell: float) -> _Grid:
        return cls(
            cell, max(1, math.ceil(track.size[1] / cell)), max(1, math.ceil(track.size[0] / cell))
        )

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Centre coordinates (x of each column, y of each row) [px]."""
        return (np.arange(self.cols) + 0.5) * self.cell, (np.arange(self.rows) + 0.5) * self.cell


def blocked_cells(track: Track, cell: float, clearance: float) -> np.ndarray:
    """(rows, cols) True where a cell centre lies closer than `clearance` [px] to a segment,
    or inside an obstacle rectangle."""
    grid = _Grid.over(track, cell)
    xs, ys = grid.centres()
    blocked = np.zeros((grid.rows, grid.cols), dtype=bool)
    for ob in track.obstacles:
        # A centre on an obstacle's edge is within `clearance` of it: blocked below anyway.
        across = (xs > ob.x) & (xs < ob.x + ob.width)
        down = (ys > ob.y) & (ys < ob.y + ob.height)
        blocked |= down[:, None] & across[None, :]
    for x0, y0, x1, y1 in track.segments():
        # Only the cells in the segment's bounding box grown by the clearance can be blocked.
        i0 = max(0, math.floor((min(x0, x1) - clearance) / cell - 0.5))
        i1 = min(grid.cols, math.ceil((max(x0, x1) + clearance) / cell + 0.5))
        j0 = max(0, math.floor((min(y0, y1) - clearance) / cell - 0.5))
        j1 = min(grid.rows, math.ceil((max(y0, y1) + clearance) / cell + 0.5))
        if i0 >= i1 or j0 >= j1:
            continue
        px, py = xs[None, i0:i1], ys[j0:j1, None]  # (broadcast: meshgrid's values, uncopied)
        dx, dy = x1 - x0, y1 - y0
        t = np.clip(((px - x0) * dx + (py - y0) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        near = np.hypot(px - (x0 + t * dx), py - (y0 + t * dy)) < clearance
        blocked[j0:j1, i0:i1] |= near
    return blocked


def _goal_cells(track: Track, grid: _Grid) -> np.ndarray:
    """(rows, cols) True for cells whose centre lies in the goal circle, or that hold its centre."""
    xs, ys = grid.centres()
    inside = track.goal.contains(xs[None, :], ys[:, None])
    gx, gy = track.goal.position
    j = min(grid.rows - 1, max(0, int(gy // grid.cell)))
    i = min(grid.cols - 1, max(0, int(gx // grid.cell)))
    inside[j, i] = True
    return inside


def _smallest_cell(track: Track, cell: float) -> float:
    """The smallest cell, to 0.01 px, whose grid over `track` has at most MAX_GRID_CELLS."""
    smallest = max(cell, math.sqrt(track.size[0] * track.size[1] / MAX_GRID_CELLS))
    smallest = math.ceil(smallest * 100) / 100
    while _Grid.over(track, smallest).rows * _Grid.over(track, smallest).cols > MAX_GRID_CELLS:
        smallest = round(smallest + 0.01, 2)
    return smallest


def _check_clearance(cell: float, clearance: float) -> None:
    if not (cell > 0 and math.isfinite(cell)):
        raise ValueError(f"cell must be a positive number of px (got {cell})")
    if not clearance >= MIN_CLEARANCE_CELLS * cell:
        raise ValueError(
            f"clearance must be at least {MIN_CLEARANCE_CELLS} x cell = "
            f"{MIN_CLEARANCE_CELLS * cell:g} px so no step crosses a wall "
            f"(got {clearance})"
        )


def _dijkstra(free: np.ndarray, sources: np.ndarray, cell: float) -> np.ndarray:
    """Shortest 8-connected distances [px] from the source cells over the free cells (inf: none).

    The grid is padded with one blocked ring so that neighbour indices need no bounds checks.
    """
    rows, cols = free.shape
    width = cols + 2
    padded = np.zeros((rows + 2, width), dtype=bool)
    padded[1:-1, 1:-1] = free
    is_free = padded.ravel().tolist()
    dist = [math.inf] * len(is_free)
    diagonal = math.sqrt(2.0) * cell
    steps = [
        (-1, cell),
        (1, cell),
        (-width, cell),
        (width, cell),
        (-width - 1, diagonal),
        (-width + 1, diagonal),
        (width - 1, diagonal),
        (width + 1, diagonal),
    ]
    heap = []
    for j, i in zip(*np.nonzero(sources & free)):
        k = (int(j) + 1) * width + int(i) + 1
        dist[k] = 0.0
        heap.append((0.0, k))
    heapq.heapify(heap)
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        d, k = pop(heap)
        if d > dist[k]:
            continue
        for offset, cost in steps:
            n = k + offset
            if is_free[n] and d + cost < dist[n]:
                dist[n] = d + cost
                push(heap, (d + cost, n))
    return np.array(dist).reshape(rows + 2, width)[1:-1, 1:-1]


def _fill_from_neighbours(values: np.ndarray, rings: int) -> np.ndarray:
    """Fill non-finite cells up to `rings` steps from a finite one with the value of the nearest
    finite cell (the smallest, on ties); cells further away get the largest finite value."""
    out = values.copy()
    rows, cols = out.shape
    padded = np.full((rows + 2, cols + 2), np.inf)
    for _ in range(rings):
        missing = ~np.isfinite(out)
        if not missing.any():
            return out
        padded[1:-1, 1:-1] = out
        best = np.full_like(out, np.inf)
        for dj in (0, 1, 2):
            for di in (0, 1, 2):
                np.minimum(best, padded[dj : dj + rows, di : di + cols], out=best)
        out[missing] = best[missing]
    finite = np.isfinite(out)
    out[~finite] = out[finite].max() if finite.any() else 0.0
    return out


@dataclass(frozen=True, eq=False)
class ProgressField:
    """Geodesic distance to the goal on a grid over one track; see the module docstring."""

    track: Track
    cell: float  # [px]
    clearance: float  # [px]
    distance: np.ndarray  # (rows, cols) [px] to the goal circle; inf in blocked/unreached cells
    filled: np.ndarray  # (rows, cols) [px] like `distance`, non-finite cells filled from nearby
    total: float  # [px] geodesic distance from the start to the goal circle

    @classmethod
    def build(
        cls, track: Track, cell: float = DEFAULT_CELL, clearance: float | None = None
    ) -> ProgressField:
        """Compute the field. `clearance` [px] defaults to 0.75 cell; it may not be smaller.

        Raises ParamError naming progress_cell when the grid is too large or no free cell
        joins the start to the goal.
        """
        clearance = MIN_CLEARANCE_CELLS * cell if clearance is None else float(clearance)
        _check_clearance(cell, clearance)
        grid = _Grid.over(track, cell)
        if grid.rows * grid.cols > MAX_GRID_CELLS:
            smallest = _smallest_cell(track, cell)
            cells = grid.rows * grid.cols
            raise ParamError(
                "progress_cell",
                f"a {cell:g} px grid over the {track.size[0]:g} x {track.size[1]:g} px world of "
                f"{track.name!r} has {cells} cells (~{cells * 60 / 2**20:.0f} MB), "
                f"more than {MAX_GRID_CELLS}; use a cell of at least {smallest:.2f} px",
            )
        free = ~blocked_cells(track, cell, clearance)
        goal = _goal_cells(track, grid) & free
        if not goal.any():
            raise ParamError(
                "progress_cell",
                f"track {track.name!r}: the goal circle holds no free grid cell "
                f"(cell {cell:g} px, clearance {clearance:g} px)",
            )
        distance = _dijkstra(free, goal, cell)
        filled = _fill_from_neighbours(distance, rings=math.ceil(clearance / cell) + 2)
        field = cls(track, float(cell), clearance, distance, filled, total=0.0)
        sx, sy = track.start.position
        total = float(field._interpolate(np.array([sx]), np.array([sy]), strict=True)[0])
        if not math.isfinite(total):
            raise ParamError(
                "progress_cell",
                f"track {track.name!r}: the goal cannot be reached from the start "
                f"on a {cell:g} px grid with {clearance:g} px clearance",
            )
        object.__setattr__(field, "total", total)
        return field

    @functools.cached_property
    def _tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """Flat lookup tables padded by edge copies (1 cell before, 2 after on each axis), so
        that the four neighbours of any clipped position index them without clipping:
        (reached 0/1, distance or 0, filled distance, row stride)."""
        reached = np.isfinite(self.distance)
        pad = ((1, 2), (1, 2))
        weight = np.pad(reached.astype(float), pad, mode="edge")
        value = np.pad(np.where(reached, self.distance, 0.0), pad, mode="edge")
        filled = np.pad(self.filled, pad, mode="edge")
        return weight.ravel(), value.ravel(), filled.ravel(), weight.shape[1]

    def _interpolate(self, x: np.ndarray, y: np.ndarray, strict: bool = False) -> np.ndarray:
        """Bilinear interpolation over the reached cells around each point; with `strict`,
        inf where none is reached, else the filled value of the cell holding the point."""
        rows, cols = self.distance.shape
        weight, value, filled, stride = self._tables
        # Positions off the grid are clipped to just outside it (this also keeps casts in range).
        u = np.clip(x / self.cell - 0.5, -1.0, cols)
        v = np.clip(y / self.cell - 0.5, -1.0, rows)
        i0, j0 = np.floor(u), np.floor(v)
        fu, fv = u - i0, v - j0
        k = (j0.astype(np.int64) + 1) * stride + (i0.astype(np.int64) + 1)
        total_w = np.zeros_like(u)
        total_wd = np.zeros_like(u)
        for offset, w in (
            (0, (1 - fu) * (1 - fv)),
            (1, fu * (1 - fv)),
            (stride, (1 - fu) * fv),
            (stride + 1, fu * fv),
        ):
            total_w += w * weight[k + offset]
            total_wd += w * value[k + offset]
        has = total_w > 0
        out = np.where(has, total_wd / np.where(has, total_w, 1.0), np.inf)
        if not strict:
            centre = (np.floor(v + 0.5).astype(np.int64) + 1) * stride + (
                np.floor(u + 0.5).astype(np.int64) + 1
            )
            out = np.where(has, out, filled[centre])
        return out

    @functools.cached_property
    def _kernel_args(self) -> tuple:
        """The arguments of :func:`field_lookup` after the positions, the mode and the output."""
        weight, value, filled, stride = self._tables
        rows, cols = self.distance.shape
        width, height = self.track.size
        gx, gy = self.track.goal.position
        r = self.track.goal.radius
        return (weight, value, filled, int(stride), float(self.cell), int(rows), int(cols),
                float(width), float(height), float(gx), float(gy), float(r * r))  # fmt: skip

    def _query(self, x, y, progress: bool) -> np.ndarray:
        """distance_to_goal (or, with `progress`, progress): one call of the compiled
        `field_lookup`."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if x.shape != y.shape:
            x, y = np.broadcast_arrays(x, y)
        shape = x.shape
        xs = np.ascontiguousarray(x).reshape(-1)
        ys = np.ascontiguousarray(y).reshape(-1)
        out = np.empty(xs.shape[0])
        _lookup_kernel()(xs, ys, progress, out, *self._kernel_args, self.total)
        return out.reshape(shape)

    def distance_to_goal(self, x, y) -> np.ndarray:
        """Geodesic distance [px] from positions (x, y) [px] to the goal circle; 0 inside it.

        Finite for every finite position, in the world or not; NaN where x or y is NaN/inf.
        Compiled: the same values, bit for bit, as :meth:`_distance_to_goal_numpy`."""
        return self._query(x, y, False)

    def progress(self, x, y) -> np.ndarray:
        """How far along the track [px]: total - distance_to_goal, clipped to [0, total]
        (NaN where a coordinate is not finite)."""
        return self._query(x, y, True)

    def goal_bearing(self, x, y, heading) -> np.ndarray:
        """Bearing [rad] in (-pi, pi] from the heading [rad] of cars at (x, y) [px] to the goal
        along the geodesic path: the direction in which the distance to the goal falls fastest.

        The direction is minus the gradient of :meth:`distance_to_goal`, by central differences
        at +-one cell in x and in y, and the bearing is ``wrap(atan2(-gy, -gx) - heading)``: the
        angle convention of the beams (physics.sensors: a beam's world angle is the heading plus
        its offset), so a bearing equal to a beam's offset points along that beam; positive
        bearings lie on the side of the positive offsets, the last beams (the car's right on
        screen, where y points down). Where the gradient is flat (slope at most FLAT_SLOPE:
        inside the goal, on a plateau of filled cells deep in a wall) or not finite (a
        non-finite position), 0.0; a non-finite heading gives NaN. The arguments broadcast; the
        result has their shape.

        Why the geodesic direction and not the straight line to the goal: in a maze the straight
        line points through walls, and at a junction it may point down the branch that leads
        away; the geodesic direction tells which way round the walls and which branch of a
        junction leads to the goal. It is privileged map knowledge, like route guidance, not a
        sensor reading. On the 8-connected grid the distance is an octile metric in open space,
        so the direction is coarse there (it can be off the true shortest-path direction by up
        to 22.5 deg); along corridors and round corners it follows the path.
        """
        x, y, heading = np.broadcast_arrays(
            np.asarray(x, dtype=np.float64),
            np.asarray(y, dtype=np.float64),
            np.asarray(heading, dtype=np.float64),
        )
        shape = x.shape
        xs, ys, hs = x.reshape(-1), y.reshape(-1), heading.reshape(-1)
        c = self.cell
        # One lookup of the four neighbours of every car: (x+c, y), (x-c, y), (x, y+c), (x, y-c).
        d = self.distance_to_goal(
            np.concatenate((xs + c, xs - c, xs, xs)), np.concatenate((ys, ys, ys + c, ys - c))
        ).reshape(4, -1)
        gx, gy = d[0] - d[1], d[2] - d[3]  # 2c times the gradient: the factor keeps its direction
        with np.errstate(invalid="ignore"):
            steep = np.hypot(gx, gy) > FLAT_SLOPE * 2.0 * c  # False for NaN as well
        angle = np.arctan2(-np.where(steep, gy, 0.0), -np.where(steep, gx, -1.0)) - hs
        return np.where(steep, _wrap_angle(angle), 0.0).reshape(shape)

    def _distance_to_goal_numpy(self, x, y) -> np.ndarray:
        """The numpy reference of :meth:`distance_to_goal` (the compiled path must equal it)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        known = np.isfinite(x) & np.isfinite(y)
        # Clipping to just beyond the world changes neither the grid cell nor goal membership.
        width, height = self.track.size
        xs = np.clip(np.where(known, x, 0.0), -self.cell, width + self.cell)
        ys = np.clip(np.where(known, y, 0.0), -self.cell, height + self.cell)
        d = self._interpolate(xs.ravel(), ys.ravel()).reshape(x.shape)
        d = np.where(self.track.goal.contains(xs, ys), 0.0, d)
        return np.where(known, d, np.nan)

    def _progress_numpy(self, x, y) -> np.ndarray:
        """The numpy reference of :meth:`progress`."""
        return np.clip(self.total - self._distance_to_goal_numpy(x, y), 0.0, self.total)


def field_lookup(
    x: np.ndarray, y: np.ndarray, progress: bool, out: np.ndarray, weight: np.ndarray,
    value: np.ndarray, filled: np.ndarray, stride: int, cell: float, rows: int, cols: int,
    width: float, height: float, gx: float, gy: float, r2: float, total: float,
) -> None:  # fmt: skip
    """`ProgressField._distance_to_goal_numpy` (or `_progress_numpy`) point by point, repeating
    its floating-point operations in its order (no fastmath), so the values are the same."""
    for n in range(x.shape[0]):
        px, py = x[n], y[n]
        if not (math.isfinite(px) and math.isfinite(py)):
            out[n] = np.nan
            continue
        # distance_to_goal's clip to just beyond the world, then _interpolate's to the grid
        px = min(max(px, -cell), width + cell)
        py = min(max(py, -cell), height + cell)
        dx, dy = px - gx, py - gy
        if dx * dx + dy * dy <= r2:
            d = 0.0
        else:
            u = min(max(px / cell - 0.5, -1.0), float(cols))
            v = min(max(py / cell - 0.5, -1.0), float(rows))
            i0, j0 = math.floor(u), math.floor(v)
            fu, fv = u - i0, v - j0
            k = (int(j0) + 1) * stride + (int(i0) + 1)
            w00, w10 = (1 - fu) * (1 - fv), fu * (1 - fv)
            w01, w11 = (1 - fu) * fv, fu * fv
            total_w = 0.0 + w00 * weight[k]
            total_w += w10 * weight[k + 1]
            total_w += w01 * weight[k + stride]
            total_w += w11 * weight[k + stride + 1]
            total_wd = 0.0 + w00 * value[k]
            total_wd += w10 * value[k + 1]
            total_wd += w01 * value[k + stride]
            total_wd += w11 * value[k + stride + 1]
            if total_w > 0:
                d = total_wd / total_w
            else:
                d = filled[(int(math.floor(v + 0.5)) + 1) * stride + int(math.floor(u + 0.5)) + 1]
        if progress:  # np.clip(total - d, 0, total): maximum, then minimum
            d = total - d
            d = d if d > 0.0 else 0.0
            d = d if d < total else total
        out[n] = d


@functools.cache
def _lookup_kernel():
    """:func:`field_lookup` compiled by numba on first use (numba is imported only when needed)."""
    return kernel(field_lookup, error_model="numpy")


def _wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles [rad] wrapped into (-pi, pi] (NaN stays NaN)."""
    out = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return np.where(out <= -np.pi, out + 2.0 * np.pi, out)


def straight_progress(track: Track, x, y) -> np.ndarray:
    """The paper's literal reading: Euclidean distance [px] of (x, y) [px] from the start."""
    sx, sy = track.start.position
    return np.hypot(np.asarray(x, dtype=float) - sx, np.asarray(y, dtype=float) - sy)


def progress_field(track: Track, cell: float = DEFAULT_CELL) -> ProgressField:
    """The ProgressField of a track, built once per (track, cell) in this process.

    Tracks are frozen values: equal tracks (whatever file they came from) share one field."""
    return _cached_field(track, float(cell))


@functools.lru_cache(maxsize=16)  # a field of a 1160 x 760 px map holds ~0.6 MB
def _cached_field(track: Track, cell: float) -> ProgressField:
    return ProgressField.build(track, cell)


def is_reachable(track: Track, footprint: CarFootprint, cell: float = DEFAULT_CELL) -> bool:
    """True when a car `footprint.width` wide can drive from the start into the goal circle.

    The car's centre must keep footprint.width / 2 from every segment and stay out of every
    obstacle; this is checked on a grid of `cell` px, so a gap is judged to within about one
    cell.
    """
    clearance = max(footprint.width / 2.0, MIN_CLEARANCE_CELLS * cell)
    grid = _Grid.over(track, cell)
    free = ~blocked_cells(track, cell, clearance)
    goal = _goal_cells(track, grid) & free
    if not goal.any():
        return False
    reached = _flood(free, goal)
    # The start's own cell centre may lie in the clearance band while the start itself is clear.
    # Any cell centre closer to the start than the clearance is joined to it by a straight line
    # that no wall crosses (a clear start keeps `clearance` from every segment), and the centre of
    # the cell holding the start is always that close (clearance >= 0.75 cell > cell / sqrt(2)).
    xs, ys = grid.centres()
    sx, sy = track.start.position
    near = np.hypot(xs[None, :] - sx, ys[:, None] - sy) < clearance
    return bool((reached & near).any())


def _flood(free: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """(rows, cols) True for the free cells 8-connected to a source cell."""
    rows, cols = free.shape
    width = cols + 2
    padded = np.zeros((rows + 2, width), dtype=bool)
    padded[1:-1, 1:-1] = free
    open_ = padded.ravel().tolist()
    seen = [False] * len(open_)
    stack = []
    for j, i in zip(*np.nonzero(sources & free)):
        k = (int(j) + 1) * width + int(i) + 1
        seen[k] = True
        stack.append(k)
    offsets = (-1, 1, -width, width, -width - 1, -width + 1, width - 1, width + 1)
    while stack:
        k = stack.pop()
        for offset in offsets:
            n = k + offset
            if open_[n] and not seen[n]:
                seen[n] = True
                stack.append(n)
    return np.array(seen).reshape(rows + 2, width)[1:-1, 1:-1]
