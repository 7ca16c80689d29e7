"""Numba kernels for scan insertion: OctoMap's 3D-DDA over voxel keys. Wrapped by ``octree.insert``.

The kernels reproduce ``OcTreeBaseImpl::computeRayKeys`` and the ray part of
``OccupancyOcTreeBase::computeUpdate`` (no bounding box, no discretisation) operation by operation:
OctoMap holds points as ``float`` (``point3d``) and mixes in ``double`` where its code does, and a
voxel whose border a ray grazes is decided by those roundings. Each step below names the C++
expression it mirrors; ``tests/octree/test_insert.py`` checks the kernels against a slow
pure-Python transcription and against OctoMap itself.

Keys are packed into one int64 as ``kx << 32 | ky << 16 | kz`` (the packing ``octree.structure``
uses). Arrays and scalars only; ``error_model="numpy"`` gives IEEE float semantics as in C++.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TREE_MAX_VAL = 32768  # OctoMap's tree_max_val for depth 16
KEY_MASK = 0xFFFF
DBL_MAX = np.finfo(np.float64).max

OUT_OF_BOUNDS = -1


@njit(cache=True, error_model="numpy")
def coord_to_key(coordinate, resolution_factor):  # pragma: no cover - compiled
    """``coordToKeyChecked(double, key)``: ``floor(res_factor * c) + 32768`` or ``OUT_OF_BOUNDS``.

    ``coordinate`` is the float32 value promoted to double, as OctoMap passes ``point3d`` entries.
    NaN fails the range test like it does in C++.
    """
    scaled = math.floor(resolution_factor * np.float64(coordinate))
    if not (scaled >= -TREE_MAX_VAL and scaled < TREE_MAX_VAL):
        return OUT_OF_BOUNDS
    return np.int64(scaled) + TREE_MAX_VAL


@njit(cache=True, error_model="numpy")
def pack(kx, ky, kz):  # pragma: no cover - compiled
    return (np.int64(kx) << 32) | (np.int64(ky) << 16) | np.int64(kz)


@njit(cache=True, error_model="numpy")
def point_key(x, y, z, resolution_factor):  # pragma: no cover - compiled
    """Packed key of a float32 point, or ``OUT_OF_BOUNDS``."""
    kx = coord_to_key(x, resolution_factor)
    ky = coord_to_key(y, resolution_factor)
    kz = coord_to_key(z, resolution_factor)
    if kx < 0 or ky < 0 or kz < 0:
        return OUT_OF_BOUNDS
    return pack(kx, ky, kz)


@njit(cache=True, error_model="numpy")
def _init_axis(key, origin, direction, resolution):  # pragma: no cover - compiled
    """Step, tMax and tDelta of one axis (``computeRayKeys``' initialisation loop)."""
    if direction > 0.0:
        step = 1
    elif direction < 0.0:
        step = -1
    else:
        return 0, DBL_MAX, DBL_MAX
    # voxelBorder = keyToCoord(key); voxelBorder += (float)(step * resolution * 0.5)
    border = (np.float64(key - TREE_MAX_VAL) + 0.5) * resolution
    border += np.float64(np.float32(step * resolution * 0.5))
    t_max = (border - np.float64(origin)) / np.float64(direction)
    t_delta = resolution / abs(np.float64(direction))
    return step, t_max, t_delta


@njit(cache=True, error_model="numpy")
def _unit_direction(ox, oy, oz, ex, ey, ez):  # pragma: no cover - compiled
    """``direction = end - origin; length = (float) direction.norm(); direction /= length``."""
    dx = np.float32(ex - ox)
    dy = np.float32(ey - oy)
    dz = np.float32(ez - oz)
    # norm(): float products and sum, double sqrt, then cast back to float
    length = np.float32(math.sqrt(np.float64(dx * dx + dy * dy + dz * dz)))
    return dx / length, dy / length, dz / length, length


@njit(cache=True, error_model="numpy")
def ray_keys(ox, oy, oz, ex, ey, ez, resolution, out, start):  # pragma: no cover - compiled
    """Free keys of the ray from float32 origin ``o`` to float32 end ``e`` into ``out[start:]``.

    Returns the number of keys written (0 when both ends share a voxel), ``OUT_OF_BOUNDS`` when an
    end lies outside the tree, or ``-2`` when ``out`` has no room (nothing counts as written).
    """
    res_factor = 1.0 / resolution
    key = point_key(ox, oy, oz, res_factor)
    end = point_key(ex, ey, ez, res_factor)
    if key < 0 or end < 0:
        return OUT_OF_BOUNDS
    if key == end:
        return 0
    cap = out.shape[0]
    if start >= cap:
        return -2
    out[start] = key
    dx, dy, dz, length = _unit_direction(ox, oy, oz, ex, ey, ez)
    if length == 0.0:
        # The squares underflowed (a ray shorter than ~1e-19 m across a voxel border at the
        # origin). OctoMap's loop then steps one axis forever and overruns its KeyRay (a crash);
        # its result where it does end is the origin voxel alone, which we return always.
        return 1
    k0, k1, k2 = key >> 32, (key >> 16) & KEY_MASK, key & KEY_MASK
    s0, t0, d0 = _init_axis(k0, ox, dx, resolution)
    s1, t1, d1 = _init_axis(k1, oy, dy, resolution)
    s2, t2, d2 = _init_axis(k2, oz, dz, resolution)
    n = start + 1
    while True:
        # find minimum tMax, ties resolved as OctoMap's nested comparisons resolve them
        dim = (0 if t0 < t2 else 2) if t0 < t1 else (1 if t1 < t2 else 2)
        # keys are unsigned short in OctoMap, so a step wraps modulo 2**16
        if dim == 0:
            k0 = (k0 + s0) & KEY_MASK
            t0 += d0
        elif dim == 1:
            k1 = (k1 + s1) & KEY_MASK
            t1 += d1
        else:
            k2 = (k2 + s2) & KEY_MASK
            t2 += d2
        key = pack(k0, k1, k2)
        # rounding can make the ray miss the end voxel: stop once past the end
        if key == end or min(min(t0, t1), t2) > np.float64(length):
            break
        if n >= cap:
            return -2
        out[n] = key
        n += 1
    return n - start


@njit(cache=True, error_model="numpy")
def scan_keys(points, origin, resolution, max_range, first, free_out, occ_out):  # pragma: no cover
    """Free and occupied keys of the rays of ``points[first:]`` (``computeUpdate``'s loop).

    Args:
        points: (N, 3) float32 end points, world frame.
        origin: (3,) float32 sensor origin, world frame.
        resolution: voxel edge, metres.
        max_range: rays longer than this (if >= 0) are cut to it and mark no end point.
        first: index of the first point to process.
        free_out: int64 buffer for free keys (duplicates kept).
        occ_out: int64 buffer of at least ``N - first`` entries for occupied keys.

    Returns:
        ``(next_point, n_free, n_occ, n_skipped)``: stops early at ``next_point`` when
        ``free_out`` is full; ``n_skipped`` counts rays with an end outside the tree.
    """
    res_factor = 1.0 / resolution
    ox, oy, oz = origin[0], origin[1], origin[2]
    cut = np.float32(max_range)
    n_free = 0
    n_occ = 0
    n_skipped = 0
    for i in range(first, points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        # (p - origin).norm(): float differences, float sum of squares, double sqrt
        vx = np.float32(px - ox)
        vy = np.float32(py - oy)
        vz = np.float32(pz - oz)
        norm = math.sqrt(np.float64(vx * vx + vy * vy + vz * vz))
        hit = max_range < 0.0 or norm <= max_range
        if not hit:
            # new_end = origin + (p - origin).normalized() * (float) maxrange
            len32 = np.float32(norm)
            px = np.float32(ox + np.float32(vx / len32) * cut)
            py = np.float32(oy + np.float32(vy / len32) * cut)
            pz = np.float32(oz + np.float32(vz / len32) * cut)
        written = ray_keys(ox, oy, oz, px, py, pz, resolution, free_out, n_free)
        if written == -2:
            return i, n_free, n_occ, n_skipped
        if written == OUT_OF_BOUNDS:
            n_skipped += 1
        else:
            n_free += written
        if hit:
            key = point_key(px, py, pz, res_factor)
            if key >= 0:
                occ_out[n_occ] = key
                n_occ += 1
            elif written != OUT_OF_BOUNDS:
                n_skipped += 1
    return points.shape[0], n_free, n_occ, n_skipped
