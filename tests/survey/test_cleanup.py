"""Radius outlier removal and Euclidean clustering against slow references written from PCL's
definitions (``RadiusOutlierRemoval``, ``extractEuclideanClusters``), and the lattice variants
against the k-d tree ones."""

from __future__ import annotations

import numpy as np
import pytest

from mapyard.errors import ParameterError
from mapyard.survey.cleanup import (
    euclidean_clusters,
    lattice_cleanup,
    lattice_clusters,
    lattice_outlier_mask,
    lattice_pairs,
    radius_outlier_mask,
)


def pcl_radius_outlier(points: np.ndarray, radius: float, min_neighbours: int) -> list[bool]:
    """PCL >= 1.8: k = radiusSearch(p) counts p itself; removed iff k <= min_pts_radius."""
    keep = []
    for p in points:
        k = sum(np.sum((q - p) ** 2) <= radius * radius for q in points)
        keep.append(not k <= min_neighbours)
    return keep


def pcl_euclidean(points: np.ndarray, tol: float, lo: int, hi: int) -> list[list[int]]:
    """extractEuclideanClusters: a seed queue per unprocessed point, grown by radius search."""
    processed = [False] * len(points)
    clusters = []
    for i in range(len(points)):
        if processed[i]:
            continue
        queue, processed[i], k = [i], True, 0
        while k < len(queue):
            p = points[queue[k]]
            for j in range(len(points)):
                if not processed[j] and np.sum((points[j] - p) ** 2) <= tol * tol:
                    queue.append(j)
                    processed[j] = True
            k += 1
        if lo <= len(queue) <= hi:
            clusters.append(sorted(queue))
    clusters.sort(key=lambda c: (-len(c), c[0]))
    return clusters


@pytest.mark.parametrize("seed", range(5))
def test_radius_outlier_matches_pcl_definition(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pts = np.concatenate([rng.normal(0, 0.1, (40, 2)), rng.uniform(-1, 1, (20, 2))])
    for radius, m in ((0.07, 1), (0.13, 3), (0.3, 0)):
        assert radius_outlier_mask(pts, radius, m).tolist() == pcl_radius_outlier(pts, radius, m)


@pytest.mark.parametrize("seed", range(5))
def test_euclidean_clusters_match_pcl_definition(seed: int) -> None:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-2, 2, (5, 2))
    pts = np.concatenate([c + rng.normal(0, 0.08, (rng.integers(1, 15), 2)) for c in centres])
    for tol, lo, hi in ((0.1, 1, 1000), (0.2, 3, 10), (0.05, 2, 4)):
        got = [c.tolist() for c in euclidean_clusters(pts, tol, lo, hi)]
        assert got == pcl_euclidean(pts, tol, lo, hi)


def test_hand_case_line_and_isolated_cell() -> None:
    # five cells in a row 5 cm apart, one 50 cm away: with r = 6 cm and m = 1 the isolated one
    # goes; the ends of the row have one neighbour each and stay
    pts = np.array([[0.05 * i, 0.0] for i in range(5)] + [[0.5, 0.5]])
    assert radius_outlier_mask(pts, 0.06, 1).tolist() == [True] * 5 + [False]
    assert radius_outlier_mask(pts, 0.06, 2).tolist() == [False, True, True, True, False, False]
    clusters = euclidean_clusters(pts, 0.06)
    assert [c.tolist() for c in clusters] == [[0, 1, 2, 3, 4], [5]]
    assert [c.tolist() for c in euclidean_clusters(pts, 0.06, 2)] == [[0, 1, 2, 3, 4]]
    assert euclidean_clusters(pts, 0.06, 1, 4)[0].tolist() == [5]  # too large: dropped, not split


@pytest.mark.parametrize("seed", range(4))
def test_lattice_variants_equal_kd_tree_on_cell_centres(seed: int) -> None:
    rng = np.random.default_rng(seed)
    width, height, res = 40, 30, 0.05
    cells = np.unique(rng.integers(0, width * height, 300))
    centres = np.stack([(cells % width + 0.5) * res, (cells // width + 0.5) * res], axis=1)
    for radius, m in ((0.12, 2), (0.08, 1), (0.18, 5)):
        np.testing.assert_array_equal(
            lattice_outlier_mask(cells, width, height, radius / res, m),
            radius_outlier_mask(centres, radius, m),
        )
    for tol, lo in ((0.18, 4), (0.06, 1)):
        got = lattice_clusters(cells, width, height, tol / res, lo)
        expected = euclidean_clusters(centres, tol, lo)
        assert [c.tolist() for c in got] == [c.tolist() for c in expected]
    # both stages from one stencil pass: outliers out, then clusters of what is left
    keep, groups = lattice_cleanup(
        cells, width, height, outlier_cells=0.12 / res, min_neighbours=2,
        tolerance_cells=0.18 / res, min_size=4,
    )  # fmt: skip
    mask = radius_outlier_mask(centres, 0.12, 2)
    np.testing.assert_array_equal(keep, mask)
    kept = np.flatnonzero(mask)
    expected = [kept[c] for c in euclidean_clusters(centres[kept], 0.18, 4)]
    assert [g.tolist() for g in groups] == [e.tolist() for e in expected]


def test_lattice_pairs_counts_each_pair_once() -> None:
    # a 3 x 3 block: 12 pairs at 1 cell, 8 at sqrt(2) cells
    cells = np.array([r * 10 + c for r in range(3) for c in range(3)])
    assert len(lattice_pairs(cells, 10, 10, 1.0)) == 12
    assert len(lattice_pairs(cells, 10, 10, 1.5)) == 20
    assert len({tuple(sorted(p)) for p in lattice_pairs(cells, 10, 10, 3.0).tolist()}) == 36


def test_bad_arguments_raise() -> None:
    with pytest.raises(ParameterError, match="radius"):
        radius_outlier_mask(np.zeros((3, 2)), 0.0, 1)
    with pytest.raises(ParameterError, match="points"):
        euclidean_clusters(np.zeros((3, 4)), 0.1)
    with pytest.raises(ParameterError, match="min_size"):
        euclidean_clusters(np.zeros((3, 2)), 0.1, 5, 2)
