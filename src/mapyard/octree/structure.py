"""Tree structure from leaf arrays: Morton order, inner nodes, pruning. All vectorised.

A pre-order (depth-first, children in index order ``x | y << 1 | z << 2``) walk of an octree visits
nodes in increasing Morton code of their minimum corner, ancestors before descendants that share
that corner. Sorting by ``(morton(min_key), depth)`` therefore gives OctoMap's stream order without
building a pointer tree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import ParameterError
from mapyard.octree.tree import TREE_DEPTH, OcTree


def _spread_bits(v: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """Insert two zero bits between each of the low 16 bits of ``v``."""
    v = v & np.uint64(0xFFFF)
    v = (v | (v << np.uint64(16))) & np.uint64(0x0000FF0000FF)
    v = (v | (v << np.uint64(8))) & np.uint64(0x00F00F00F00F)
    v = (v | (v << np.uint64(4))) & np.uint64(0x0C30C30C30C3)
    v = (v | (v << np.uint64(2))) & np.uint64(0x249249249249)
    return v


def morton(keys: NDArray[np.integer]) -> NDArray[np.uint64]:
    """48-bit Morton code of (N, 3) keys: bit ``3b + a`` is bit ``b`` of axis ``a``."""
    k = keys.astype(np.uint64)
    return (
        _spread_bits(k[:, 0])
        | (_spread_bits(k[:, 1]) << np.uint64(1))
        | (_spread_bits(k[:, 2]) << np.uint64(2))
    )


def sort_leaves(tree: OcTree) -> OcTree:
    """The same tree with its leaves in OctoMap's depth-first order."""
    order = np.argsort(morton(tree.keys), kind="stable")
    if np.all(order[1:] > order[:-1]):
        return tree
    return _take(tree, order)


def _take(tree: OcTree, index: NDArray[np.intp]) -> OcTree:
    return OcTree(
        resolution=tree.resolution,
        keys=tree.keys[index],
        depths=tree.depths[index],
        log_odds=tree.log_odds[index],
        colors=None if tree.colors is None else tree.colors[index],
        tree_type=tree.tree_type,
        sensor_model=tree.sensor_model,
    )


def check_leaves(tree: OcTree) -> None:
    """Raise ``ParameterError`` unless leaves are aligned to their depth and do not overlap."""
    if tree.num_leaves == 0:
        return
    sizes = tree.leaf_sizes_cells
    keys = tree.keys.astype(np.int64)
    if np.any(keys % sizes[:, None]):
        raise ParameterError("a leaf's key is not aligned to its depth")
    codes = morton(tree.keys).astype(np.int64)
    order = np.argsort(codes, kind="stable")
    start = codes[order]
    end = start + sizes[order] ** 3
    if np.any(start[1:] < end[:-1]):
        raise ParameterError("leaves overlap: each point of space may belong to one leaf only")


@dataclass(frozen=True, slots=True)
class InnerNodes:
    """Inner nodes of a tree in pre-order.

    Attributes:
        keys: (M, 3) int64 min-corner keys.
        depths: (M,) int64 depths (0 = root).
        child_codes: (M,) int64, the 16-bit ``.bt`` child word (2 bits per child).
        child_mask: (M,) int64, the ``.ot`` child byte (1 bit per child).
        log_odds: (M,) float32, max over children (OctoMap's ``updateInnerOccupancy``).
        colors: (M, 3) uint8 average of set children's colours (``ColorOcTree``), else ``None``.
    """

    keys: NDArray[np.int64]
    depths: NDArray[np.int64]
    child_codes: NDArray[np.int64]
    child_mask: NDArray[np.int64]
    log_odds: NDArray[np.float32]
    colors: NDArray[np.uint8] | None


def inner_nodes(tree: OcTree, occupied: NDArray[np.bool_] | None = None) -> InnerNodes:
    """Enumerate the inner nodes above the leaves, bottom-up, then sort them into pre-order.

    Args:
        tree: a tree with at least one leaf below the root.
        occupied: (N,) bool leaf states for the ``.bt`` child codes (default: the tree's threshold).
    """
    occ = tree.occupied if occupied is None else occupied
    leaf_keys = tree.keys.astype(np.int64)
    leaf_depths = tree.depths.astype(np.int64)
    if np.any(leaf_depths == 0):
        raise ParameterError("a tree whose root is a leaf has no stream representation")
    # Per level: ids of inner nodes at that depth and what their children contribute.
    level_keys: list[NDArray[np.int64]] = []
    level_codes: list[NDArray[np.int64]] = []
    level_masks: list[NDArray[np.int64]] = []
    level_values: list[NDArray[np.float32]] = []
    level_colors: list[NDArray[np.uint8]] = []
    has_color = tree.colors is not None
    # Children at depth d+1 of inner nodes at depth d: leaves at d+1 plus inner nodes at d+1.
    child_keys = np.zeros((0, 3), np.int64)
    child_code = np.zeros(0, np.int64)
    child_vals = np.zeros(0, np.float32)
    child_cols = np.zeros((0, 3), np.int64)
    for depth in range(TREE_DEPTH - 1, -1, -1):
        at = leaf_depths == depth + 1
        k = np.concatenate([leaf_keys[at], child_keys])
        if len(k) == 0:
            level_keys.append(np.zeros((0, 3), np.int64))
            level_codes.append(np.zeros(0, np.int64))
            level_masks.append(np.zeros(0, np.int64))
            level_values.append(np.zeros(0, np.float32))
            level_colors.append(np.zeros((0, 3), np.uint8))
            continue
        codes = np.concatenate([np.where(occ[at], 2, 1).astype(np.int64), child_code])
        vals = np.concatenate([tree.log_odds[at], child_vals])
        cols = (
            np.concatenate([tree.colors[at].astype(np.int64), child_cols])  # type: ignore[index]
            if has_color
            else None
        )
        shift = TREE_DEPTH - depth - 1
        bit = (k >> shift) & 1
        index = bit[:, 0] | (bit[:, 1] << 1) | (bit[:, 2] << 2)
        parent = (k >> (shift + 1)) << (shift + 1)
        packed = (parent[:, 0] << 32) | (parent[:, 1] << 16) | parent[:, 2]
        uniq, inverse = np.unique(packed, return_inverse=True)
        m = len(uniq)
        pkeys = np.stack([uniq >> 32, (uniq >> 16) & 0xFFFF, uniq & 0xFFFF], axis=1)
        word = np.bincount(inverse, weights=codes << (2 * index), minlength=m).astype(np.int64)
        mask = np.bincount(inverse, weights=1 << index, minlength=m).astype(np.int64)
        value = np.full(m, -np.finfo(np.float32).max, np.float32)
        np.maximum.at(value, inverse, vals)
        level_keys.append(pkeys)
        level_codes.append(word)
        level_masks.append(mask)
        level_values.append(value)
        if cols is not None:
            level_colors.append(_average_child_color(inverse, cols, m))
        child_keys, child_code, child_vals = pkeys, np.full(m, 3, np.int64), value
        child_cols = level_colors[-1].astype(np.int64) if has_color else child_cols
    depths = np.concatenate(
        [np.full(len(kk), TREE_DEPTH - 1 - i, np.int64) for i, kk in enumerate(level_keys)]
    )
    keys = np.concatenate(level_keys)
    order = np.lexsort((depths, morton(keys)))
    return InnerNodes(
        keys=keys[order],
        depths=depths[order],
        child_codes=np.concatenate(level_codes)[order],
        child_mask=np.concatenate(level_masks)[order],
        log_odds=np.concatenate(level_values)[order],
        colors=np.concatenate(level_colors)[order] if has_color else None,
    )


def _average_child_color(
    inverse: NDArray[np.intp], colors: NDArray[np.int64], m: int
) -> NDArray[np.uint8]:
    """ColorOcTree's ``getAverageChildColor``: integer mean of non-white children, else white."""
    is_set = np.any(colors != 255, axis=1)
    count = np.bincount(inverse, weights=is_set, minlength=m)
    out = np.full((m, 3), 255, np.int64)
    have = count > 0
    for c in range(3):
        total = np.bincount(inverse, weights=np.where(is_set, colors[:, c], 0), minlength=m)
        out[have, c] = total[have].astype(np.int64) // count[have].astype(np.int64)
    return out.astype(np.uint8)


def to_max_likelihood(tree: OcTree, threshold: float | None = None) -> OcTree:
    """OctoMap's ``toMaxLikelihood``: every leaf becomes clamp_max if occupied, else clamp_min."""
    occ = tree.occupied if threshold is None else tree.occupied_at(threshold)
    sm = tree.sensor_model
    values = np.where(occ, np.float32(sm.log_clamp_max), np.float32(sm.log_clamp_min))
    return OcTree(
        resolution=tree.resolution,
        keys=tree.keys,
        depths=tree.depths,
        log_odds=values.astype(np.float32),
        colors=tree.colors,
        tree_type=tree.tree_type,
        sensor_model=sm,
    )


def prune(tree: OcTree) -> OcTree:
    """OctoMap's ``prune``: replace 8 sibling leaves of equal log-odds by their parent, repeatedly.

    The parent takes the first child's data (its colour too), as ``pruneNode`` copies child 0.
    Returns leaves in pre-order.
    """
    tree = sort_leaves(tree)
    keys = tree.keys.astype(np.int64)
    depths = tree.depths.astype(np.int64)
    values = tree.log_odds
    colors = tree.colors
    for depth in range(TREE_DEPTH, 0, -1):
        at = np.flatnonzero(depths == depth)
        if len(at) < 8:
            continue
        shift = TREE_DEPTH - depth + 1
        parent = keys[at] >> shift
        packed = (parent[:, 0] << 32) | (parent[:, 1] << 16) | parent[:, 2]
        # leaves are in pre-order, so siblings are contiguous; find runs of 8 equal parents
        start = np.flatnonzero(np.r_[True, packed[1:] != packed[:-1]])
        length = np.diff(np.r_[start, len(packed)])
        full = start[length == 8]
        if len(full) == 0:
            continue
        group = at[full[:, None] + np.arange(8)]
        same = np.all(values[group] == values[group[:, :1]], axis=1)
        group = group[same]
        if len(group) == 0:
            continue
        first = group[:, 0]
        drop = np.zeros(len(depths), bool)
        drop[group[:, 1:].ravel()] = True
        keys[first] = (keys[first] >> shift) << shift
        depths[first] = depth - 1
        keep = ~drop
        keys, depths, values = keys[keep], depths[keep], values[keep]
        colors = None if colors is None else colors[keep]
    return OcTree(
        resolution=tree.resolution,
        keys=keys.astype(np.uint16),
        depths=depths.astype(np.uint8),
        log_odds=values,
        colors=colors,
        tree_type=tree.tree_type,
        sensor_model=tree.sensor_model,
    )
