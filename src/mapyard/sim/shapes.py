"""Plane geometry of the simulated objects: polygons as (K, 2) float64 vertex arrays, map frame.

Polygons are stored counter-clockwise, so each edge's outward normal is its direction turned
clockwise; the ray caster relies on that to skip edges that face away from the laser.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]
CIRCLE_VERTICES = 64


def polygon_area(points: ArrayLike) -> float:
    """Signed area (shoelace), m²: positive for counter-clockwise vertices."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_centroid(points: ArrayLike) -> F64:
    """(2,) area centroid of a simple polygon, metres."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    area = 0.5 * cross.sum()
    return np.asarray(((p + q) * cross[:, None]).sum(axis=0) / (6.0 * area), dtype=np.float64)


def _segments_cross(a: F64, b: F64, c: F64, d: F64) -> bool:
    def orient(p: F64, q: F64, r: F64) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    return (o1 * o2 <= 0.0) and (o3 * o4 <= 0.0)


def polygon_is_simple(points: Sequence[Sequence[float]] | F64) -> bool:
    """True if no two non-adjacent edges touch or cross (O(K²), K <= a few hundred)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    k = len(p)
    for i in range(k):
        for j in range(i + 2, k):
            if i == 0 and j == k - 1:
                continue  # adjacent through the closing edge
            if _segments_cross(p[i], p[(i + 1) % k], p[j], p[(j + 1) % k]):
                return False
    return True


def counter_clockwise(points: ArrayLike) -> F64:
    """The polygon's vertices in counter-clockwise order, (K, 2) float64."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return p if polygon_area(p) > 0 else np.ascontiguousarray(p[::-1])


def box_corners(center: ArrayLike, size: ArrayLike, yaw: float) -> F64:
    """(4, 2) corners, counter-clockwise, of a box of ``size`` (along yaw, across) at ``center``."""
    cx, cy = np.asarray(center, dtype=np.float64)
    hl, hw = 0.5 * np.asarray(size, dtype=np.float64)
    local = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(local @ rot.T + np.array([cx, cy]), dtype=np.float64)


def circle_polygon(center: ArrayLike, radius: float, vertices: int = CIRCLE_VERTICES) -> F64:
    """(vertices, 2) regular polygon inscribed in the circle, counter-clockwise."""
    a = np.linspace(0.0, 2.0 * np.pi, vertices, endpoint=False)
    c = np.asarray(center, dtype=np.float64)
    return np.stack([c[0] + radius * np.cos(a), c[1] + radius * np.sin(a)], axis=1)


def polygon_edges(polygon: F64) -> F64:
    """(K, 4) edges ``(x0, y0, x1, y1)`` of a closed polygon, in vertex order."""
    return np.concatenate([polygon, np.roll(polygon, -1, axis=0)], axis=1)


def points_in_polygon(points: ArrayLike, polygon: ArrayLike) -> NDArray[np.bool_]:
    """(N,) True where a point lies inside the polygon (crossing number, vectorised)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    poly = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    x, y = pts[:, 0:1], pts[:, 1:2]
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    straddles = (y0 <= y) != (y1 <= y)
    dy = np.where(y1 == y0, 1.0, y1 - y0)
    x_cross = x0 + (y - y0) * (x1 - x0) / dy
    hits = straddles & (x < x_cross)
    return np.asarray(np.count_nonzero(hits, axis=1) % 2 == 1)
