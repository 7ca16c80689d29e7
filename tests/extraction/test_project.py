"""Extraction: equal cell for cell to a reference built on OctoMap's own leaf iterator."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapyard.errors import ExtractionError
from mapyard.extraction import project_map, scale_map, slice_map
from mapyard.octree import KEY_OFFSET, OcTree, read_octree
from tests.conftest import data_file
from tests.octree.helpers import cpp_leaves, random_tree


def reference_map(
    keys: np.ndarray,
    sizes: np.ndarray,
    occupied: np.ndarray,
    resolution: float,
    z_lo: float,
    z_hi: float | None,
) -> tuple[np.ndarray, tuple[float, float]]:
    """The stated semantics, leaf by leaf, in metres (faces compared after rounding to 1e-9 m)."""
    res = resolution
    bottom = np.round((keys[:, 2] - KEY_OFFSET) * res, 9)
    top = np.round((keys[:, 2] + sizes - KEY_OFFSET) * res, 9)
    lo_x, lo_y = keys[:, 0].min(), keys[:, 1].min()
    width = int((keys[:, 0] + sizes).max() - lo_x)
    height = int((keys[:, 1] + sizes).max() - lo_y)
    out = np.full((height, width), -1, np.int8)
    if z_hi is None:
        part = (bottom <= round(z_lo, 9)) & (top > round(z_lo, 9))
    else:
        part = (bottom < round(z_hi, 9)) & (top > round(z_lo, 9))
    # free first, then occupied over it: occupied wins wherever both cover a cell
    for state in (False, True):
        for i in np.flatnonzero(part & (occupied == state)):
            c, r, s = keys[i, 0] - lo_x, keys[i, 1] - lo_y, sizes[i]
            out[r : r + s, c : c + s] = 100 if state else 0
    origin = ((lo_x - KEY_OFFSET) * res, (lo_y - KEY_OFFSET) * res)
    return out, origin


def _cpp_reference(path, pyoctomap):  # type: ignore[no-untyped-def]
    cpp = pyoctomap.OcTree(0.1)
    assert cpp.readBinary(str(path))
    res = cpp.getResolution()
    leaves = cpp_leaves(cpp, res)
    sizes = np.left_shift(1, 16 - leaves["depths"].astype(np.int64))
    threshold = np.float32(cpp.getOccupancyThresLog())
    return leaves["keys"], sizes, leaves["log_odds"] >= threshold, res


CASES = {
    "octomap/geb079.bt": [  # faces: multiples of 0.08 m; 0.05 m and others fall inside voxels
        ("slice", 0.5, None),
        ("slice", 0.0, None),
        ("slice", 0.24, None),
        ("slice", 1.2, None),
        ("band", 0.05, 1.8),
        ("band", 0.0, 0.08),
        ("band", 0.16, 2.4),
        ("band", -0.32, 2.8),
    ],
    "octomap/fr_078_tidyup.bt": [
        ("slice", -4.5, None),
        ("slice", -3.0, None),
        ("slice", -5.15, None),
        ("band", -5.0, -3.0),
        ("band", -4.25, -2.5),
        ("band", -5.8, 0.05),
    ],
}


@pytest.mark.realdata
@pytest.mark.octomap
@pytest.mark.parametrize("name", sorted(CASES))
def test_equals_cpp_leaf_iterator_reference(name: str, pyoctomap) -> None:  # type: ignore[no-untyped-def]
    path = data_file(name)
    tree = read_octree(path)
    keys, sizes, occupied, res = _cpp_reference(path, pyoctomap)
    assert res == tree.resolution
    for kind, a, b in CASES[name]:
        grid = slice_map(tree, a) if kind == "slice" else project_map(tree, a, b)
        expected, origin = reference_map(keys, sizes, occupied, res, a, b)
        assert grid.data.shape == expected.shape
        np.testing.assert_allclose(grid.origin[:2], origin, atol=1e-12)
        mismatch = int(np.count_nonzero(grid.data != expected))
        assert mismatch == 0, f"{name} {kind} {a} {b}: {mismatch} cells differ"
        assert np.count_nonzero(expected == 100) > 0


def _brute_force(tree: OcTree, z_lo: float, z_hi: float) -> np.ndarray:
    """Per cell: any occupied leaf in the band covering it, by explicit search."""
    keys, sizes, occ = tree.keys.astype(np.int64), tree.leaf_sizes_cells, tree.occupied
    res = tree.resolution
    lo = keys[:, :2].min(axis=0)
    hi = (keys[:, :2] + sizes[:, None]).max(axis=0)
    out = np.full((hi[1] - lo[1], hi[0] - lo[0]), -1, np.int8)
    for r in range(out.shape[0]):
        for c in range(out.shape[1]):
            x, y = lo[0] + c, lo[1] + r
            cover = (keys[:, 0] <= x) & (x < keys[:, 0] + sizes) & (keys[:, 1] <= y)
            cover &= y < keys[:, 1] + sizes
            bottom = (keys[:, 2] - KEY_OFFSET) * res
            cover &= (bottom < z_hi - 1e-9) & (bottom + sizes * res > z_lo + 1e-9)
            if np.any(cover & occ):
                out[r, c] = 100
            elif np.any(cover):
                out[r, c] = 0
    return out


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    z_lo=st.floats(-1.0, 0.9, allow_nan=False),
    thickness=st.floats(0.01, 1.5, allow_nan=False),
)
def test_cell_occupied_iff_an_occupied_leaf_in_band_covers_it(
    seed: int, z_lo: float, thickness: float
) -> None:
    from mapyard.octree import prune

    tree = prune(random_tree(np.random.default_rng(seed), 250, extent=16))
    grid = project_map(tree, z_lo, z_lo + thickness)
    np.testing.assert_array_equal(grid.data, _brute_force(tree, z_lo, z_lo + thickness))


def test_pruned_leaf_covers_all_cells_under_it() -> None:
    big = OcTree(
        resolution=0.5,
        keys=np.array([[KEY_OFFSET, KEY_OFFSET, KEY_OFFSET]], np.uint16),
        depths=np.array([14], np.uint8),  # a cube of 4 x 4 x 4 finest voxels, 2 m
        log_odds=np.array([2.0], np.float32),
    )
    grid = project_map(big, 0.1, 0.2)
    assert grid.data.shape == (4, 4) and np.all(grid.data == 100)
    assert grid.origin == (0.0, 0.0, 0.0)
    assert np.all(slice_map(big, 1.99).data == 100)
    assert np.all(slice_map(big, 2.0).data == -1)  # the top face belongs to the voxel above


def test_coarser_max_depth_merges_like_octomap_iterator() -> None:
    tree = random_tree(np.random.default_rng(9), 400, extent=16)
    fine = project_map(tree, -0.8, 0.8)
    coarse = project_map(tree, -0.8, 0.8, max_depth=15)
    assert coarse.resolution == 2 * fine.resolution
    # a coarse cell is occupied iff one of its 2x2x2 children in the coarse band is occupied:
    # the band -0.8..0.8 is aligned to 0.2 m, so coarse and fine bands coincide here
    h, w = coarse.data.shape
    f = np.full((2 * h, 2 * w), -1, np.int8)
    f[: fine.data.shape[0], : fine.data.shape[1]] = fine.data
    blocks = f.reshape(h, 2, w, 2).max(axis=(1, 3))
    np.testing.assert_array_equal(coarse.data, blocks)


def test_scale_map_holds_max_probability_in_band() -> None:
    tree = OcTree(
        resolution=1.0,
        keys=np.array([[KEY_OFFSET, KEY_OFFSET, KEY_OFFSET + z] for z in range(3)], np.uint16),
        depths=np.full(3, 16, np.uint8),
        log_odds=np.array([0.0, 1.0, -1.0], np.float32),
    )
    grid = scale_map(tree, 0.5, 2.5)  # takes the voxels at z = 0, 1 and 2
    assert grid.data.shape == (1, 1)
    assert grid.data[0, 0] == round(100 / (1 + np.exp(-1.0)))
    assert scale_map(tree, 2.1, 2.9).data[0, 0] == round(100 / (1 + np.exp(1.0)))


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda t: slice_map(t, float("nan")), "finite"),
        (lambda t: project_map(t, 1.0, 0.5), "z_min < z_max"),
        (lambda t: project_map(t, 0.0, 1.0, max_depth=0), "max_depth"),
        (lambda t: project_map(t, 0.0, 1.0, threshold=1.5), "threshold"),
    ],
)
def test_impossible_parameters(call, message) -> None:  # type: ignore[no-untyped-def]
    tree = random_tree(np.random.default_rng(0), 20)
    with pytest.raises(ExtractionError, match=message):
        call(tree)


def test_threshold_changes_what_counts_as_occupied() -> None:
    tree = random_tree(np.random.default_rng(2), 300, log_odds=True)
    loose = project_map(tree, -5, 5, threshold=0.3)
    strict = project_map(tree, -5, 5, threshold=0.9)
    assert np.count_nonzero(loose.data == 100) > np.count_nonzero(strict.data == 100)
    # known cells are the same whatever the threshold
    np.testing.assert_array_equal(loose.data >= 0, strict.data >= 0)
