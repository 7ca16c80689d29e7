"""Build an occupancy octree from point clouds with sensor origins, as OctoMap does.

Each scan is integrated like ``OccupancyOcTreeBase::insertPointCloud(scan, origin, maxrange,
lazy_eval=false, discretize=false)`` (Hornung et al., "OctoMap", Autonomous Robots 34(3), 2013,
Sec. 3.2: log-odds update with clamping):

1. every voxel a ray crosses from the origin to its end point is *free*, the end voxel excluded
   (the 3D-DDA of Amanatides & Woo, "A Fast Voxel Traversal Algorithm for Ray Tracing", 1987, as
   ``computeRayKeys`` codes it, in ``_insert_kernels``);
2. every end-point voxel is *occupied*; a voxel both free and occupied in one scan is occupied only;
3. a ray longer than ``max_range`` (when ``max_range >= 0``) is cut to that length and only clears;
4. each voxel changes once per scan: ``L += log_hit`` or ``L += log_miss`` in float32, clamped to
   ``[log_clamp_min, log_clamp_max]`` (``updateNodeLogOdds``); unknown voxels start at ``L = 0``.

The finest voxels live in sorted arrays of packed keys (``kx << 32 | ky << 16 | kz``) during
insertion, merged per scan with ``np.searchsorted``; :meth:`OcTreeBuilder.to_tree` turns them into
a depth-16 :class:`OcTree` and prunes it. (Measured on the spherical scan at 0.01 m, 5.6 M ray keys:
sorted arrays 0.95 s per scan, a numba typed dict 4.6 s plus 0.9 s to read it out.)
OctoMap prunes after every update and expands pruned nodes again when a ray enters them, which
gives the same voxel values, so the final leaves agree with OctoMap's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sized

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import MapyardError, ParameterError
from mapyard.octree import _insert_kernels as _k
from mapyard.octree.structure import check_leaves, prune
from mapyard.octree.tree import DEFAULT_SENSOR_MODEL, TREE_DEPTH, OcTree, SensorModel

Progress = Callable[[int, int], None]

MIN_RAY_BUFFER = 1 << 18  # longer than any ray: 3 * 2**16 keys plus slack
DEFAULT_RAY_BUFFER = 1 << 22  # 32 MiB of free keys between deduplications
POINTS_PER_CALL = 1 << 16  # granularity of progress reports within a scan
DEFAULT_MAX_VOXELS = 1 << 27


class OcTreeBuilder:
    """Accumulates scans into the finest voxels of an octree (OctoMap's sensor model).

    Args:
        resolution: voxel edge in metres (finite, > 0).
        max_range: rays longer than this (metres) are cut and mark no end point; < 0 = no limit.
        sensor_model: hit/miss probabilities and clamping bounds.
        initial: a tree to continue (expanded to finest voxels; at most ``max_voxels`` of them).
        ray_buffer: free keys held before deduplication (bounds memory per scan).
        max_voxels: limit for expanding ``initial``.

    Attributes:
        num_scans: scans added so far.
        num_skipped: rays dropped because an end lies beyond the tree's ±32768 voxels.
    """

    def __init__(
        self,
        resolution: float,
        *,
        max_range: float = -1.0,
        sensor_model: SensorModel = DEFAULT_SENSOR_MODEL,
        initial: OcTree | None = None,
        ray_buffer: int = DEFAULT_RAY_BUFFER,
        max_voxels: int = DEFAULT_MAX_VOXELS,
    ) -> None:
        if not (
            isinstance(resolution, float | int) and math.isfinite(resolution) and resolution > 0
        ):
            raise ParameterError(f"resolution must be a finite positive number, got {resolution!r}")
        if not (isinstance(max_range, float | int) and not math.isnan(max_range)):
            raise ParameterError(
                f"max_range must be a number (< 0 for no limit), got {max_range!r}"
            )
        if not isinstance(sensor_model, SensorModel):
            raise ParameterError(f"sensor_model must be a SensorModel, got {type(sensor_model)}")
        self.resolution = float(resolution)
        self.max_range = float(max_range)
        self.sensor_model = sensor_model
        self._buffer = np.empty(max(int(ray_buffer), MIN_RAY_BUFFER), np.int64)
        self._log_hit = np.float32(sensor_model.log_hit)
        self._log_miss = np.float32(sensor_model.log_miss)
        self._clamp = (
            np.float32(sensor_model.log_clamp_min),
            np.float32(sensor_model.log_clamp_max),
        )
        self.num_scans = 0
        self.num_skipped = 0
        self._keys = np.zeros(0, np.int64)
        self._values = np.zeros(0, np.float32)
        if initial is not None:
            if not math.isclose(initial.resolution, self.resolution, rel_tol=1e-9):
                raise ParameterError(
                    f"initial tree has resolution {initial.resolution}, not {self.resolution}"
                )
            self._keys, self._values = finest_voxels(initial, max_voxels=max_voxels)

    @property
    def num_voxels(self) -> int:
        """Known finest voxels so far."""
        return len(self._keys)

    def add_scan(
        self, points: ArrayLike, origin: ArrayLike, *, progress: Progress | None = None
    ) -> None:
        """Integrate one scan.

        Args:
            points: (N, 3) end points in the world frame, metres (finite).
            origin: (3,) sensor origin in the world frame, metres.
            progress: called with ``(points_done, N)`` while the scan's rays are traced.

        Raises:
            ParameterError: on a wrong shape or a non-finite coordinate.
        """
        pts, org = _check_scan(points, origin)
        free, occupied = self._scan_voxels(pts, org, progress)
        # occupied end points win over free cells within one scan
        free = free[~_sorted_isin(free, occupied)]
        keys = np.concatenate([free, occupied])
        deltas = np.concatenate(
            [np.full(len(free), self._log_miss), np.full(len(occupied), self._log_hit)]
        )
        order = np.argsort(keys, kind="stable")  # two sorted runs: a linear merge
        self._update(keys[order], deltas[order])
        self.num_scans += 1

    def _scan_voxels(
        self, points: NDArray[np.float32], origin: NDArray[np.float32], progress: Progress | None
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Unique free keys and unique occupied keys of one scan, both sorted."""
        free_parts: list[NDArray[np.int64]] = []
        occ_parts: list[NDArray[np.int64]] = []
        occ_buf = np.empty(min(len(points), POINTS_PER_CALL), np.int64)
        done = 0
        while done < len(points):
            stop = min(done + POINTS_PER_CALL, len(points))
            nxt, n_free, n_occ, skipped = _k.scan_keys(
                points[:stop], origin, self.resolution, self.max_range, done, self._buffer, occ_buf
            )
            if nxt == done and n_free == 0:
                raise MapyardError("internal error: a ray does not fit the ray buffer")
            free_parts.append(_unique(self._buffer[:n_free]))
            occ_parts.append(_unique(occ_buf[:n_occ]))
            self.num_skipped += skipped
            done = nxt
            if progress is not None:
                progress(done, len(points))
        if not free_parts:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return _unique(np.concatenate(free_parts)), _unique(np.concatenate(occ_parts))

    def _update(self, keys: NDArray[np.int64], deltas: NDArray[np.float32]) -> None:
        """Add ``deltas`` to the voxels ``keys`` (sorted, unique), creating unknown ones at 0."""
        lo, hi = self._clamp
        pos = np.searchsorted(self._keys, keys)
        found = pos < len(self._keys)
        found[found] = self._keys[pos[found]] == keys[found]
        at = pos[found]
        self._values[at] = np.clip(self._values[at] + deltas[found], lo, hi)
        new = ~found
        new_values = np.clip(np.float32(0.0) + deltas[new], lo, hi).astype(np.float32)
        self._keys = np.insert(self._keys, pos[new], keys[new])
        self._values = np.insert(self._values, pos[new], new_values)

    def to_tree(self, *, prune_tree: bool = True) -> OcTree:
        """The voxels as an :class:`OcTree` (depth-16 leaves), pruned like OctoMap's by default."""
        keys = np.stack(
            [self._keys >> 32, (self._keys >> 16) & 0xFFFF, self._keys & 0xFFFF], axis=1
        ).astype(np.uint16)
        tree = OcTree(
            resolution=self.resolution,
            keys=keys,
            depths=np.full(len(keys), TREE_DEPTH, np.uint8),
            log_odds=self._values.copy(),
            sensor_model=self.sensor_model,
        )
        return prune(tree) if prune_tree else tree


def insert_scans(
    scans: Iterable[tuple[ArrayLike, ArrayLike]],
    resolution: float,
    *,
    max_range: float = -1.0,
    sensor_model: SensorModel = DEFAULT_SENSOR_MODEL,
    progress: Progress | None = None,
) -> OcTree:
    """Build a pruned octree from scans, as OctoMap's ``insertPointCloud`` per scan would.

    Args:
        scans: ``(points, origin)`` pairs: (N, 3) end points and (3,) sensor origin, world frame,
            metres.
        resolution: voxel edge, metres.
        max_range: rays longer than this (metres) are cut and only clear; < 0 = no limit.
        sensor_model: hit/miss probabilities and clamping bounds.
        progress: called with ``(scans_done, scans_total)`` after each scan; ``scans_total`` is
            0 when ``scans`` has no length.

    Returns:
        The pruned tree; its leaves are in OctoMap's depth-first order.
    """
    builder = OcTreeBuilder(resolution, max_range=max_range, sensor_model=sensor_model)
    total = len(scans) if isinstance(scans, Sized) else 0
    for i, (points, origin) in enumerate(scans):
        builder.add_scan(points, origin)
        if progress is not None:
            progress(i + 1, total)
    return builder.to_tree()


def finest_voxels(
    tree: OcTree, *, max_voxels: int = DEFAULT_MAX_VOXELS
) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
    """Expand every leaf into its finest voxels (OctoMap's ``expandNode`` down to depth 16).

    Returns:
        ``(keys, log_odds)``: (M,) sorted packed int64 keys ``kx << 32 | ky << 16 | kz`` and their
        float32 log-odds.

    Raises:
        ParameterError: if the leaves overlap or would expand to more than ``max_voxels``.
    """
    check_leaves(tree)
    shift = TREE_DEPTH - tree.depths.astype(np.int64)
    total = int(np.sum(np.left_shift(np.int64(1), 3 * shift)))
    if total > max_voxels:
        raise ParameterError(
            f"the tree expands to {total} finest voxels, more than max_voxels={max_voxels}"
        )
    keys = tree.keys.astype(np.int64)
    parts_k: list[NDArray[np.int64]] = []
    parts_v: list[NDArray[np.float32]] = []
    for s in np.unique(shift):
        at = shift == s
        size = 1 << int(s)
        offsets = np.indices((size, size, size)).reshape(3, -1).T.astype(np.int64)
        k = keys[at][:, None, :] + offsets[None, :, :]
        parts_k.append(((k[..., 0] << 32) | (k[..., 1] << 16) | k[..., 2]).ravel())
        parts_v.append(np.repeat(tree.log_odds[at], size**3))
    if not parts_k:
        return np.zeros(0, np.int64), np.zeros(0, np.float32)
    packed = np.concatenate(parts_k)
    order = np.argsort(packed)
    return packed[order], np.concatenate(parts_v)[order]


def _check_scan(
    points: ArrayLike, origin: ArrayLike
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Validate a scan; OctoMap's ``point3d`` holds float32, so the rays are traced in float32."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ParameterError(f"points must have shape (N, 3), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        bad = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
        raise ParameterError(
            f"points must be finite; row {bad} is {pts[bad].tolist()} "
            "(drop invalid returns first, e.g. points[np.isfinite(points).all(axis=1)])"
        )
    org = np.asarray(origin, dtype=np.float64)
    if org.shape != (3,) or not np.all(np.isfinite(org)):
        raise ParameterError(f"origin must be a finite (3,) vector, got {org!r}")
    return np.ascontiguousarray(pts, dtype=np.float32), org.astype(np.float32)


def _unique(keys: NDArray[np.int64]) -> NDArray[np.int64]:
    """Sorted unique keys; numpy 2's hash-based ``np.unique`` is many times slower than a sort."""
    s = np.sort(keys)
    if len(s) < 2:
        return s
    keep = np.empty(len(s), bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]


def _sorted_isin(a: NDArray[np.int64], b: NDArray[np.int64]) -> NDArray[np.bool_]:
    """``np.isin`` for sorted unique arrays, in one binary search."""
    if len(b) == 0:
        return np.zeros(len(a), bool)
    pos = np.minimum(np.searchsorted(b, a), len(b) - 1)
    return b[pos] == a
