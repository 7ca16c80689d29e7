"""Numba kernels for 2D occupancy grid mapping: exact ray traversal and log-odds updates.

Wrapped by ``grid.mapping``; arrays and scalars only. Coordinates are *global cell units*: a metric
coordinate divided by the resolution, so cell ``k`` spans ``[k, k + 1)`` and ``floor`` of a
coordinate is the cell's key. The kernels subtract the array's key offset from integer keys only, so
the cell a point falls in never depends on how far the grid has grown.

The traversal is the 2D grid walk of Amanatides & Woo ("A Fast Voxel Traversal Algorithm for Ray
Tracing", Eurographics 1987) written with an error term instead of their running ``tMax`` values:
the ray crosses its next x border before its next y border iff ``fx / |dx| < fy / |dy|`` (``fx``,
``fy``: distances to those borders along each axis), i.e. iff ``err = fx |dy| - fy |dx| < 0``; a
step in x adds ``|dy|`` to ``err``, a step in y subtracts ``|dx|``. Nothing is divided, so rays
whose coordinates lie on a dyadic lattice (k / 2**m) are traversed exactly, and the steps per axis
are counted, so every ray ends in its end cell and stays inside the bounding box of its end cells
whatever the rounding. Ties (a ray through a cell corner) step y first, as OctoMap's
``computeRayKeys`` does in a z-plane (its ``tMax[0] < tMax[1]`` test).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

UNKNOWN, KNOWN = 0, 1  # cell marks between kernel calls
FIRST_MARK, LAST_MARK = 2, 255  # scan s of a call marks free cells 2 s + first, end cells one more


@njit(cache=True, error_model="numpy", inline="always")
def _setup(x0, y0, x1, y1):  # pragma: no cover - compiled
    """Start cell, steps, step counts and initial error term of the ray ``(x0, y0) -> (x1, y1)``."""
    cx = math.floor(x0)
    cy = math.floor(y0)
    ex = math.floor(x1)
    ey = math.floor(y1)
    ax = abs(x1 - x0)
    ay = abs(y1 - y0)
    if ex >= cx:
        sx, fx, nx = 1, cx + 1.0 - x0, ex - cx
    else:
        sx, fx, nx = -1, x0 - cx, cx - ex
    if ey >= cy:
        sy, fy, ny = 1, cy + 1.0 - y0, ey - cy
    else:
        sy, fy, ny = -1, y0 - cy, cy - ey
    return int(cx), int(cy), sx, sy, int(nx), int(ny), fx * ay - fy * ax, ax, ay


@njit(cache=True, error_model="numpy")
def ray_cells(x0, y0, x1, y1, out):  # pragma: no cover - compiled
    """Cells the ray from ``(x0, y0)`` to ``(x1, y1)`` passes, its end cell excluded.

    Args:
        x0, y0, x1, y1: float64 end points in global cell units.
        out: (K, 2) int64 buffer; receives (col, row) keys in traversal order from the start cell.

    Returns:
        The number of cells, ``|Δcol| + |Δrow|`` of the end cells (0 when both ends share a cell),
        or -1 when ``out`` is too short (nothing counts as written).
    """
    cx, cy, sx, sy, nx, ny, err, ax, ay = _setup(x0, y0, x1, y1)
    n = nx + ny
    if n > out.shape[0]:
        return -1
    for i in range(n):
        out[i, 0] = cx
        out[i, 1] = cy
        if ny == 0 or (nx > 0 and err < 0.0):
            cx += sx
            nx -= 1
            err += ay
        else:
            cy += sy
            ny -= 1
            err -= ax
    return n


@njit(cache=True, error_model="numpy", inline="always")
def _update(value, delta, lo, hi):  # pragma: no cover - compiled
    """OctoMap's ``updateNodeLogOdds``: float32 add, then clamp."""
    return min(max(value + delta, lo), hi)


@njit(cache=True, error_model="numpy")
def integrate_scans(
    log_odds, marks, first_mark, key0_col, key0_row, origins, ends_x, ends_y, hits, bounds, model
):  # pragma: no cover - compiled
    """Integrate scans into the grid in place; each cell changes at most once per scan.

    Scan ``s`` stamps the cells it updates with ``first_mark + 2 s`` (passed, free) or that plus
    one (end cell, occupied). A pass-through updates only cells stamped below the scan's free mark,
    so the end cells, stamped first, stay occupied (OctoMap's ``computeUpdate`` drops free keys that
    are also end keys) and a cell passed by many beams moves once. Marks are uint8: the caller
    resets them to KNOWN before they would pass LAST_MARK.

    Args:
        log_odds: (H, W) float32 C-contiguous; row = y key - ``key0_row``, col = x key -
            ``key0_col``.
        marks: (H, W) uint8 C-contiguous; UNKNOWN (0) for never-updated cells, else below
            ``first_mark``.
        first_mark: even mark of the first scan, ``first_mark + 2 M - 1 <= LAST_MARK``.
        key0_col, key0_row: keys of array cell (0, 0).
        origins: (M, 2) float64 ray origin of each scan, global cell units.
        ends_x, ends_y: (K,) float64 ray ends, global cell units; scan ``s`` owns
            ``bounds[s]:bounds[s+1]``. The caller guarantees that origins and ends lie in the array.
        hits: (K,) bool, True if the ray's end cell is an obstacle (a return).
        bounds: (M + 1,) int64 offsets into the ends.
        model: (4,) float32 ``log_hit, log_miss, clamp_min, clamp_max`` (log-odds).

    Returns:
        The number of cell updates.
    """
    width = log_odds.shape[1]
    flat = log_odds.reshape(-1)
    stamp = marks.reshape(-1)
    log_hit, log_miss, lo, hi = model[0], model[1], model[2], model[3]
    updates = 0
    for s in range(origins.shape[0]):
        free_mark = np.uint8(first_mark + 2 * s)
        end_mark = np.uint8(free_mark + 1)
        b0, b1 = bounds[s], bounds[s + 1]
        for i in range(b0, b1):
            if hits[i]:
                idx = (math.floor(ends_y[i]) - key0_row) * width + math.floor(ends_x[i]) - key0_col
                if stamp[idx] != end_mark:
                    stamp[idx] = end_mark
                    flat[idx] = _update(flat[idx], log_hit, lo, hi)
                    updates += 1
        ox, oy = origins[s, 0], origins[s, 1]
        for i in range(b0, b1):
            cx, cy, sx, sy, nx, ny, err, ax, ay = _setup(ox, oy, ends_x[i], ends_y[i])
            idx = (cy - key0_row) * width + cx - key0_col
            step_row = sy * width
            for _ in range(nx + ny):
                if stamp[idx] < free_mark:
                    stamp[idx] = free_mark
                    flat[idx] = _update(flat[idx], log_miss, lo, hi)
                    updates += 1
                if ny == 0 or (nx > 0 and err < 0.0):
                    idx += sx
                    nx -= 1
                    err += ay
                else:
                    idx += step_row
                    ny -= 1
                    err -= ax
    return updates
