"""The in-memory OcTree: flat numpy arrays of leaves, never a pointer tree.

OctoMap addresses voxels by 16-bit integer keys per axis: the finest voxel with key ``k`` spans
``[(k - 32768) * res, (k - 32767) * res)`` metres. A leaf at depth ``d`` (0 = root, 16 = finest) is
a cube of ``2 ** (16 - d)`` finest voxels; we store the key of its minimum corner, its depth and
its log-odds, so every query is one vectorised pass over all leaves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import MapFormatError, ParameterError
from mapyard.octree import _kernels

TREE_DEPTH = 16
KEY_OFFSET = 1 << (TREE_DEPTH - 1)  # key of the voxel whose min corner is at 0.0 m
TREE_TYPES = ("OcTree", "ColorOcTree")


def logodds(probability: float) -> float:
    """OctoMap's ``logodds``: computed in double, stored as float32."""
    return float(np.float32(math.log(probability / (1.0 - probability))))


def probability(log_odds: NDArray[np.floating] | float) -> NDArray[np.float64] | float:
    """Inverse of :func:`logodds`."""
    return 1.0 - 1.0 / (1.0 + np.exp(log_odds))


@dataclass(frozen=True, slots=True)
class SensorModel:
    """OctoMap's occupancy parameters, as probabilities (OctoMap's defaults)."""

    prob_hit: float = 0.7
    prob_miss: float = 0.4
    clamp_min: float = 0.1192
    clamp_max: float = 0.971
    occupancy_threshold: float = 0.5

    def __post_init__(self) -> None:
        for name in ("prob_hit", "prob_miss", "clamp_min", "clamp_max", "occupancy_threshold"):
            value = getattr(self, name)
            if not (0.0 < value < 1.0):
                raise ParameterError(f"{name} must be a probability in (0, 1), got {value!r}")
        if not self.clamp_min < self.occupancy_threshold < self.clamp_max:
            raise ParameterError(
                "need clamp_min < occupancy_threshold < clamp_max, got "
                f"{self.clamp_min}, {self.occupancy_threshold}, {self.clamp_max}"
            )
        if not self.prob_miss < 0.5 < self.prob_hit:
            raise ParameterError(
                f"need prob_miss < 0.5 < prob_hit, got {self.prob_miss}, {self.prob_hit}"
            )

    @property
    def log_hit(self) -> float:
        return logodds(self.prob_hit)

    @property
    def log_miss(self) -> float:
        return logodds(self.prob_miss)

    @property
    def log_clamp_min(self) -> float:
        return logodds(self.clamp_min)

    @property
    def log_clamp_max(self) -> float:
        return logodds(self.clamp_max)

    @property
    def log_threshold(self) -> float:
        return logodds(self.occupancy_threshold)


DEFAULT_SENSOR_MODEL = SensorModel()


@dataclass(frozen=True, slots=True)
class OcTree:
    """An occupancy octree as arrays of leaves.

    Attributes:
        resolution: edge of the finest voxel, metres (> 0, finite).
        keys: (N, 3) uint16, OctoMap key of each leaf's minimum corner.
        depths: (N,) uint8, depth of each leaf in 0..16 (16 = finest voxel).
        log_odds: (N,) float32, occupancy log-odds of each leaf.
        colors: (N, 3) uint8 RGB for ``ColorOcTree``, else ``None``.
        tree_type: OctoMap's tree id, ``"OcTree"`` or ``"ColorOcTree"``.
        sensor_model: clamping and threshold parameters the tree was made with.
    """

    resolution: float
    keys: NDArray[np.uint16]
    depths: NDArray[np.uint8]
    log_odds: NDArray[np.float32]
    colors: NDArray[np.uint8] | None = None
    tree_type: str = "OcTree"
    sensor_model: SensorModel = field(default=DEFAULT_SENSOR_MODEL)

    def __post_init__(self) -> None:
        res = self.resolution
        if not (isinstance(res, float | int) and math.isfinite(res) and res > 0):
            raise ParameterError(f"resolution must be a finite positive number, got {res!r}")
        n = len(self.log_odds)
        if self.keys.shape != (n, 3) or self.keys.dtype != np.uint16:
            raise ParameterError(
                f"keys must be ({n}, 3) uint16, got {self.keys.shape} {self.keys.dtype}"
            )
        if self.depths.shape != (n,) or self.depths.dtype != np.uint8:
            raise ParameterError(f"depths must be ({n},) uint8, got {self.depths.shape}")
        if self.log_odds.dtype != np.float32 or self.log_odds.ndim != 1:
            raise ParameterError("log_odds must be 1-D float32")
        if n and int(self.depths.max()) > TREE_DEPTH:
            raise ParameterError(f"leaf depths must be <= {TREE_DEPTH}")
        if self.tree_type not in TREE_TYPES:
            raise ParameterError(f"tree_type must be one of {TREE_TYPES}, got {self.tree_type!r}")
        if self.tree_type == "ColorOcTree":
            if self.colors is None or self.colors.shape != (n, 3) or self.colors.dtype != np.uint8:
                raise ParameterError("a ColorOcTree needs colors of shape (N, 3) uint8")
        elif self.colors is not None:
            raise ParameterError("only a ColorOcTree has colors")

    # --- sizes -------------------------------------------------------------------------------
    @property
    def num_leaves(self) -> int:
        return len(self.log_odds)

    @property
    def leaf_sizes_cells(self) -> NDArray[np.int64]:
        """Edge of each leaf in finest voxels, ``2 ** (16 - depth)``."""
        return np.left_shift(1, TREE_DEPTH - self.depths.astype(np.int64))

    @property
    def occupied(self) -> NDArray[np.bool_]:
        """Leaves at or above the tree's occupancy threshold (OctoMap's ``isNodeOccupied``)."""
        return self.occupied_at(self.sensor_model.occupancy_threshold)

    def occupied_at(self, threshold: float) -> NDArray[np.bool_]:
        """Leaves whose occupancy probability is at least ``threshold``."""
        if not 0.0 < threshold < 1.0:
            raise ParameterError(f"threshold must be a probability in (0, 1), got {threshold!r}")
        return self.log_odds >= np.float32(logodds(threshold))

    def num_nodes(self) -> int:
        """Number of nodes OctoMap holds for this tree: leaves plus all their ancestors."""
        if self.num_leaves == 0:
            return 0
        total = self.num_leaves
        keys = self.keys.astype(np.int64)
        depths = self.depths.astype(np.int64)
        for level in range(TREE_DEPTH):
            below = depths > level
            if not below.any():
                break
            shift = TREE_DEPTH - level
            k = keys[below] >> shift
            packed = (k[:, 0] << 32) | (k[:, 1] << 16) | k[:, 2]
            total += count_unique(packed)
        return total

    # --- metric extent -----------------------------------------------------------------------
    def key_bounds(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Min corner key and one-past-max key over all leaves, each (3,) int64."""
        if self.num_leaves == 0:
            raise ParameterError("an empty tree has no extent")
        lo, hi = _kernels.key_bounds(self.keys, self.depths)  # one pass, no temporaries
        return lo, hi

    def metric_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bounding box of all leaves (free too) in metres: (min (3,), max (3,))."""
        lo, hi = self.key_bounds()
        return self.key_to_metric(lo), self.key_to_metric(hi)

    def key_to_metric(self, key: NDArray[np.int64] | int) -> NDArray[np.float64]:
        """Metric coordinate of a voxel *corner* key (not a centre)."""
        return (np.asarray(key, dtype=np.float64) - KEY_OFFSET) * self.resolution

    def leaf_centers(self) -> NDArray[np.float64]:
        """(N, 3) centre of each leaf in metres."""
        half = self.leaf_sizes_cells.astype(np.float64)[:, None] / 2.0
        return (self.keys.astype(np.float64) - KEY_OFFSET + half) * self.resolution


def count_unique(values: NDArray[np.int64]) -> int:
    """Number of distinct values, by sorting: numpy 2's hash-based ``np.unique`` (without
    ``return_inverse``) is over ten times slower on millions of int64 keys."""
    if len(values) < 2:
        return len(values)
    s = np.sort(values)
    return 1 + int(np.count_nonzero(s[1:] != s[:-1]))


def empty_tree(resolution: float, tree_type: str = "OcTree") -> OcTree:
    """A tree without leaves."""
    return OcTree(
        resolution=float(resolution),
        keys=np.zeros((0, 3), np.uint16),
        depths=np.zeros(0, np.uint8),
        log_odds=np.zeros(0, np.float32),
        colors=np.zeros((0, 3), np.uint8) if tree_type == "ColorOcTree" else None,
        tree_type=tree_type,
    )


def coord_to_key(coords: NDArray[np.floating], resolution: float) -> NDArray[np.int64]:
    """OctoMap's ``coordToKey``: ``floor(coord * (1 / res)) + 32768`` as int64, range-checked.

    Multiplying by the reciprocal (not dividing) matters at voxel borders: it is what OctoMap does.
    """
    factor = 1.0 / resolution
    keys = np.floor(np.asarray(coords, dtype=np.float64) * factor).astype(np.int64) + KEY_OFFSET
    if keys.size and (keys.min() < 0 or keys.max() >= 2 * KEY_OFFSET):
        raise MapFormatError(
            f"coordinates beyond the octree's range of ±{KEY_OFFSET * resolution:.1f} m"
        )
    return keys
