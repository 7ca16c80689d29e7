"""Shapes fitted to raw 2D end points (metres, map frame): rectangles, circles, convex hulls.

* ``fit_rectangle``: the orientation maximising the *closeness criterion* of Zhang et al.,
  "Efficient L-Shape Fitting for Vehicle Detection Using Laser Scanners" (IEEE IV 2017,
  Algorithm 4, ``d0`` = 1 cm), searched in 2 degree steps and refined to 0.1 degree, then
  refined by a weighted orthogonal least-squares fit of the seen faces (two perpendicular
  families of lines); each side is placed at the weighted median offset of the points nearest
  to it that were seen from its outside (a seen face), or, for a side without points, at the
  trimmed extreme of the faces that meet it (where they end).
* ``fit_circle``: Taubin's algebraic fit (IEEE PAMI 13(11), 1991, as in Chernov, *Circular and
  Linear Regression*, 2010, Sec. 5.9), refined by Gauss-Newton on the geometric distances.
* ``convex_hull`` (Andrew's monotone chain) and ``min_area_rectangle`` (rotating calipers:
  the minimum-area enclosing rectangle has a side on a hull edge, Freeman & Shapira 1975).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError

F64 = NDArray[np.float64]
D0 = 0.01  # Zhang et al.'s minimum distance in the closeness criterion, metres
TRIM = 0.01  # share of points ignored at a side placed by the extremes (noise, stray points)
SIDE_POINTS = 8  # points a side needs to be placed by their median


@dataclass(frozen=True, slots=True)
class Rectangle:
    """An oriented rectangle.

    Attributes:
        center: (2,) float64 metres. size: (2,) float64 side along ``yaw`` and across, metres.
        yaw: direction of the first side, radians.
    """

    center: F64
    size: F64
    yaw: float

    @property
    def area(self) -> float:
        return float(self.size[0] * self.size[1])

    def axes(self) -> tuple[F64, F64]:
        """Unit vectors along and across."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([c, s]), np.array([-s, c])

    def corners(self) -> F64:
        """(4, 2) counter-clockwise corners; side i runs from corner i to corner i + 1: side 0
        and 2 along ``yaw`` (at -width/2, +width/2), side 1 and 3 across."""
        e1, e2 = self.axes()
        h1, h2 = 0.5 * self.size
        local = np.array([[-h1, -h2], [h1, -h2], [h1, h2], [-h1, h2]])
        return np.asarray(self.center + local[:, :1] * e1 + local[:, 1:] * e2)


def _pts(points: ArrayLike, least: int) -> F64:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < least or not np.all(np.isfinite(p)):
        raise ParameterError(f"need at least {least} finite (N, 2) points, got shape {p.shape}")
    return p


def _thinned(p: F64, max_points: int) -> F64:
    if len(p) <= max_points:
        return p
    return p[np.linspace(0, len(p) - 1, max_points).astype(np.int64)]


def closeness(points: ArrayLike, angles: ArrayLike, d0: float = D0) -> F64:
    """Zhang et al.'s closeness score of each orientation (radians) for (N, 2) points."""
    p = _pts(points, 1)
    th = np.asarray(angles, dtype=np.float64).reshape(-1)
    c1 = p @ np.stack([np.cos(th), np.sin(th)])  # (N, A)
    c2 = p @ np.stack([-np.sin(th), np.cos(th)])
    d1 = np.minimum(c1.max(axis=0) - c1, c1 - c1.min(axis=0))
    d2 = np.minimum(c2.max(axis=0) - c2, c2 - c2.min(axis=0))
    return np.asarray((1.0 / np.maximum(np.minimum(d1, d2), d0)).sum(axis=0))


def best_orientation(points: ArrayLike, *, max_points: int = 400) -> float:
    """The rectangle orientation in [0, pi/2) with the highest closeness (2-degree steps, then
    0.1 degree around the best), radians."""
    p = _thinned(_pts(points, 2), max_points)
    p = p - p.mean(axis=0)
    coarse = np.radians(np.arange(0.0, 90.0, 2.0))
    best = float(coarse[int(np.argmax(closeness(p, coarse)))])
    fine = best + np.radians(np.arange(-2.0, 2.0001, 0.1))
    return float(np.mod(fine[int(np.argmax(closeness(p, fine)))], math.pi / 2))


def weighted_quantile(values: ArrayLike, weights: ArrayLike, q: float) -> float:
    """The ``q`` quantile (0..1) of ``values`` with non-negative ``weights`` (lower value at
    ties)."""
    x, w = np.asarray(values, dtype=np.float64), np.asarray(weights, dtype=np.float64)
    order = np.argsort(x, kind="stable")
    cw = np.cumsum(w[order])
    i = int(np.searchsorted(cw, q * cw[-1], side="left"))
    return float(x[order][min(i, len(x) - 1)])


def _weights(weights: ArrayLike | None, n: int) -> F64:
    if weights is None:
        return np.ones(n)
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w < 0) or (n and w.sum() <= 0):
        raise ParameterError(f"weights must be ({n},) finite, >= 0, not all 0")
    return w


def _nearest_side(
    u: F64, v: F64, bounds: list[float], visible: NDArray[np.bool_] | None
) -> NDArray[np.intp]:
    """Index (0: u0, 1: u1, 2: v0, 3: v1) of the side nearest to each point, among the sides
    facing the laser it was seen from when ``visible`` (4, N) is given."""
    u0, u1, v0, v1 = bounds
    dist = np.abs(np.stack([u - u0, u1 - u, v - v0, v1 - v]))
    if visible is not None:
        dist = np.where(visible, dist, np.inf)
    return np.asarray(np.argmin(dist, axis=0))


def _side_positions(
    u: F64, v: F64, w: F64, visible: NDArray[np.bool_] | None
) -> tuple[list[float], NDArray[np.intp]]:
    """(u0, u1, v0, v1) and each point's side: a side with at least ``SIDE_POINTS`` points sits
    at their weighted median offset (a seen face); another at the trimmed extreme of the points
    of the two sides that meet it (where those faces end), or of all points."""
    coord = (u, u, v, v)
    quantile = (TRIM, 1 - TRIM) * 2
    bounds = [float(np.quantile(c, q)) for c, q in zip(coord, quantile, strict=True)]
    nearest = _nearest_side(u, v, bounds, visible)
    for _ in range(2):
        counts = np.bincount(nearest, minlength=4)
        new = list(bounds)
        for side in range(4):
            mine = nearest == side
            if counts[side] >= SIDE_POINTS:
                new[side] = weighted_quantile(coord[side][mine], w[mine], 0.5)
                continue
            meet = (nearest // 2) != (side // 2)  # points of the two perpendicular sides
            values = coord[side][meet] if np.count_nonzero(meet) >= SIDE_POINTS else coord[side]
            new[side] = float(np.quantile(values, quantile[side]))
        bounds = new
        nearest = _nearest_side(u, v, bounds, visible)
    return bounds, nearest


def _refined_yaw(p: F64, w: F64, yaw: float, nearest: NDArray[np.intp], gate: float) -> float:
    """Orientation of two perpendicular families of lines through the seen faces, by weighted
    orthogonal least squares: with S_u, S_v the scatter matrices of the faces across and along
    ``yaw`` (each face about its own mean, points within ``gate`` of it), the first axis
    minimises ``e1' (S_u - S_v) e1``: the eigenvector of the smallest eigenvalue."""
    e1 = np.array([math.cos(yaw), math.sin(yaw)])
    e2 = np.array([-e1[1], e1[0]])
    scatter = np.zeros((2, 2, 2))
    for side in range(4):
        mine = nearest == side
        if np.count_nonzero(mine) < SIDE_POINTS:
            continue
        q, wq = p[mine], w[mine]
        normal = e1 if side < 2 else e2
        off = q @ normal
        near = np.abs(off - weighted_quantile(off, wq, 0.5)) <= gate
        if np.count_nonzero(near) < SIDE_POINTS:
            continue
        q, wq = q[near], wq[near]
        d = q - np.average(q, axis=0, weights=wq)
        scatter[side // 2] += (d * wq[:, None]).T @ d
    if not scatter.any():
        return yaw
    _, vecs = np.linalg.eigh(scatter[0] - scatter[1])
    axis = vecs[:, 0]
    new = math.atan2(axis[1], axis[0])
    turn = (new - yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4  # the same 90-degree family
    return yaw + turn


def fit_rectangle(
    points: ArrayLike,
    weights: ArrayLike | None = None,
    origins: ArrayLike | None = None,
    *,
    max_points: int = 400,
    gate: float = 0.04,
) -> Rectangle:
    """The rectangle of (N, 2) end points (N >= 3), optionally weighted and with the (N, 2)
    laser positions they were seen from (see the module docstring): the closeness orientation
    (from at most ``max_points``), refined twice by the orthogonal least-squares fit of the seen
    faces (``gate``: metres from a face within which its points count)."""
    p = _pts(points, 3)
    w = _weights(weights, len(p))
    o = None if origins is None else _pts(origins, len(p))
    yaw = best_orientation(p, max_points=max_points)
    for step in range(3):
        e1 = np.array([math.cos(yaw), math.sin(yaw)])
        e2 = np.array([-e1[1], e1[0]])
        u, v = p @ e1, p @ e2
        visible = None
        if o is not None:  # side 0 faces -u, 1 +u, 2 -v, 3 +v: seen if the laser lies beyond
            du, dv = o @ e1 - u, o @ e2 - v
            visible = np.stack([du < 0, du > 0, dv < 0, dv > 0])
        bounds, nearest = _side_positions(u, v, w, visible)
        if step < 2:
            yaw = _refined_yaw(p, w, yaw, nearest, gate)
    u0, u1, v0, v1 = bounds
    size = np.array([max(u1 - u0, 0.0), max(v1 - v0, 0.0)])
    center = 0.5 * (u0 + u1) * e1 + 0.5 * (v0 + v1) * e2
    return Rectangle(np.asarray(center), size, float(yaw))


def rectangle_distances(rect: Rectangle, points: ArrayLike) -> F64:
    """(N,) distance of each point to the rectangle's outline, metres."""
    p = _pts(points, 0)
    e1, e2 = rect.axes()
    d = p - rect.center
    u, v = np.abs(d @ e1) - 0.5 * rect.size[0], np.abs(d @ e2) - 0.5 * rect.size[1]
    outside = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))
    return np.asarray(np.where((u < 0) & (v < 0), -np.maximum(u, v), outside))


def fit_circle(
    points: ArrayLike, weights: ArrayLike | None = None, *, iterations: int = 8
) -> tuple[F64, float]:
    """Centre (2,) and radius (m) of the circle through (N, 2) points (N >= 3), optionally
    weighted.

    Raises:
        ParameterError: collinear points (no finite circle).
    """
    p = _pts(points, 3)
    w = _weights(weights, len(p))
    w = w / w.sum()
    mean = w @ p
    x, y = (p - mean).T
    z = x * x + y * y
    zm = float(w @ z)
    if zm <= 0:
        raise ParameterError("the points coincide: no circle fits them")
    root = np.sqrt(w)[:, None]
    # Taubin: smallest singular vector of [zs, x, y] (Chernov 2010, Sec. 5.9, SVD form)
    zs = (z - zm) / (2.0 * math.sqrt(zm))
    _, _, vt = np.linalg.svd(root * np.stack([zs, x, y], axis=1), full_matrices=False)
    a = vt[-1]
    a0 = a[0] / (2.0 * math.sqrt(zm))
    if abs(a0) < 1e-12:
        raise ParameterError("the points are collinear: no circle fits them")
    centre = np.array([-a[1] / (2 * a0), -a[2] / (2 * a0)])
    radius = float(w @ np.hypot(x - centre[0], y - centre[1]))
    for _ in range(iterations):  # Gauss-Newton on r_i = |p_i - c| - R, rows scaled by sqrt(w)
        d = np.stack([x - centre[0], y - centre[1]], axis=1)
        dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
        jac = np.column_stack([-d / dist[:, None], -np.ones(len(d))])
        step, *_ = np.linalg.lstsq(root * jac, -root[:, 0] * (dist - radius), rcond=None)
        centre, radius = centre + step[:2], radius + float(step[2])
        if np.abs(step).max() < 1e-7:
            break
    return centre + mean, abs(radius)


def convex_hull(points: ArrayLike) -> F64:
    """(K, 2) counter-clockwise convex hull (Andrew's monotone chain), collinear points dropped."""
    p = np.unique(_pts(points, 1), axis=0)
    if len(p) < 3:
        return p

    def half(seq: F64) -> list[F64]:
        out: list[F64] = []
        for q in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], q) <= 0:
                out.pop()
            out.append(q)
        return out

    lower, upper = half(p), half(p[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(o: F64, a: F64, b: F64) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def min_area_rectangle(points: ArrayLike) -> Rectangle:
    """The minimum-area rectangle enclosing the points (rotating calipers over hull edges)."""
    hull = convex_hull(points)
    if len(hull) < 3:
        lo, hi = hull.min(axis=0), hull.max(axis=0)
        return Rectangle(0.5 * (lo + hi), hi - lo, 0.0)
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.mod(np.arctan2(edges[:, 1], edges[:, 0]), math.pi / 2)
    c, s = np.cos(angles), np.sin(angles)
    u = hull @ np.stack([c, s])  # (K, A)
    v = hull @ np.stack([-s, c])
    area = (u.max(axis=0) - u.min(axis=0)) * (v.max(axis=0) - v.min(axis=0))
    k = int(np.argmin(area))
    e1, e2 = np.array([c[k], s[k]]), np.array([-s[k], c[k]])
    mid_u = 0.5 * (u[:, k].max() + u[:, k].min())
    mid_v = 0.5 * (v[:, k].max() + v[:, k].min())
    size = np.array([u[:, k].max() - u[:, k].min(), v[:, k].max() - v[:, k].min()])
    return Rectangle(mid_u * e1 + mid_v * e2, size, float(angles[k]))


def polygon_area(polygon: ArrayLike) -> float:
    """Signed shoelace area, m² (positive counter-clockwise)."""
    p = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    if len(p) < 3:
        return 0.0
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_centroid(polygon: ArrayLike) -> F64:
    """(2,) area centroid of a simple polygon (vertex mean when degenerate), metres."""
    p = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    area = polygon_area(p)
    if abs(area) < 1e-15:
        return np.asarray(p.mean(axis=0))
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    return np.asarray(((p + q) * cross[:, None]).sum(axis=0) / (6.0 * area))


def circle_polygon(centre: ArrayLike, radius: float, vertices: int = 64) -> F64:
    """(vertices, 2) counter-clockwise regular polygon inscribed in the circle."""
    a = np.linspace(0.0, 2.0 * math.pi, vertices, endpoint=False)
    c = np.asarray(centre, dtype=np.float64)
    return np.stack([c[0] + radius * np.cos(a), c[1] + radius * np.sin(a)], axis=1)


def clip_convex(subject: ArrayLike, clip: ArrayLike) -> F64:
    """Sutherland-Hodgman: the part of polygon ``subject`` (any simple polygon) inside the
    counter-clockwise *convex* polygon ``clip``, as one (K, 2) polygon (possibly degenerate
    bridges for a concave subject, which add no area)."""
    out = np.asarray(subject, dtype=np.float64).reshape(-1, 2)
    c = np.asarray(clip, dtype=np.float64).reshape(-1, 2)
    for a, b in zip(c, np.roll(c, -1, axis=0), strict=True):
        if len(out) == 0:
            break
        side = (b[0] - a[0]) * (out[:, 1] - a[1]) - (b[1] - a[1]) * (out[:, 0] - a[0])
        prev, prev_side = np.roll(out, 1, axis=0), np.roll(side, 1)
        kept: list[F64] = []
        for p, sp, q, sq in zip(out, side, prev, prev_side, strict=True):
            if (sp >= 0) != (sq >= 0):
                kept.append(q + (p - q) * (sq / (sq - sp)))
            if sp >= 0:
                kept.append(p)
        out = np.array(kept).reshape(-1, 2)
    return out
