"""Route bearing: the angle from a car's heading to a look-ahead point of its route to the goal.

`ProgressField.goal_bearing` follows the local gradient of an 8-connected distance, so it only
takes the eight directions 22.5 + k 45 deg and, in a straight corridor, reads a constant 22.5 deg
towards the inner wall of the next turn. A `RouteField` instead stores, for every grid cell, a
target point, and the bearing is the angle to it:

1. The distance [px] of every cell centre to the nearest wall segment, obstacle edge or border
   edge (0 inside an obstacle), capped at half a lane (`_wall_distance`).
2. A cell's *level*: how many of the clearances (the car's half width + `margin`, + margin / 2,
   the half width, 0.75 cell) its centre keeps; level 0 cells are blocked.
3. A weighted 8-connected geodesic distance to the goal over the level >= 1 cells, each step's
   length times ``1 + CENTRE_WEIGHT (1 - d / cap)^2`` averaged over its two cells, so that routes
   keep to the middle of a lane (d = cap) and cut corners only as far as that pays.
4. A cell's target: among the cells within LOOKAHEAD px whose digital line of sight from it
   crosses only cells of at least its own level, the one nearest the goal (exact ties: the mean
   of their offsets). Where none is nearer the goal than the cell itself, the level drops by one
   and the search repeats, so a narrow passage still gets a route; where none is found at level
   1 (the goal, cells cut off from it) the cell has no target and the bearing is 0.

On the centre line of a straight corridor the target lies LOOKAHEAD px straight ahead, so the
bearing is about 0; over the last LOOKAHEAD px before a turn the target moves round the corner
and the bearing grows towards the turn's side. The construction is mirror-symmetric: wall
distances are computed in a form that negates exactly under x -> width - x, the distance's
Bellman equation is symmetric, line-of-sight rounding is half away from zero and ties are
averaged over integer offsets, so the target tables of a mirrored track are the mirrored tables,
bit for bit (when the world's width is a whole number of cells and the coordinates are exact
binary fractions). The bearing itself then negates to the rounding of atan2 and of pi - heading.

Built once per (track, cell) and cached, like `progress_field`; the heavy passes are numba
kernels through `symnav.tracks.infra.jit.kernel`.
"""

from __future__ import annotations

import functools
import heapq
import math
from dataclasses import dataclass

import numpy as np

from symnav.tracks.infra.jit import kernel
from symnav.tracks.model import CarFootprint, ParamError, Track
from symnav.tracks.progress import (
    DEFAULT_CELL,
    MAX_GRID_CELLS,
    MIN_CLEARANCE_CELLS,
    _goal_cells,
    _Grid,
)

DEFAULT_MARGIN = 8.0  # [px] clearance beyond the car's half width the route prefers
LOOKAHEAD = 100.0  # [px] radius within which a cell's target is sought
CENTRE_WEIGHT = 1.0  # [1] extra cost per px of a step against a wall, over one in mid-lane
SOFTNESS = 10.0  # [px] a visible cell's weight in the target is exp(-(its distance - best) / this)


@dataclass(frozen=True, eq=False)
class RouteField:
    """Per-cell route targets over one track; see the module docstring."""

    track: Track
    cell: float  # [px]
    clearances: tuple[float, ...]  # [px] of levels 1, 2, ... (increasing)
    distance: np.ndarray  # (rows, cols) [px] weighted geodesic distance; inf where unreached
    level: np.ndarray  # (rows, cols) int: how many clearances the cell centre keeps
    offset: np.ndarray  # (rows, cols, 2) [cells] target minus cell centre (di, dj); NaN: none

    @classmethod
    def build(
        cls,
        track: Track,
        cell: float = DEFAULT_CELL,
        footprint: CarFootprint | None = None,
        margin: float = DEFAULT_MARGIN,
        lookahead: float = LOOKAHEAD,
    ) -> RouteField:
        """Compute the targets on a grid of `cell` [px] for a car of `footprint` (default the
        default car) keeping `margin` [px] where it can, looking `lookahead` [px] ahead.

        Raises ParamError naming progress_cell when the grid is too large or the goal holds
        no free cell."""
        if not (cell > 0 and math.isfinite(cell)):
            raise ParamError("progress_cell", f"must be a positive number of px (got {cell!r})")
        half = (footprint or CarFootprint()).width / 2.0
        base = MIN_CLEARANCE_CELLS * cell
        clearances = tuple(sorted({base, *(c for c in (half, half + margin / 2, half + margin)
                                          if c > base)}))  # fmt: skip
        grid = _Grid.over(track, cell)
        if grid.rows * grid.cols > MAX_GRID_CELLS:
            raise ParamError(
                "progress_cell",
                f"a {cell:g} px grid over {track.name!r} has {grid.rows * grid.cols} cells, "
                f"more than {MAX_GRID_CELLS}",
            )
        cap = max(track.lane_width / 2.0, clearances[-1])
        wall = _wall_distance(track, grid, cap)
        level = np.zeros(wall.shape, dtype=np.int64)
        for c in clearances:
            level += wall >= c
        free = level >= 1
        goal = _goal_cells(track, grid) & free
        if not goal.any():
            raise ParamError(
                "progress_cell",
                f"track {track.name!r}: the goal circle holds no free grid cell (cell {cell:g} px)",
            )
        weight = 1.0 + CENTRE_WEIGHT * (1.0 - wall / cap) ** 2
        distance = np.full(grid.rows * grid.cols, np.inf)
        _dijkstra_kernel()(free.ravel(), goal.ravel(), weight.ravel(), grid.cols, cell, distance)
        distance = distance.reshape(grid.rows, grid.cols)
        di, dj, parent, mate = _disc(lookahead / cell)
        offset = np.full((grid.rows, grid.cols, 2), np.nan)
        _targets_kernel()(distance, level, di, dj, parent, mate, SOFTNESS, offset)
        return cls(track, float(cell), clearances, distance, level, offset)

    def bearing(self, x, y, heading) -> np.ndarray:
        """Bearing [rad] in (-pi, pi] from the heading [rad] of cars at (x, y) [px] to the target
        of the cell holding them, in the beams' angle convention (as `goal_bearing`).

        0.0 where the cell has no target (the goal, blocked or unreached cells, off the world)
        or a coordinate is not finite; NaN for a non-finite heading. The arguments broadcast."""
        x, y, heading = np.broadcast_arrays(
            np.asarray(x, dtype=np.float64),
            np.asarray(y, dtype=np.float64),
            np.asarray(heading, dtype=np.float64),
        )
        shape = x.shape
        out = np.empty(x.size)
        _bearing_kernel()(
            np.ascontiguousarray(x).reshape(-1),
            np.ascontiguousarray(y).reshape(-1),
            np.ascontiguousarray(heading).reshape(-1),
            self.offset,
            self.cell,
            out,
        )
        return out.reshape(shape)

    def target(self, x, y) -> np.ndarray:
        """(..., 2) target points [px] of the cells holding (x, y) [px]; NaN where none."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        rows, cols = self.level.shape
        i = np.floor(np.nan_to_num(x, nan=-1.0) / self.cell)
        j = np.floor(np.nan_to_num(y, nan=-1.0) / self.cell)
        inside = (i >= 0) & (i < cols) & (j >= 0) & (j < rows)
        ii, jj = np.where(inside, i, 0).astype(int), np.where(inside, j, 0).astype(int)
        off = self.offset[jj, ii]
        tx = (ii + 0.5 + off[..., 0]) * self.cell
        ty = (jj + 0.5 + off[..., 1]) * self.cell
        return np.where(inside[..., None], np.stack([tx, ty], axis=-1), np.nan)


def _wall_distance(track: Track, grid: _Grid, cap: float) -> np.ndarray:
    """(rows, cols) distance [px] of each cell centre to the nearest segment, at most `cap`;
    0 strictly inside an obstacle. Mirror-exact: each distance is computed from differences
    that negate exactly under x -> width - x (endpoints ordered by y; axis-parallel segments
    by clamping)."""
    cell = grid.cell
    xs, ys = grid.centres()
    out = np.full((grid.rows, grid.cols), float(cap))
    for x0, y0, x1, y1 in track.segments():
        if (y1, x1) < (y0, x0):
            x0, y0, x1, y1 = x1, y1, x0, y0
        i0 = max(0, math.floor((min(x0, x1) - cap) / cell - 0.5))
        i1 = min(grid.cols, math.ceil((max(x0, x1) + cap) / cell + 0.5))
        j0 = max(0, math.floor((y0 - cap) / cell - 0.5))
        j1 = min(grid.rows, math.ceil((y1 + cap) / cell + 0.5))
        if i0 >= i1 or j0 >= j1:
            continue
        px, py = np.meshgrid(xs[i0:i1], ys[j0:j1])
        dx, dy = x1 - x0, y1 - y0
        if dy == 0.0:  # horizontal: |py - y0| across, the overhang beyond either end along
            rx = np.maximum(np.maximum(min(x0, x1) - px, px - max(x0, x1)), 0.0)
            ry = py - y0
        elif dx == 0.0:
            rx = px - x0
            ry = np.maximum(np.maximum(y0 - py, py - y1), 0.0)
        else:
            ex, ey = px - x0, py - y0
            t = np.clip((ex * dx + ey * dy) / (dx * dx + dy * dy), 0.0, 1.0)
            rx, ry = ex - t * dx, ey - t * dy
        np.minimum(out[j0:j1, i0:i1], np.hypot(rx, ry), out=out[j0:j1, i0:i1])
    for ob in track.obstacles:
        across = (xs > ob.x) & (xs < ob.x + ob.width)
        down = (ys > ob.y) & (ys < ob.y + ob.height)
        out[down[:, None] & across[None, :]] = 0.0
    return out


def _disc(radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cell offsets (di, dj) within `radius` [cells], ordered by Chebyshev ring (mirror pairs
    side by side); each offset's parent, the index of the offset one step back towards (0, 0)
    along the digital line, rounded half away from zero (so mirrored offsets have mirrored
    parents); and its mate, the index of (-di, dj)."""
    r = max(1, math.floor(radius))
    pairs = [(a, b) for a in range(-r, r + 1) for b in range(-r, r + 1) if a * a + b * b <= r * r]
    pairs.sort(key=lambda p: (max(abs(p[0]), abs(p[1])), p[1], abs(p[0]), p[0]))
    index = {p: k for k, p in enumerate(pairs)}

    def back(a: int, b: int) -> tuple[int, int]:
        if abs(a) >= abs(b):
            n = abs(a)
            s = b * (n - 1) / n
            return a - (a > 0) + (a < 0), int(math.copysign(math.floor(abs(s) + 0.5), s))
        bb, aa = back(b, a)
        return aa, bb

    parent = np.array([index[back(a, b)] if (a, b) != (0, 0) else 0 for a, b in pairs])
    mate = np.array([index[(-a, b)] for a, b in pairs], dtype=np.int64)
    di = np.array([a for a, _ in pairs], dtype=np.int64)
    dj = np.array([b for _, b in pairs], dtype=np.int64)
    return di, dj, parent.astype(np.int64), mate


def _dijkstra(
    free: np.ndarray, goal: np.ndarray, weight: np.ndarray, cols: int, cell: float,
    dist: np.ndarray,
) -> None:  # fmt: skip
    """Weighted 8-connected distances [px] from the goal cells into `dist` (inf: unreached);
    a step costs its length times the mean weight of its two cells."""
    n = free.shape[0]
    rows = n // cols
    diagonal = math.sqrt(2.0) * cell
    heap = [(0.0, 0)]
    heap.pop()
    for k in range(n):
        if goal[k]:
            dist[k] = 0.0
            heap.append((0.0, k))
    heapq.heapify(heap)
    while heap:
        d, k = heapq.heappop(heap)
        if d > dist[k]:
            continue
        j, i = k // cols, k % cols
        for dj in range(-1, 2):
            for di in range(-1, 2):
                if di == 0 and dj == 0:
                    continue
                jj, ii = j + dj, i + di
                if jj < 0 or jj >= rows or ii < 0 or ii >= cols:
                    continue
                m = jj * cols + ii
                if not free[m]:
                    continue
                step = cell if di == 0 or dj == 0 else diagonal
                nd = d + step * (0.5 * (weight[k] + weight[m]))
                if nd < dist[m]:
                    dist[m] = nd
                    heapq.heappush(heap, (nd, m))


def _targets(
    dist: np.ndarray, level: np.ndarray, di: np.ndarray, dj: np.ndarray, parent: np.ndarray,
    mate: np.ndarray, softness: float, offset: np.ndarray,
) -> None:  # fmt: skip
    """Each reached cell's target offset [cells] into `offset` (rows, cols, 2); see step 4 of
    the module docstring. Offsets (-a, b) and (a, b) are summed as a pair, `a (w+ - w-)`, in
    the fixed order of the disc, so mirrored weights give exactly negated sums."""
    rows, cols = dist.shape
    count = di.shape[0]
    seen = np.zeros(count, dtype=np.bool_)
    gap = np.zeros(count)
    for j in range(rows):
        for i in range(cols):
            here = dist[j, i]
            if not math.isfinite(here):
                continue
            threshold = level[j, i]
            while threshold >= 1:
                best = here
                seen[0] = True
                for m in range(1, count):
                    ii, jj = i + di[m], j + dj[m]
                    ok = (
                        seen[parent[m]] and 0 <= ii < cols and 0 <= jj < rows
                        and level[jj, ii] >= threshold
                    )  # fmt: skip
                    seen[m] = ok
                    if ok:
                        gap[m] = dist[jj, ii]
                        best = min(best, gap[m])
                if best < here:
                    total, sum_i, sum_j = 0.0, 0.0, 0.0
                    for m in range(1, count):
                        if di[m] < 0:
                            continue  # summed with its mate (a > 0)
                        wp = math.exp((best - gap[m]) / softness) if seen[m] else 0.0
                        if di[m] == 0:
                            total += wp
                            sum_j += dj[m] * wp
                            continue
                        n = mate[m]
                        wn = math.exp((best - gap[n]) / softness) if seen[n] else 0.0
                        total += wp + wn
                        sum_i += di[m] * (wp - wn)
                        sum_j += dj[m] * (wp + wn)
                    offset[j, i, 0] = sum_i / total
                    offset[j, i, 1] = sum_j / total
                    break
                threshold -= 1


def route_bearing(
    x: np.ndarray, y: np.ndarray, heading: np.ndarray, offset: np.ndarray, cell: float,
    out: np.ndarray,
) -> None:  # fmt: skip
    """`RouteField.bearing` car by car."""
    rows, cols = offset.shape[0], offset.shape[1]
    for n in range(x.shape[0]):
        px, py, h = x[n], y[n], heading[n]
        if not math.isfinite(h):
            out[n] = np.nan
            continue
        out[n] = 0.0
        if not (math.isfinite(px) and math.isfinite(py)):
            continue
        u, v = math.floor(px / cell), math.floor(py / cell)
        if u < 0 or u >= cols or v < 0 or v >= rows:
            continue
        i, j = int(u), int(v)
        oi, oj = offset[j, i, 0], offset[j, i, 1]
        if math.isnan(oi):
            continue
        tx, ty = (i + 0.5 + oi) * cell, (j + 0.5 + oj) * cell
        if u * cell == px and i > 0 and not math.isnan(offset[j, i - 1, 0]):
            # On the line between two columns: the mean of both cells' targets, so that the
            # mirrored position (on the mirrored line) sees the mirrored target.
            tx = 0.5 * (tx + (i - 0.5 + offset[j, i - 1, 0]) * cell)
            ty = 0.5 * (ty + (j + 0.5 + offset[j, i - 1, 1]) * cell)
        a = math.atan2(ty - py, tx - px) - h
        a = math.pi - (math.pi - a) % (2.0 * math.pi)
        out[n] = a + 2.0 * math.pi if a <= -math.pi else a


@functools.cache
def _dijkstra_kernel():
    return kernel(_dijkstra)


@functools.cache
def _targets_kernel():
    return kernel(_targets)


@functools.cache
def _bearing_kernel():
    return kernel(route_bearing, error_model="numpy")


def route_field(track: Track, cell: float = DEFAULT_CELL) -> RouteField:
    """The RouteField of a track for the default car, built once per (track, cell) in this
    process (equal tracks share one)."""
    return _cached_route(track, float(cell))


@functools.lru_cache(maxsize=16)
def _cached_route(track: Track, cell: float) -> RouteField:
    return RouteField.build(track, cell)
