"""Plain 2D geometry over numpy arrays: car boxes, segment and rectangle tests. No pymunk here.

Rectangles are axis-aligned rows (x0, y0, x1, y1) [px] with x0 < x1 and y0 < y1.
"""

from __future__ import annotations

import numpy as np


def box_corners(x: float, y: float, heading: float, length: float, width: float) -> np.ndarray:
    """Corners (4, 2) [px] of a box centred at (x, y) with its long axis along `heading` [rad]."""
    c, s = np.cos(heading), np.sin(heading)
    hl, hw = length / 2.0, width / 2.0
    local = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
    return np.column_stack(
        (x + local[:, 0] * c - local[:, 1] * s, y + local[:, 0] * s + local[:, 1] * c)
    )


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def segments_intersect(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """For rows of segments p (N, 4) and q (M, 4): (N, M) True where they touch or cross."""
    p = p[:, None, :]
    q = q[None, :, :]
    px, py, rx, ry = p[..., 0], p[..., 1], p[..., 2] - p[..., 0], p[..., 3] - p[..., 1]
    qx, qy, sx, sy = q[..., 0], q[..., 1], q[..., 2] - q[..., 0], q[..., 3] - q[..., 1]
    d1 = _cross(rx, ry, qx - px, qy - py)
    d2 = _cross(rx, ry, qx + sx - px, qy + sy - py)
    d3 = _cross(sx, sy, px - qx, py - qy)
    d4 = _cross(sx, sy, px + rx - qx, py + ry - qy)
    proper = (d1 * d2 <= 0) & (d3 * d4 <= 0)
    # Collinear pieces only touch when their extents overlap on both axes.
    collinear = (d1 == 0) & (d2 == 0)
    overlap = (
        (np.minimum(px, px + rx) <= np.maximum(qx, qx + sx))
        & (np.minimum(qx, qx + sx) <= np.maximum(px, px + rx))
        & (np.minimum(py, py + ry) <= np.maximum(qy, qy + sy))
        & (np.minimum(qy, qy + sy) <= np.maximum(py, py + ry))
    )
    return np.where(collinear, overlap, proper)


def points_in_convex(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(N,) True where points (N, 2) lie inside or on the convex polygon (K, 2)."""
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    side = _cross(
        (b[:, 0] - a[:, 0])[None, :],
        (b[:, 1] - a[:, 1])[None, :],
        points[:, 0:1] - a[None, :, 0],
        points[:, 1:2] - a[None, :, 1],
    )
    return np.all(side >= 0, axis=1) | np.all(side <= 0, axis=1)


def box_touches_segments(corners: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(M,) True where a segment (M, 4) touches the convex box given by its corners (4, 2)."""
    edges = np.column_stack((corners, np.roll(corners, -1, axis=0)))
    crossing = segments_intersect(edges, segments).any(axis=0)
    inside = points_in_convex(segments[:, :2], corners)
    return crossing | inside


def point_segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(N, M) Euclidean distance [px] from points (N, 2) to segments (M, 4)."""
    ax, ay = segments[None, :, 0], segments[None, :, 1]
    dx, dy = segments[None, :, 2] - ax, segments[None, :, 3] - ay
    px, py = points[:, 0:1], points[:, 1:2]
    length2 = dx * dx + dy * dy
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / np.where(length2 > 0, length2, 1.0), 0, 1)
    return np.hypot(px - (ax + t * dx), py - (ay + t * dy))


def obstacle_rects(obstacles) -> np.ndarray:
    """(M, 4) rows (x0, y0, x1, y1) [px] of obstacles given as top-left x, y, width, height."""
    rows = [(o.x, o.y, o.x + o.width, o.y + o.height) for o in obstacles]
    return np.array(rows, dtype=float).reshape(-1, 4)


def points_in_rects(points: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """(N, M) True where a point (N, 2) lies strictly inside a rectangle (M, 4) (not on an edge)."""
    px, py = points[:, 0:1], points[:, 1:2]
    return (
        (px > rects[None, :, 0])
        & (px < rects[None, :, 2])
        & (py > rects[None, :, 1])
        & (py < rects[None, :, 3])
    )


def box_overlaps_rects(corners: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """(M,) True where the convex box given by its corners (4, 2) shares an area with the
    interior of a rectangle (M, 4): the box lies inside it, holds it, or the two cross.
    Touching along an edge or at a corner only does not count (that is a segment test).

    Separating axes: x, y and the box's two edge directions; the two overlap when their
    projections overlap by more than zero on every axis.
    """
    rects = np.asarray(rects, dtype=float).reshape(-1, 4)
    overlap = (
        (corners[:, 0].min() < rects[:, 2])
        & (rects[:, 0] < corners[:, 0].max())
        & (corners[:, 1].min() < rects[:, 3])
        & (rects[:, 1] < corners[:, 1].max())
    )
    rect_corners = np.stack(  # (M, 4, 2)
        (rects[:, [0, 1]], rects[:, [2, 1]], rects[:, [2, 3]], rects[:, [0, 3]]), axis=1
    )
    for axis in (corners[1] - corners[0], corners[2] - corners[1]):
        box = corners @ axis
        rect = rect_corners @ axis
        overlap &= (box.min() < rect.max(axis=1)) & (rect.min(axis=1) < box.max())
    return overlap


def box_leaves_rect(corners: np.ndarray, rect: tuple[float, float, float, float]) -> bool:
    """True when any corner of the box (4, 2) lies outside the rectangle (x0, y0, x1, y1)
    (on its edge is inside), so part of the box is outside it."""
    x0, y0, x1, y1 = rect
    xs, ys = corners[:, 0], corners[:, 1]
    return bool(((xs < x0) | (xs > x1) | (ys < y0) | (ys > y1)).any())
