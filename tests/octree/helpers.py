"""Test helpers for octrees: random trees made by the project's own code, C++ leaf dumps."""

from __future__ import annotations

from typing import Any

import numpy as np

from mapyard.octree import KEY_OFFSET, OcTree
from mapyard.octree.structure import morton


def random_tree(
    rng: np.random.Generator,
    n: int = 300,
    extent: int = 64,
    *,
    color: bool = False,
    log_odds: bool = False,
) -> OcTree:
    """A tree of ``n`` distinct finest voxels near the origin, random states (or log-odds)."""
    flat = rng.choice(extent**3, size=min(n, extent**3), replace=False)
    keys = np.stack(np.unravel_index(flat, (extent,) * 3), axis=1) + KEY_OFFSET - extent // 2
    if log_odds:
        values = rng.uniform(-2.0, 3.5, len(flat)).astype(np.float32)
    else:
        values = np.where(rng.random(len(flat)) < 0.4, np.float32(3.5110), np.float32(-1.9924))
    return OcTree(
        resolution=0.1,
        keys=keys.astype(np.uint16),
        depths=np.full(len(flat), 16, np.uint8),
        log_odds=values.astype(np.float32),
        colors=rng.integers(0, 256, (len(flat), 3)).astype(np.uint8) if color else None,
        tree_type="ColorOcTree" if color else "OcTree",
    )


def canonical(tree: OcTree) -> tuple[np.ndarray, ...]:
    """Leaves sorted into pre-order, as plain arrays, for equality checks."""
    order = np.lexsort((tree.depths, morton(tree.keys)))
    out = [tree.keys[order].astype(np.int64), tree.depths[order], tree.log_odds[order]]
    if tree.colors is not None:
        out.append(tree.colors[order])
    return tuple(out)


def expand(tree: OcTree) -> dict[tuple[int, int, int], bool]:
    """Finest voxel -> occupied, for every voxel under every leaf (small trees only)."""
    states: dict[tuple[int, int, int], bool] = {}
    occ = tree.occupied
    for key, size, o in zip(tree.keys.astype(int), tree.leaf_sizes_cells, occ, strict=True):
        for dx in range(size):
            for dy in range(size):
                for dz in range(size):
                    states[(key[0] + dx, key[1] + dy, key[2] + dz)] = bool(o)
    return states


def cpp_leaves(cpp_tree: Any, resolution: float) -> dict[str, np.ndarray]:
    """Leaves of a pyoctomap tree, through OctoMap's own leaf iterator, snapped to integer keys."""
    keys, depths, values, colors = [], [], [], []
    for it in cpp_tree.begin_leafs():
        c = np.asarray(it.getCoordinate(), dtype=np.float64)
        size = it.getSize()
        keys.append(np.round((c - size / 2) / resolution).astype(np.int64) + KEY_OFFSET)
        depths.append(it.getDepth())
        values.append(it.current_node.getLogOdds())
        if hasattr(it, "getColor"):
            colors.append(it.getColor())
    out = {
        "keys": np.array(keys, dtype=np.int64).reshape(-1, 3),
        "depths": np.array(depths, dtype=np.uint8),
        "log_odds": np.array(values, dtype=np.float32),
    }
    if colors:
        out["colors"] = np.array(colors, dtype=np.uint8)
    order = np.lexsort((out["depths"], morton(out["keys"])))
    return {k: v[order] for k, v in out.items()}
