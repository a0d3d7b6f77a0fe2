"""A batched ray kernel over static wall segments: every beam of every car in one call.

`BatchedRaycaster` answers what pymunk's `Space.segment_query_first(origin, end, 0,
ShapeFilter())` answers on a space whose only shapes are static radius-0 `pymunk.Segment`s,
for N origins x B beams at once, compiled by numba (`cache=True`, no fastmath, one thread).

How: the segments are binned once into a uniform grid (cells of max_range / 2). For each car
the grid yields the segments within `max_range` of its origin that its beam fan can reach (a
few on corridor tracks), split into those nearer and farther than max_range / 2. All B beams
are tested against the near ones, then only the beams still open against the far ones;
candidate-major, so the inner loop runs over beams, has no branches and vectorises. Every
test repeats Chipmunk's own floating-point operations in Chipmunk's order, so the readings
are pymunk's, grazing rays included (tested to 1e-6 px). They are bit for bit the same but for
about 4 beams in a million, 1 ulp apart (< 1e-13 px): where two walls are hit at the same point
with alphas an ulp apart, pymunk's tree can skip the box entered at its current best alpha
and keep the larger one; the kernel always keeps the smaller.

Conventions (Chipmunk's: cpShapeSegmentQuery, cpSegmentShapeSegmentQuery, cpBBSegmentQuery,
cpBBTree's segment query and cpSpaceSegmentQueryFirst, as in pymunk 7 / Munk2D):

- Beam b of car n points at angle `headings[n] + offsets[b]` [rad] (screen convention: x
  right, y down); its end is `origin + max_range * (cos, sin)` in float64 with libm's cos and
  sin (the same values as numpy's and the `math` module's here). The reading is
  `alpha * max_range` [px], alpha being Chipmunk's hit fraction along origin -> end.
- No hit reads exactly `max_range`. Chipmunk keeps only hits with alpha < 1, so a wall exactly
  at the tip of a beam is not hit.
- A beam whose origin lies on a segment (Chipmunk's closest point on the segment to the origin
  equals the origin) reads 0, whatever its direction.
- Otherwise a segment is hit when the beam's line separates its endpoints or touches one (the
  product of the two cross products is <= 0) and origin and tip lie strictly on opposite
  sides of the segment's line. So a beam through an endpoint, or through the corner where two
  walls meet, hits; a beam along a wall, a beam parallel to a wall, and a beam starting on a
  wall's line beyond the wall's end do not hit that wall.
- A hit also needs the beam to meet the segment's bounding box by Chipmunk's slab test, which
  pymunk's bounding-box tree applies to every leaf when the space holds more than one shape;
  it can reject a beam that grazes an endpoint by less than a rounding error.
- The segment normal is Chipmunk's `rperp(normalize(b - a))`, with its `DBL_MIN` guard.
- Non-finite origins or headings read NaN.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Protocol

import numpy as np

from symnav.tracks.infra.jit import kernel

_DBL_MIN = 2.2250738585072014e-308  # CPFLOAT_MIN, the div-by-zero guard in cpvnormalize
_PAD_REL = 1e-7  # slack of every conservative cull, relative to the world size + 1 [px]


class Rangefinder(Protocol):
    """Anything that measures ranges (N, B) [px] from origins (N, 2) [px] and headings (N,)."""

    def measure(self, origins: np.ndarray, headings: np.ndarray) -> np.ndarray: ...


def segment_normals(segments: np.ndarray) -> np.ndarray:
    """Unit normals (M, 2) of segments (M, 4) exactly as Chipmunk stores them (`seg->n`)."""
    dx = segments[:, 2] - segments[:, 0]
    dy = segments[:, 3] - segments[:, 1]
    inv = 1.0 / (np.sqrt(dx * dx + dy * dy) + _DBL_MIN)
    return np.stack((dy * inv, -(dx * inv)), axis=1)


class _Grid(NamedTuple):
    """nx x ny square cells of edge `cell` [px] from (x0, y0), row-major.

    Cell c lists the segment ids ids[start[c]:start[c+1]]: every segment passing within `pad`
    [px] of the cell.
    """

    x0: float
    y0: float
    cell: float
    nx: int
    ny: int
    pad: float
    start: np.ndarray
    ids: np.ndarray


def _build_grid(segments: np.ndarray, cell: float) -> _Grid:
    """Bin every segment into every cell it passes within a small pad of."""
    if len(segments) == 0:
        return _Grid(0.0, 0.0, cell, 1, 1, 0.0, np.zeros(2, np.int64), np.zeros(0, np.int64))
    normals = segment_normals(segments)
    lo = np.minimum(segments[:, :2], segments[:, 2:])
    hi = np.maximum(segments[:, :2], segments[:, 2:])
    pad = _PAD_REL * (float((hi.max(axis=0) - lo.min(axis=0)).max()) + 1.0)
    x0, y0 = lo.min(axis=0) - 2.0 * pad
    w, h = hi.max(axis=0) + 2.0 * pad - (x0, y0)
    cell = max(cell, math.sqrt(w * h / max(4096, 16 * len(segments))))  # bounded memory
    nx, ny = max(1, math.ceil(w / cell)), max(1, math.ceil(h / cell))
    cells, owners = [], []
    for i, (a, b, n) in enumerate(zip(lo, hi, normals)):
        i0, j0 = np.floor((a - pad - (x0, y0)) / cell).astype(int)
        i1, j1 = np.floor((b + pad - (x0, y0)) / cell).astype(int)
        ii, jj = np.meshgrid(np.arange(max(i0, 0), min(i1, nx - 1) + 1),
                             np.arange(max(j0, 0), min(j1, ny - 1) + 1))  # fmt: skip
        ii, jj = ii.ravel(), jj.ravel()
        # separating axis along the segment's normal; a zero-length segment has n = 0: kept
        cx = x0 + (ii + 0.5) * cell - segments[i, 0]
        cy = y0 + (jj + 0.5) * cell - segments[i, 1]
        reach = (0.5 * cell + pad) * (abs(n[0]) + abs(n[1])) + pad
        near = np.abs(cx * n[0] + cy * n[1]) <= reach
        cells.append(jj[near] * nx + ii[near])
        owners.append(np.full(int(near.sum()), i, dtype=np.int64))
    cell_of = np.concatenate(cells)
    order = np.argsort(cell_of, kind="stable")
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    np.cumsum(np.bincount(cell_of, minlength=nx * ny), out=start[1:])
    ids = np.ascontiguousarray(np.concatenate(owners)[order])
    return _Grid(float(x0), float(y0), float(cell), int(nx), int(ny), pad, start, ids)


def default_cell_size(max_range: float) -> float:
    """Grid cell edge [px]: half the beam length, so a car's neighbourhood is about 5 x 5 cells."""
    return 0.5 * max_range


class BatchedRaycaster:
    """All beams of all cars against static segments in one compiled call.

    Args:
        segments: (M, 4) rows x0, y0, x1, y1 [px], the static walls.
        max_range: beam length [px], > 0.
        offsets: (B,) beam angles relative to the heading [rad].
        cell_size: grid cell edge [px]; `default_cell_size(max_range)` when None; grown so the
            grid has at most max(4096, 16 M) cells.

    Not thread-safe: one raycaster reuses its scratch buffers on every call.
    """

    def __init__(
        self,
        segments: np.ndarray,
        max_range: float,
        offsets: np.ndarray,
        cell_size: float | None = None,
    ) -> None:
        seg = np.ascontiguousarray(segments, dtype=np.float64).reshape(-1, 4)
        if not np.isfinite(seg).all():
            raise ValueError("segments must be finite")
        if not (math.isfinite(max_range) and max_range > 0.0):
            raise ValueError(f"max_range must be a positive number of px, got {max_range!r}")
        self.segments = seg
        self.max_range = float(max_range)
        self.offsets = np.ascontiguousarray(offsets, dtype=np.float64).reshape(-1)
        if not np.isfinite(self.offsets).all():
            raise ValueError("offsets must be finite")
        cell = default_cell_size(self.max_range) if cell_size is None else float(cell_size)
        if not (math.isfinite(cell) and cell > 0.0):
            raise ValueError(f"cell_size must be a positive number of px, got {cell_size!r}")
        self._grid = _build_grid(seg, cell)
        self.cell_size = self._grid.cell  # grown when the world would need too many cells
        self._normals = segment_normals(seg)
        m, b = len(seg), len(self.offsets)
        if b:  # the fan: its middle direction and how far behind it any beam can reach
            mid = 0.5 * (float(self.offsets.min()) + float(self.offsets.max()))
            reach = min(0.0, self.max_range * float(np.cos(self.offsets - mid).min()))
        else:
            mid, reach = 0.0, 0.0
        self._fan = np.array([mid, reach - self._grid.pad - self.max_range * 1e-12])
        self._scratch = _Scratch(
            stamp=np.zeros(m + 1, dtype=np.int64),  # last car that gathered segment s; [m]: counter
            cand=np.empty((8, m)),  # per candidate: sax, say, sbx, sby, nx, ny, d, id
            beams=np.empty((6, b)),  # per beam: dx, dy, best alpha; the same, compacted
            win=np.empty((3, b), dtype=np.int64),  # the best alpha's candidate; compacted; beam
        )

    @classmethod
    def from_world(cls, world: Any, spec: Any, cell_size: float | None = None) -> BatchedRaycaster:
        """From anything with `.segments` (M, 4) [px] and a spec with `.offsets()`, `.max_range`."""
        return cls(world.segments, spec.max_range, spec.offsets(), cell_size)

    @property
    def n_beams(self) -> int:
        return len(self.offsets)

    def measure(
        self, origins: np.ndarray, headings: np.ndarray, out: np.ndarray | None = None
    ) -> np.ndarray:
        """Ranges (N, B) [px] from origins (N, 2) [px] along headings (N,) [rad].

        Returns a new array, like the pymunk rangefinders; with `out` (C-contiguous float64
        (N, B)) the ranges are written there instead and `out` is returned. Either way the
        kernel allocates nothing: its scratch buffers live with the raycaster.
        """
        o = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 2)
        h = np.ascontiguousarray(headings, dtype=np.float64).reshape(-1)
        if len(h) != len(o):
            raise ValueError(f"{len(o)} origins but {len(h)} headings")
        if out is None:
            out = np.empty((len(o), self.n_beams))
        elif (
            out.shape != (len(o), self.n_beams)
            or out.dtype != np.float64
            or not out.flags.c_contiguous
        ):
            raise ValueError(f"out must be C-contiguous float64 {(len(o), self.n_beams)}")
        g, s = self._grid, self._scratch
        measure_beams(o, h, self.offsets, self.max_range, self._fan, self.segments, self._normals,
                 g.x0, g.y0, g.cell, g.nx, g.ny, g.pad, g.start, g.ids,
                 s.stamp, s.cand, s.beams, s.win, out)  # fmt: skip
        return out


class _Scratch(NamedTuple):
    stamp: np.ndarray
    cand: np.ndarray
    beams: np.ndarray
    win: np.ndarray


@kernel(error_model="numpy")
def _cp_min(a: float, b: float) -> float:
    return a if a < b else b


@kernel(error_model="numpy")
def _cp_max(a: float, b: float) -> float:
    return a if a > b else b


@kernel(error_model="numpy")
def _clamp(v: float, lo: float, hi: float) -> float:
    return min(max(v, lo), hi)


@kernel(error_model="numpy")
def _bb_hit(seg: np.ndarray, s: int, ox: float, oy: float, dx: float, dy: float) -> bool:
    """cpBBSegmentQuery of segment s's bounding box is finite (the beam meets the box)."""
    ax, ay, bx, by = seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3]
    lo_x, hi_x = (ax, bx) if ax < bx else (bx, ax)
    lo_y, hi_y = (ay, by) if ay < by else (by, ay)
    tmin, tmax = -np.inf, np.inf
    if dx == 0.0:
        if ox < lo_x or hi_x < ox:
            return False
    else:
        t1, t2 = (lo_x - ox) / dx, (hi_x - ox) / dx
        tmin = _cp_max(tmin, _cp_min(t1, t2))
        tmax = _cp_min(tmax, _cp_max(t1, t2))
    if dy == 0.0:
        if oy < lo_y or hi_y < oy:
            return False
    else:
        t1, t2 = (lo_y - oy) / dy, (hi_y - oy) / dy
        tmin = _cp_max(tmin, _cp_min(t1, t2))
        tmax = _cp_min(tmax, _cp_max(t1, t2))
    return tmin <= tmax and 0.0 <= tmax and tmin <= 1.0


@kernel(error_model="numpy")
def _alpha(cand: np.ndarray, k: int, dx: float, dy: float) -> float:
    """cpSegmentShapeSegmentQuery (radius 0) of candidate k along (dx, dy): alpha, or 2 if none."""
    sax, say, sbx, sby, d = cand[0, k], cand[1, k], cand[2, k], cand[3, k], cand[6, k]
    if (dx * say - dy * sax) * (dx * sby - dy * sbx) <= 0.0:
        ad = -d
        bd = (dx * cand[4, k] + dy * cand[5, k]) - d
        if ad * bd < 0.0:
            return ad / (ad - bd)
    return 2.0


@kernel(error_model="numpy")
def _gather(
    ox: float, oy: float, ux: float, uy: float, reach: float, max_range: float,
    seg: np.ndarray, normals: np.ndarray, x0: float, y0: float, cell: float, nx: int, ny: int,
    pad: float, start: np.ndarray, ids: np.ndarray, stamp: np.ndarray, cand: np.ndarray,
) -> tuple[int, int, bool]:  # fmt: skip
    """One car's candidates: the segments within max_range of the origin that some beam of the
    fan could reach (along u no beam reaches below `reach`). Those nearer than max_range / 2
    go to cand[:, :k_near], the others to cand[:, k_far:]. Returns k_near, k_far, and whether
    the origin lies on a candidate (Chipmunk's point query at distance 0)."""
    m = seg.shape[0]
    stamp[m] += 1
    tag = stamp[m]
    r = max_range + pad
    near2 = 0.25 * max_range * max_range
    i0 = int(_clamp(math.floor((ox - r - x0) / cell), 0.0, nx))
    i1 = int(_clamp(math.floor((ox + r - x0) / cell), -1.0, nx - 1))
    j0 = int(_clamp(math.floor((oy - r - y0) / cell), 0.0, ny))
    j1 = int(_clamp(math.floor((oy + r - y0) / cell), -1.0, ny - 1))
    k_near, k_far = 0, m
    on_wall = False
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            c = j * nx + i
            for q in range(start[c], start[c + 1]):
                s = ids[q]
                if stamp[s] == tag:
                    continue
                stamp[s] = tag
                ax, ay, bx, by = seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3]
                sax, say, sbx, sby = ax - ox, ay - oy, bx - ox, by - oy
                if _cp_max(sax * ux + say * uy, sbx * ux + sby * uy) < reach:
                    continue  # wholly behind the fan
                # cpClosetPointOnSegment(origin, a, b), exactly
                ex, ey = ax - bx, ay - by
                t = _cp_max(
                    0.0, _cp_min((ex * (ox - bx) + ey * (oy - by)) / (ex * ex + ey * ey), 1.0)
                )
                px, py = ox - (bx + ex * t), oy - (by + ey * t)
                dist2 = px * px + py * py
                if dist2 > r * r:
                    continue  # beyond every beam's tip
                if dist2 < near2:
                    w = k_near
                    k_near += 1
                else:
                    k_far -= 1
                    w = k_far
                nxs, nys = normals[s, 0], normals[s, 1]
                cand[0, w], cand[1, w], cand[2, w], cand[3, w] = sax, say, sbx, sby
                cand[4, w], cand[5, w] = nxs, nys
                cand[6, w] = sax * nxs + say * nys
                cand[7, w] = s
                if math.sqrt(dist2) <= 0.0:
                    on_wall = True
                    cand[6, w] = np.nan  # marks "origin on this segment" for _exact
    return k_near, k_far, on_wall


@kernel(error_model="numpy")
def _sweep(
    cand: np.ndarray, k0: int, k1: int, n_beams: int, bdx: np.ndarray, bdy: np.ndarray,
    best: np.ndarray, win: np.ndarray,
) -> None:  # fmt: skip
    """Candidates k0..k1 against beams 0..n_beams, candidate-major: the inner loop over beams
    has no branches and vectorises. Lowers best[b] (alpha) and records its candidate in win[b]."""
    for k in range(k0, k1):
        sax, say, sbx, sby = cand[0, k], cand[1, k], cand[2, k], cand[3, k]
        nxs, nys, ad = cand[4, k], cand[5, k], -cand[6, k]
        for b in range(n_beams):
            dx, dy = bdx[b], bdy[b]
            cross = (dx * say - dy * sax) * (dx * sby - dy * sbx)
            bd = (dx * nxs + dy * nys) + ad
            t = ad / (ad - bd)
            hit = (cross <= 0.0) & (ad * bd < 0.0) & (t < best[b])
            best[b] = t if hit else best[b]
            win[b] = k if hit else win[b]


@kernel(error_model="numpy")
def _exact(
    cand: np.ndarray, k_near: int, k_far: int, seg: np.ndarray, ox: float, oy: float, dx: float,
    dy: float, check_bb: bool,
) -> float:  # fmt: skip
    """One beam, candidate by candidate, as pymunk's query: the least alpha passing both tests."""
    best = 1.0
    for k in range(seg.shape[0]):
        if k_near <= k < k_far:
            continue
        a = 0.0 if math.isnan(cand[6, k]) else _alpha(cand, k, dx, dy)
        if a < best and (not check_bb or _bb_hit(seg, int(cand[7, k]), ox, oy, dx, dy)):
            best = a
    return best


@kernel(error_model="numpy")
def measure_beams(
    origins: np.ndarray, headings: np.ndarray, offsets: np.ndarray, max_range: float,
    fan: np.ndarray, seg: np.ndarray, normals: np.ndarray, x0: float, y0: float, cell: float,
    nx: int, ny: int, pad: float, start: np.ndarray, ids: np.ndarray, stamp: np.ndarray,
    cand: np.ndarray, beams: np.ndarray, win: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip
    """Fill out (N, B) with ranges [px]; see the module docstring for the conventions. The
    kernel `BatchedRaycaster.measure` calls, and agents/compiled_tick.py inside its tick."""
    n_beams, m = offsets.shape[0], seg.shape[0]
    check_bb = m > 1  # a one-shape BB tree is a bare leaf: no box test
    bdx, bdy, best, udx, udy, ubest = beams[0], beams[1], beams[2], beams[3], beams[4], beams[5]
    bwin, uwin, ubeam = win[0], win[1], win[2]
    done = 0.5 * (1.0 - 1e-9)  # a beam with a hit below this alpha can't meet a far candidate
    for n in range(origins.shape[0]):
        ox, oy, h = origins[n, 0], origins[n, 1], headings[n]
        if not (math.isfinite(ox) and math.isfinite(oy) and math.isfinite(h)):
            out[n, :] = np.nan
            continue
        for b in range(n_beams):
            angle = h + offsets[b]
            bdx[b] = (ox + max_range * math.cos(angle)) - ox  # cpvsub(end, start)
            bdy[b] = (oy + max_range * math.sin(angle)) - oy
            best[b] = 1.0
            bwin[b] = -1
        k_near, k_far, on_wall = _gather(
            ox, oy, math.cos(h + fan[0]), math.sin(h + fan[0]), fan[1], max_range, seg,
            normals, x0, y0, cell, nx, ny, pad, start, ids, stamp, cand,
        )  # fmt: skip
        if on_wall:
            for b in range(n_beams):
                alpha = _exact(cand, k_near, k_far, seg, ox, oy, bdx[b], bdy[b], check_bb)
                out[n, b] = alpha * max_range
            continue
        _sweep(cand, 0, k_near, n_beams, bdx, bdy, best, bwin)
        u = 0  # the beams still open go on to the far candidates, packed
        for b in range(n_beams):
            if best[b] >= done:
                udx[u], udy[u], ubest[u], uwin[u], ubeam[u] = bdx[b], bdy[b], best[b], bwin[b], b
                u += 1
        if u and k_far < m:
            _sweep(cand, k_far, m, u, udx, udy, ubest, uwin)
            for q in range(u):
                best[ubeam[q]], bwin[ubeam[q]] = ubest[q], uwin[q]
        for b in range(n_beams):
            alpha = best[b]
            if (
                check_bb
                and bwin[b] >= 0
                and not _bb_hit(seg, int(cand[7, bwin[b]]), ox, oy, bdx[b], bdy[b])
            ):  # the rare graze the box test rejects: redo this beam as pymunk does
                alpha = _exact(cand, k_near, k_far, seg, ox, oy, bdx[b], bdy[b], check_bb)
            out[n, b] = alpha * max_range
