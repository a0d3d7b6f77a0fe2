"""Chipmunk's narrow phase of a radius-0 segment against a box, repeated in numba kernels.

`SegmentToPoly` of Chipmunk (Munk2D, pymunk 7's cpCollision.c) as it runs for a static wall
segment and a car's box: GJK from the pair's cached collision id or from the bounding boxes'
centres (`GJK`, `GJKRecurse`), EPA where the shapes overlap (`EPARecurse`), the closest
points (`ClosestPointsNew`) and the contact clipping (`ContactPoints`), each a loop where
Chipmunk recurses, every floating-point operation in Chipmunk's order (no fastmath). The
box lives in a work array: its four vertices (rows 0-3), its plane normals (`NORMALS`),
its bounding box (`BB`) and the last result (`RES`: normal, distance, collision id).
physics/wall_contact.py holds what calls it: the box's placement, the broadphase and the
state Chipmunk keeps between steps.
"""

from __future__ import annotations

import math

import numpy as np

from symnav.physics.raycast import _cp_max as fmax
from symnav.physics.raycast import _cp_min as fmin
from symnav.tracks.infra.jit import kernel

DBL_MIN = 2.2250738585072014e-308  # CPFLOAT_MIN
_MAX_GJK = 30  # MAX_GJK_ITERATIONS
_MAX_EPA = 30  # MAX_EPA_ITERATIONS
HULL = 64  # EPA hull capacity: a segment and a box have at most 8 Minkowski vertices
NORMALS, BB, RES = 4, 8, 9  # rows of the work array after the box's 4 vertices


@kernel(error_model="numpy")
def _greater(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> bool:
    """cpCheckPointGreater(a, b, c)."""
    return (by - ay) * (ax + bx - 2.0 * cx) > (bx - ax) * (ay + by - 2.0 * cy)


@kernel(error_model="numpy")
def _closest_t(ax: float, ay: float, bx: float, by: float) -> float:
    """ClosestT(a, b)."""
    dx, dy = bx - ax, by - ay
    d2 = dx * dx + dy * dy
    if d2 != 0.0 or d2 != d2:
        return -fmin(fmax((dx * (ax + bx) + dy * (ay + by)) / d2, -1.0), 1.0)
    return 0.0


@kernel(error_model="numpy")
def _closest_dist(ax: float, ay: float, bx: float, by: float) -> float:
    """ClosestDist(a, b): cpvlengthsq(LerpT(a, b, ClosestT(a, b)))."""
    ht = 0.5 * _closest_t(ax, ay, bx, by)
    px = ax * (0.5 - ht) + bx * (0.5 + ht)
    py = ay * (0.5 - ht) + by * (0.5 + ht)
    return px * px + py * py


@kernel(error_model="numpy")
def _support(
    seg: np.ndarray, s: int, box: np.ndarray, nx: float, ny: float, out: np.ndarray, at: int
) -> None:
    """Support(ctx, n) into out[at] = (ab.x, ab.y, id): the segment's point along -n
    (SegmentSupportPoint), the box's along n (PolySupportPoint), their difference."""
    mx, my = -nx, -ny
    if seg[s, 0] * mx + seg[s, 1] * my > seg[s, 2] * mx + seg[s, 3] * my:
        ax, ay, ai = seg[s, 0], seg[s, 1], 0
    else:
        ax, ay, ai = seg[s, 2], seg[s, 3], 1
    best, bi = -np.inf, 0
    for i in range(4):
        d = box[i, 0] * nx + box[i, 1] * ny
        if d > best:
            best, bi = d, i
    out[at, 0] = box[bi, 0] - ax
    out[at, 1] = box[bi, 1] - ay
    out[at, 2] = float(((ai & 0xFF) << 8) | (bi & 0xFF))


@kernel(error_model="numpy")
def _closest_points(v: np.ndarray, i0: int, i1: int, box: np.ndarray) -> None:
    """ClosestPointsNew(v[i0], v[i1]) into box[RES] = (n.x, n.y, d, id)."""
    ax, ay, bx, by = v[i0, 0], v[i0, 1], v[i1, 0], v[i1, 1]
    t = _closest_t(ax, ay, bx, by)
    ht = 0.5 * t
    px = ax * (0.5 - ht) + bx * (0.5 + ht)
    py = ay * (0.5 - ht) + by * (0.5 + ht)
    box[RES, 3] = float(((int(v[i0, 2]) & 0xFFFF) << 16) | (int(v[i1, 2]) & 0xFFFF))
    rx, ry = by - ay, -(bx - ax)  # cpvrperp(cpvsub(v1.ab, v0.ab))
    inv = 1.0 / (math.sqrt(rx * rx + ry * ry) + DBL_MIN)
    nx, ny = rx * inv, ry * inv
    d = nx * px + ny * py
    if d <= 0.0 or (-1.0 < t and t < 1.0):
        box[RES, 0], box[RES, 1], box[RES, 2] = nx, ny, d
    else:
        d2 = math.sqrt(px * px + py * py)
        inv2 = 1.0 / (d2 + DBL_MIN)
        box[RES, 0], box[RES, 1], box[RES, 2] = px * inv2, py * inv2, d2


@kernel(error_model="numpy")
def _epa(seg: np.ndarray, s: int, box: np.ndarray, hull: np.ndarray, other: np.ndarray) -> None:
    """EPA on the triangle hull[0:3] (EPARecurse as a loop), into box[RES]."""
    count, iteration = 3, 1
    while True:
        mini, min_dist = 0, np.inf
        i = count - 1
        for j in range(count):
            d = _closest_dist(hull[i, 0], hull[i, 1], hull[j, 0], hull[j, 1])
            if d < min_dist:
                min_dist, mini = d, i
            i = j
        i1 = (mini + 1) % count
        v0x, v0y, v1x, v1y = hull[mini, 0], hull[mini, 1], hull[i1, 0], hull[i1, 1]
        _support(seg, s, box, -(v1y - v0y), v1x - v0x, other, HULL)  # p, past the hull
        px, py, pid = other[HULL, 0], other[HULL, 1], other[HULL, 2]
        duplicate = pid == hull[mini, 2] or pid == hull[i1, 2]
        if not duplicate and _greater(v0x, v0y, v1x, v1y, px, py) and iteration < _MAX_EPA:
            other[0, 0], other[0, 1], other[0, 2] = px, py, pid
            count2 = 1
            for i in range(count):
                index = (mini + 1 + i) % count
                h0x, h0y = other[count2 - 1, 0], other[count2 - 1, 1]
                if i + 1 < count:
                    nxt = (index + 1) % count
                    h2x, h2y = hull[nxt, 0], hull[nxt, 1]
                else:
                    h2x, h2y = px, py
                if _greater(h0x, h0y, h2x, h2y, hull[index, 0], hull[index, 1]):
                    other[count2, 0] = hull[index, 0]
                    other[count2, 1] = hull[index, 1]
                    other[count2, 2] = hull[index, 2]
                    count2 += 1
            hull, other = other, hull
            count = count2
            iteration += 1
        else:
            _closest_points(hull, mini, i1, box)
            return


@kernel(error_model="numpy")
def _cached_point(
    seg: np.ndarray, s: int, box: np.ndarray, si: int, bi: int, out: np.ndarray, at: int
) -> None:
    """MinkowskiPointNew(ShapePoint(segment, si), ShapePoint(box, bi)) into out[at]."""
    sx = seg[s, 0] if si == 0 else seg[s, 2]
    sy = seg[s, 1] if si == 0 else seg[s, 3]
    bi = bi if bi < 4 else 0
    out[at, 0] = box[bi, 0] - sx
    out[at, 1] = box[bi, 1] - sy
    out[at, 2] = float(((si & 0xFF) << 8) | (bi & 0xFF))


@kernel(error_model="numpy")
def gjk(
    seg: np.ndarray, s: int, box: np.ndarray, sbb: np.ndarray, cid: int, v: np.ndarray,
    hull: np.ndarray, other: np.ndarray,
) -> None:  # fmt: skip
    """GJK(ctx, &id) of segment s and the box: box[RES] = (n.x, n.y, d, id)."""
    if cid:  # the Minkowski points of the cached indexes (ShapePoint)
        _cached_point(seg, s, box, (cid >> 24) & 0xFF, (cid >> 16) & 0xFF, v, 0)
        _cached_point(seg, s, box, (cid >> 8) & 0xFF, cid & 0xFF, v, 1)
    else:  # the bounding boxes' centres (cpBBCenter) give the first axis
        dx = (sbb[s, 0] * 0.5 + sbb[s, 2] * 0.5) - (box[BB, 0] * 0.5 + box[BB, 2] * 0.5)
        dy = (sbb[s, 1] * 0.5 + sbb[s, 3] * 0.5) - (box[BB, 1] * 0.5 + box[BB, 3] * 0.5)
        _support(seg, s, box, -dy, dx, v, 0)
        _support(seg, s, box, dy, -dx, v, 1)
    a, b = 0, 1  # v[a] = v0, v[b] = v1; v[2] = p
    iteration = 1
    while True:
        if iteration > _MAX_GJK:
            _closest_points(v, a, b, box)
            return
        if _greater(v[b, 0], v[b, 1], v[a, 0], v[a, 1], 0.0, 0.0):
            a, b = b, a
            continue
        ax, ay, bx, by = v[a, 0], v[a, 1], v[b, 0], v[b, 1]
        t = _closest_t(ax, ay, bx, by)
        if -1.0 < t and t < 1.0:
            nx, ny = -(by - ay), bx - ax
        else:
            ht = 0.5 * t
            nx = -(ax * (0.5 - ht) + bx * (0.5 + ht))
            ny = -(ay * (0.5 - ht) + by * (0.5 + ht))
        p = 3 - a - b
        _support(seg, s, box, nx, ny, v, p)
        px, py = v[p, 0], v[p, 1]
        if _greater(px, py, ax, ay, 0.0, 0.0) and _greater(bx, by, px, py, 0.0, 0.0):
            for c, row in enumerate((a, p, b)):
                hull[c, 0], hull[c, 1], hull[c, 2] = v[row, 0], v[row, 1], v[row, 2]
            _epa(seg, s, box, hull, other)
            return
        if px * nx + py * ny <= fmax(ax * nx + ay * ny, bx * nx + by * ny):  # cpCheckAxis
            _closest_points(v, a, b, box)
            return
        if _closest_dist(ax, ay, px, py) < _closest_dist(px, py, bx, by):
            b = p
        else:
            a = p
        iteration += 1


@kernel(error_model="numpy")
def touches(seg: np.ndarray, tn: np.ndarray, s: int, box: np.ndarray) -> bool:
    """SegmentToPoly's test after GJK (box[RES]): ContactPoints leaves a contact."""
    nx, ny, d = box[RES, 0], box[RES, 1], box[RES, 2]
    if not d - 0.0 - 0.0 <= 0.0:
        return False
    if not d <= 0.0:  # ContactPoints: mindist = 0
        return False
    if tn[s, 0] * nx + tn[s, 1] * ny > 0.0:  # SupportEdgeForSegment(seg, n)
        e1ax, e1ay, e1bx, e1by = seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3]
    else:
        e1ax, e1ay, e1bx, e1by = seg[s, 2], seg[s, 3], seg[s, 0], seg[s, 1]
    mx, my = -nx, -ny  # SupportEdgeForPoly(poly, -n)
    best, i1 = -np.inf, 0
    for i in range(4):
        dd = box[i, 0] * mx + box[i, 1] * my
        if dd > best:
            best, i1 = dd, i
    i0, i2 = (i1 + 3) % 4, (i1 + 1) % 4
    n1, n2 = NORMALS + i1, NORMALS + i2
    if mx * box[n1, 0] + my * box[n1, 1] > mx * box[n2, 0] + my * box[n2, 1]:
        e2ax, e2ay, e2bx, e2by = box[i0, 0], box[i0, 1], box[i1, 0], box[i1, 1]
    else:
        e2ax, e2ay, e2bx, e2by = box[i1, 0], box[i1, 1], box[i2, 0], box[i2, 1]
    d1a = e1ax * ny - e1ay * nx
    d1b = e1bx * ny - e1by * nx
    d2a = e2ax * ny - e2ay * nx
    d2b = e2bx * ny - e2by * nx
    den1 = 1.0 / (d1b - d1a + DBL_MIN)
    den2 = 1.0 / (d2b - d2a + DBL_MIN)
    for first in (True, False):
        f1 = (d2b - d1a) * den1 if first else (d2a - d1a) * den1
        f2 = (d1a - d2a) * den2 if first else (d1b - d2a) * den2
        t1 = fmax(0.0, fmin(f1, 1.0))
        t2 = fmax(0.0, fmin(f2, 1.0))
        p1x = nx * 0.0 + (e1ax * (1.0 - t1) + e1bx * t1)
        p1y = ny * 0.0 + (e1ay * (1.0 - t1) + e1by * t1)
        p2x = nx * -0.0 + (e2ax * (1.0 - t2) + e2bx * t2)
        p2y = ny * -0.0 + (e2ay * (1.0 - t2) + e2by * t2)
        if (p2x - p1x) * nx + (p2y - p1y) * ny <= 0.0:
            return True
    return False
