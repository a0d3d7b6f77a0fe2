"""Plain 2D geometry over numpy arrays: car boxes and segment tests. No pymunk here."""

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
