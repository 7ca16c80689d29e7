"""Stage 3, clean-up: isolated cells out, then Euclidean clusters, with PCL's semantics.

``radius_outlier_mask`` is ``pcl::RadiusOutlierRemoval`` (PCL >= 1.8,
``filters/impl/radius_outlier_removal.hpp``): ``radiusSearch`` counts the query point itself, and
a point is removed when that count ``k <= min_pts_radius``, so a point stays iff at least
``min_neighbours`` *other* points lie within ``radius``. (PCL before 1.8 compared ``k <
min_pts_radius``, counting the point as its own neighbour.)

``euclidean_clusters`` is ``pcl::EuclideanClusterExtraction::extract``
(``segmentation/impl/extract_clusters.hpp``): breadth-first region growing from each unprocessed
point over ``radiusSearch(tolerance)``, i.e. the connected components of the graph "distance <=
tolerance"; a component is kept iff ``min_size <= size <= max_size`` (larger ones are dropped,
not split), and clusters come largest first. The ``lattice_*`` variants give the same result for
points that are cell centres, from a fixed stencil of neighbour offsets instead of a k-d tree
(what the survey runs at every pass). Distances use ``<=`` (scipy's ``cKDTree``); a
point at exactly the radius is a tie between libraries, so radii on a lattice distance of the
points (cell centres) are best avoided.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from mapyard.errors import ParameterError


def _points(points: ArrayLike) -> NDArray[np.float64]:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or not np.all(np.isfinite(p)):
        raise ParameterError(f"points must be finite (N, 2) or (N, 3), got shape {p.shape}")
    return p


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, float | int) and np.isfinite(value) and value > 0):
        raise ParameterError(f"{name} must be a finite number > 0 (metres), got {value!r}")


def radius_outlier_mask(points: ArrayLike, radius: float, min_neighbours: int) -> NDArray[np.bool_]:
    """(N,) True for the points ``RadiusOutlierRemoval`` keeps.

    Args:
        points: (N, 2) or (N, 3) coordinates, metres.
        radius: search radius, metres (> 0).
        min_neighbours: other points needed within ``radius`` (>= 0; 0 keeps every point).
    """
    p = _points(points)
    _positive("radius", radius)
    if not (isinstance(min_neighbours, int | np.integer) and min_neighbours >= 0):
        raise ParameterError(f"min_neighbours must be an integer >= 0, got {min_neighbours!r}")
    if len(p) == 0 or min_neighbours == 0:
        return np.ones(len(p), bool)
    counts = cKDTree(p).query_ball_point(p, radius, return_length=True)
    return np.asarray(counts - 1 >= min_neighbours)


def euclidean_clusters(
    points: ArrayLike, tolerance: float, min_size: int = 1, max_size: int = 2**31 - 1
) -> list[NDArray[np.int64]]:
    """Indices of each cluster ``EuclideanClusterExtraction`` finds, largest first.

    Args:
        points: (N, 2) or (N, 3) coordinates, metres.
        tolerance: neighbour distance, metres (> 0).
        min_size, max_size: cluster sizes kept, points (inclusive).

    Returns:
        One sorted int64 index array per cluster; ties in size keep the order of their smallest
        index.
    """
    p = _points(points)
    _positive("tolerance", tolerance)
    if not (1 <= min_size <= max_size):
        raise ParameterError(f"need 1 <= min_size <= max_size, got {min_size}, {max_size}")
    n = len(p)
    if n == 0:
        return []
    pairs = cKDTree(p).query_pairs(tolerance, output_type="ndarray")
    return _components(n, pairs.astype(np.int64).reshape(-1, 2), min_size, max_size)


def lattice_offsets(radius_cells: float) -> NDArray[np.int64]:
    """(K, 2) ``(d_col, d_row)`` offsets with ``0 < |d| <= radius_cells`` in one half plane
    (``d_row > 0``, or ``d_row == 0`` and ``d_col > 0``): each neighbour pair once."""
    k = int(np.floor(radius_cells))
    grid_c, grid_r = np.meshgrid(np.arange(-k, k + 1), np.arange(0, k + 1))
    dc, dr = grid_c.ravel(), grid_r.ravel()
    keep = (dc * dc + dr * dr <= radius_cells * radius_cells) & ((dr > 0) | (dc > 0))
    return np.stack([dc[keep], dr[keep]], axis=1).astype(np.int64)


def lattice_pairs(
    cells: ArrayLike, width: int, height: int, radius_cells: float, *, squared: bool = False
) -> Any:
    """(P, 2) index pairs ``(i, j)`` (each unordered pair once) of flat cells
    (``row * width + col``, unique) whose centres lie within ``radius_cells`` cell edges:
    ``cKDTree.query_pairs`` on cell centres, by lookups of a fixed stencil instead of a tree
    (cells are lattice points). With ``squared``, also the (P,) squared distances in cells²."""
    flat = np.asarray(cells, dtype=np.int64).reshape(-1)
    if len(flat) == 0:
        empty = np.zeros((0, 2), np.int64)
        return (empty, np.zeros(0, np.int64)) if squared else empty
    col, row = flat % width, flat // width
    c0, r0 = int(col.min()), int(row.min())
    w, h = int(col.max()) - c0 + 1, int(row.max()) - r0 + 1
    index = np.full(w * h, -1, np.int64)
    local = (row - r0) * w + (col - c0)
    index[local] = np.arange(len(flat))
    out, dist = [], []
    for dc, dr in lattice_offsets(radius_cells):
        ok = (col - c0 + dc >= 0) & (col - c0 + dc < w) & (row - r0 + dr < h)
        j = index[local[ok] + dr * w + dc]
        i = np.flatnonzero(ok)[j >= 0]
        out.append(np.stack([i, j[j >= 0]], axis=1))
        dist.append(np.full(len(i), dc * dc + dr * dr, np.int64))
    pairs = np.concatenate(out) if out else np.zeros((0, 2), np.int64)
    if squared:
        return pairs, (np.concatenate(dist) if dist else np.zeros(0, np.int64))
    return pairs


def lattice_cleanup(
    cells: ArrayLike,
    width: int,
    height: int,
    *,
    outlier_cells: float,
    min_neighbours: int,
    tolerance_cells: float,
    min_size: int = 1,
    max_size: int = 2**31 - 1,
) -> tuple[NDArray[np.bool_], list[NDArray[np.int64]]]:
    """``lattice_outlier_mask`` then ``lattice_clusters`` of the kept cells, from one stencil
    pass. Returns the keep mask and the clusters as indices into ``cells``."""
    flat = np.asarray(cells, dtype=np.int64).reshape(-1)
    pairs, d2 = lattice_pairs(
        flat, width, height, max(outlier_cells, tolerance_cells), squared=True
    )
    keep = np.ones(len(flat), bool)
    if min_neighbours > 0:
        close = pairs[d2 <= outlier_cells * outlier_cells]
        keep = np.bincount(close.ravel(), minlength=len(flat)) >= min_neighbours
    kept = np.flatnonzero(keep)
    renum = np.full(len(flat), -1, np.int64)
    renum[kept] = np.arange(len(kept))
    link = pairs[(d2 <= tolerance_cells * tolerance_cells) & keep[pairs[:, 0]] & keep[pairs[:, 1]]]
    groups = _components(len(kept), renum[link], min_size, max_size) if len(kept) else []
    return keep, [kept[g] for g in groups]


def lattice_outlier_mask(
    cells: ArrayLike, width: int, height: int, radius_cells: float, min_neighbours: int
) -> NDArray[np.bool_]:
    """``radius_outlier_mask`` of the cells' centres, by ``lattice_pairs``."""
    flat = np.asarray(cells, dtype=np.int64).reshape(-1)
    if min_neighbours == 0 or len(flat) == 0:
        return np.ones(len(flat), bool)
    pairs = lattice_pairs(flat, width, height, radius_cells)
    counts = np.bincount(pairs.ravel(), minlength=len(flat))
    return np.asarray(counts >= min_neighbours)


def lattice_clusters(
    cells: ArrayLike,
    width: int,
    height: int,
    tolerance_cells: float,
    min_size: int = 1,
    max_size: int = 2**31 - 1,
) -> list[NDArray[np.int64]]:
    """``euclidean_clusters`` of the cells' centres, by ``lattice_pairs``."""
    flat = np.asarray(cells, dtype=np.int64).reshape(-1)
    n = len(flat)
    if n == 0:
        return []
    pairs = lattice_pairs(flat, width, height, tolerance_cells)
    return _components(n, pairs, min_size, max_size)


def _components(
    n: int, pairs: NDArray[np.int64], min_size: int, max_size: int
) -> list[NDArray[np.int64]]:
    graph = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    order = np.argsort(labels, kind="stable")
    bounds = np.flatnonzero(np.diff(labels[order])) + 1
    groups = [g.astype(np.int64) for g in np.split(order, bounds)]
    kept = [g for g in groups if min_size <= len(g) <= max_size]
    kept.sort(key=lambda g: (-len(g), int(g[0])))
    return kept
