"""Statistics of an octree, as ``mapyard info`` shows them."""

from __future__ import annotations

from typing import Any

import numpy as np

from mapyard.octree.tree import KEY_OFFSET, TREE_DEPTH, OcTree

SURFACE_FACTOR = 2.5
SEARCH_SHARE = 0.4


def occupied_area_by_layer(tree: OcTree) -> tuple[int, np.ndarray]:
    """Occupied horizontal area (finest cells) of every finest z layer.

    Returns:
        The key of the lowest layer and (L,) float64 areas in cells, layer ``i`` at key ``lo + i``.
    """
    occ = tree.occupied
    z = tree.keys[occ, 2].astype(np.int64)
    size = tree.leaf_sizes_cells[occ]
    if len(z) == 0:
        return 0, np.zeros(0)
    lo = int(z.min())
    length = int((z + size).max()) - lo
    area = (size * size).astype(np.float64)
    diff = np.bincount(z - lo, weights=area, minlength=length + 1)
    diff -= np.bincount(z + size - lo, weights=area, minlength=length + 1)
    return lo, np.cumsum(diff)[:length]


def floor_and_ceiling(tree: OcTree) -> tuple[float | None, float | None]:
    """Heights of the floor (top of the most-covered low layer) and the ceiling (bottom of the
    most-covered high layer), metres.

    The lowest and highest ``SEARCH_SHARE`` of the occupied height range are searched; a layer is a
    surface if its occupied area is at least ``SURFACE_FACTOR`` times the median layer's, and of the
    layers within half the best one's area the floor is the highest, the ceiling the lowest.
    ``None`` where the map shows no such surface.
    """
    lo, area = occupied_area_by_layer(tree)
    if len(area) < 3:
        return None, None
    surface = SURFACE_FACTOR * float(np.median(area))
    n = len(area)
    band = max(1, int(n * SEARCH_SHARE))
    # of the layers close to the best, the floor is the highest and the ceiling the lowest
    low_side, high_side = area[:band], area[n - band :]
    low = int(np.flatnonzero(low_side >= 0.5 * low_side.max())[-1])
    high = n - band + int(np.flatnonzero(high_side >= 0.5 * high_side.max())[0])
    res = tree.resolution
    floor = (lo + low + 1 - KEY_OFFSET) * res if area[low] >= surface else None
    ceiling = (lo + high - KEY_OFFSET) * res if area[high] >= surface else None
    if floor is not None and ceiling is not None and ceiling <= floor:
        ceiling = None
    return floor, ceiling


def tree_info(tree: OcTree) -> dict[str, Any]:
    """Resolution, node and leaf counts, depth histogram, bounding box, floor and ceiling."""
    occ = tree.occupied
    info: dict[str, Any] = {
        "tree_type": tree.tree_type,
        "resolution": tree.resolution,
        "nodes": tree.num_nodes(),
        "leaves": tree.num_leaves,
        "occupied_leaves": int(occ.sum()),
        "free_leaves": int((~occ).sum()),
        "depth_histogram": {
            int(d): int(c)
            for d, c in enumerate(np.bincount(tree.depths, minlength=TREE_DEPTH + 1))
            if c
        },
        "bbox_min": None,
        "bbox_max": None,
        "floor": None,
        "ceiling": None,
    }
    if tree.num_leaves:
        lo, hi = tree.metric_bounds()
        info["bbox_min"] = [float(v) for v in lo]
        info["bbox_max"] = [float(v) for v in hi]
        if occ.any():
            info["floor"], info["ceiling"] = floor_and_ceiling(tree)
    return info
