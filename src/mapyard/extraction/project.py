"""3D-to-2D extraction with the semantics of octomap_server's ``projected_map`` (``update2DMap``).

The grid spans the x/y extent of all leaves, free ones too, at the tree's resolution (or the coarser
cell of ``max_depth``); its origin is the lower-left corner of the first cell, yaw 0. A leaf takes
part in a height band ``(z_lo, z_hi)`` if its vertical extent overlaps it (bottom < z_hi and
top > z_lo); a *slice* at ``z`` takes the leaves whose extent contains ``z`` (bottom <= z < top). A
cell is occupied if an occupied leaf taking part covers it, else free if a free one does, else
unknown. A pruned leaf covers every cell under it.

Heights are compared in key space (``z / resolution + 32768``), where leaf faces are integers; a
height within ``FACE_TOLERANCE`` voxels of a face counts as on the face, so that ``0.24`` on a
0.08 m tree is the face it names despite binary floating point.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import ExtractionError
from mapyard.extraction import _kernels
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.octree.tree import KEY_OFFSET, TREE_DEPTH, OcTree, logodds

FACE_TOLERANCE = 1e-6


def height_to_key(tree: OcTree, z: float, name: str = "z") -> float:
    """Height in metres to key space, snapped to a voxel face when within ``FACE_TOLERANCE``."""
    if not math.isfinite(z):
        raise ExtractionError(f"{name} must be a finite height in metres, got {z!r}")
    u = z / tree.resolution + KEY_OFFSET
    nearest = round(u)
    return float(nearest) if abs(u - nearest) <= FACE_TOLERANCE else u


def _check_tree(tree: OcTree) -> None:
    if tree.num_leaves == 0:
        raise ExtractionError("the octree has no leaves: nothing to extract")


def _check_depth(max_depth: int) -> int:
    if not (isinstance(max_depth, int) and 1 <= max_depth <= TREE_DEPTH):
        raise ExtractionError(f"max_depth must be an integer in 1..{TREE_DEPTH}, got {max_depth!r}")
    return TREE_DEPTH - max_depth


def _layout(tree: OcTree, shift: int) -> tuple[int, int, int, int, tuple[float, float, float]]:
    """Grid min key (x, y), height and width in cells, and origin, spanning all leaves."""
    lo, hi = tree.key_bounds()
    cell = 1 << shift
    lo_x, lo_y = (int(lo[0]) >> shift) << shift, (int(lo[1]) >> shift) << shift
    width = -(-(int(hi[0]) - lo_x) // cell)
    height = -(-(int(hi[1]) - lo_y) // cell)
    res = tree.resolution
    return lo_x, lo_y, height, width, ((lo_x - KEY_OFFSET) * res, (lo_y - KEY_OFFSET) * res, 0.0)


def max_log_odds(
    tree: OcTree, u_lo: float, u_hi: float, *, slice_mode: bool, max_depth: int
) -> tuple[NDArray[np.float32], float, tuple[float, float, float]]:
    """(H, W) float32 maximum log-odds of the leaves taking part per cell (-inf: none), the cell
    size in metres and the grid origin."""
    _check_tree(tree)
    shift = _check_depth(max_depth)
    lo_x, lo_y, h, w, origin = _layout(tree, shift)
    best = np.full((h, w), -np.inf, np.float32)
    _kernels.paint_max(
        tree.keys, tree.depths, tree.log_odds, lo_x, lo_y, shift, u_lo, u_hi, slice_mode, best
    )
    return best, tree.resolution * (1 << shift), origin


def _extract(
    tree: OcTree,
    u_lo: float,
    u_hi: float,
    slice_mode: bool,
    threshold: float | None,
    max_depth: int,
) -> OccupancyGrid:
    best, cell, origin = max_log_odds(tree, u_lo, u_hi, slice_mode=slice_mode, max_depth=max_depth)
    thr = np.float32(
        tree.sensor_model.log_threshold if threshold is None else logodds(_prob(threshold))
    )
    data = np.full(best.shape, -1, np.int8)
    data[best > -np.inf] = 0
    data[best >= thr] = 100
    return OccupancyGrid(data=data, resolution=cell, origin=origin)


def _prob(threshold: float) -> float:
    if not (isinstance(threshold, float | int) and 0.0 < threshold < 1.0):
        raise ExtractionError(f"threshold must be a probability in (0, 1), got {threshold!r}")
    return float(threshold)


def slice_map(
    tree: OcTree, z: float, *, threshold: float | None = None, max_depth: int = TREE_DEPTH
) -> OccupancyGrid:
    """The 2D map of the leaves whose vertical extent contains height ``z`` (metres, tree frame).

    Args:
        tree: the octree.
        z: height in metres in the tree's frame.
        threshold: occupancy probability at or above which a leaf is occupied (default: the
            tree's, 0.5).
        max_depth: coarsest depth of the cells (16 = the tree's resolution).
    """
    u = height_to_key(tree, z)
    return _extract(tree, u, u, True, threshold, max_depth)


def project_map(
    tree: OcTree,
    z_min: float,
    z_max: float,
    *,
    threshold: float | None = None,
    max_depth: int = TREE_DEPTH,
) -> OccupancyGrid:
    """The 2D map of all leaves overlapping the band ``(z_min, z_max)`` (metres, tree frame)."""
    u_lo = height_to_key(tree, z_min, "z_min")
    u_hi = height_to_key(tree, z_max, "z_max")
    if not u_hi > u_lo:
        raise ExtractionError(f"the band needs z_min < z_max, got {z_min!r} .. {z_max!r}")
    return _extract(tree, u_lo, u_hi, False, threshold, max_depth)


def scale_map(
    tree: OcTree, z_min: float, z_max: float, *, max_depth: int = TREE_DEPTH
) -> OccupancyGrid:
    """Per cell the maximum occupancy probability (0..100) of the leaves in the band, -1 unknown.

    Meaningful for ``.ot`` trees, whose leaves keep their log-odds; map_server reads it in scale
    mode.
    """
    u_lo = height_to_key(tree, z_min, "z_min")
    u_hi = height_to_key(tree, z_max, "z_max")
    if not u_hi > u_lo:
        raise ExtractionError(f"the band needs z_min < z_max, got {z_min!r} .. {z_max!r}")
    best, cell, origin = max_log_odds(tree, u_lo, u_hi, slice_mode=False, max_depth=max_depth)
    known = best > -np.inf
    prob = np.zeros(best.shape)
    prob[known] = 1.0 - 1.0 / (1.0 + np.exp(best[known].astype(np.float64)))
    data = np.where(known, np.round(prob * 100.0), -1).astype(np.int8)
    return OccupancyGrid(data=data, resolution=cell, origin=origin)
