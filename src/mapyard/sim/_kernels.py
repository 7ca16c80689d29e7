"""Numba kernel of the simulator: beams marched through the base map's occupied cells.

Arrays and scalars only; wrapped by ``mapyard.sim.lidar.cast_grid``, tested against a slow
reference (ray-box intersection with every occupied cell) in ``tests/sim/test_kernels.py``.
The clearance map it reads is built by ``mapyard.sim.world.clearance`` (scipy's exact Euclidean
distance transform): a ray starting anywhere in a free cell whose centre lies ``D`` cells from the
nearest occupied cell centre can travel ``D - sqrt(2)`` cells without touching an occupied cell
(half a diagonal of slack at each end).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

JUMP_MIN = 2.0  # cells; below this clearance the ray steps cell by cell


@njit(cache=True)
def _clip_to_grid(x, y, dx, dy, width, height, t_max):  # pragma: no cover - compiled
    """Parameter interval [t0, t1] of the ray inside [0, width] x [0, height] (cells)."""
    t0, t1 = 0.0, t_max
    if dx != 0.0:
        a, b = -x / dx, (width - x) / dx
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    elif x < 0.0 or x >= width:
        return 1.0, 0.0
    if dy != 0.0:
        a, b = -y / dy, (height - y) / dy
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    elif y < 0.0 or y >= height:
        return 1.0, 0.0
    return t0, t1


@njit(cache=True)
def _boundary(c, step, origin, inv):  # pragma: no cover - compiled
    """Ray parameter at which the ray leaves cell ``c`` along one axis."""
    if inv == np.inf:
        return np.inf
    return (c + (1 if step > 0 else 0) - origin) * inv


@njit(cache=True)
def _march(clear, x, y, dx, dy, t_max):  # pragma: no cover - compiled
    """Distance (cells) along one ray to the first occupied cell's boundary, or inf.

    Amanatides & Woo's traversal ("A Fast Voxel Traversal Algorithm", 1987), with jumps through
    open space: from a cell of clearance ``v >= JUMP_MIN`` the ray advances ``v`` at once (no
    occupied cell is nearer than that to any point of the cell), then the traversal restarts.
    Boundary parameters are computed afresh from the ray origin, so a hit is exact to rounding.
    """
    height, width = clear.shape
    t, t1 = _clip_to_grid(x, y, dx, dy, width, height, t_max)
    if t > t1:
        return np.inf
    step_x = 1 if dx > 0.0 else -1
    step_y = 1 if dy > 0.0 else -1
    inv_dx = 1.0 / dx if dx != 0.0 else np.inf
    inv_dy = 1.0 / dy if dy != 0.0 else np.inf
    while True:
        cx = min(max(math.floor(x + t * dx), 0), width - 1)
        cy = min(max(math.floor(y + t * dy), 0), height - 1)
        v = clear[cy, cx]
        if v < 0.0:
            return t
        if v < JUMP_MIN:
            next_x = _boundary(cx, step_x, x, inv_dx)
            next_y = _boundary(cy, step_y, y, inv_dy)
            while v < JUMP_MIN:
                if next_x < next_y:
                    t = next_x
                    cx += step_x
                    next_x = _boundary(cx, step_x, x, inv_dx)
                else:
                    t = next_y
                    cy += step_y
                    next_y = _boundary(cy, step_y, y, inv_dy)
                if t > t1 or cx < 0 or cx >= width or cy < 0 or cy >= height:
                    return np.inf
                v = clear[cy, cx]
                if v < 0.0:
                    return t
        t += v
        if t > t1:
            return np.inf


@njit(cache=True)
def cast_grid(clear, x, y, cos_a, sin_a, limits, resolution, out):  # pragma: no cover - compiled
    """Ranges (metres) from one origin to the first occupied cell along each beam.

    Args:
        clear: (H, W) float32 clearance map (``clearance``): -1 occupied, else the distance in
            cells that a ray may jump from anywhere in the cell; row 0 = lowest y.
        x, y: the origin in cell units of the grid frame (x along columns, y along rows).
        cos_a, sin_a: (N,) float64 unit beam directions in the grid frame.
        limits: (N,) float64 metres; a hit farther than its beam's limit is reported as inf.
        resolution: metres per cell.
        out: (N,) float64, written and returned.
    """
    for i in range(cos_a.shape[0]):
        t = _march(clear, x, y, cos_a[i], sin_a[i], limits[i] / resolution)
        out[i] = t * resolution
    return out
