"""Map cache keys: equal keys must mean identical grids (heights enter only through voxel faces)."""

from __future__ import annotations

import numpy as np
import pytest

from mapyard.extraction import project_map, slice_map
from mapyard.service.keys import band_fields, map_key, slice_fields, threshold_key
from mapyard.sim.sample import sample_environment

RES = 0.1


@pytest.fixture(scope="module")
def tree():  # type: ignore[no-untyped-def]
    return sample_environment(RES)


def _slice_key(z: float, threshold: float | None = None, depth: int = 16) -> str:
    return map_key(slice_fields("sha", RES, z, threshold, depth))


def _band_key(lo: float, hi: float, depth: int = 16) -> str:
    return map_key(band_fields("sha", RES, lo, hi, None, depth))


def _same(a, b) -> bool:  # type: ignore[no-untyped-def]
    return bool(np.array_equal(a.data, b.data)) and a.origin == b.origin


def test_heights_in_one_layer_share_key_and_grid(tree):  # type: ignore[no-untyped-def]
    assert _slice_key(0.71) == _slice_key(0.79)
    assert _same(slice_map(tree, 0.71), slice_map(tree, 0.79))


def test_heights_on_a_face(tree):  # type: ignore[no-untyped-def]
    """0.7 is a face (7 voxels of 0.1 m): it belongs to the layer above it, despite 0.7/0.1."""
    assert _slice_key(0.7) == _slice_key(0.75)
    assert _slice_key(0.7) != _slice_key(0.69)
    assert _same(slice_map(tree, 0.7), slice_map(tree, 0.75))
    below_differs = [
        k
        for k in range(1, 25)
        if not _same(slice_map(tree, k * RES), slice_map(tree, k * RES - 0.05))
    ]
    assert below_differs, "some face separates layers that differ"
    assert _band_key(0.05, 0.7) == _band_key(0.01, 0.61)
    assert _band_key(0.05, 0.7) != _band_key(0.05, 0.71)
    assert _same(project_map(tree, 0.05, 0.7), project_map(tree, 0.01, 0.61))


def test_equal_keys_mean_equal_grids(tree):  # type: ignore[no-untyped-def]
    """Differential check on random heights, faces included: key equality implies grid equality,
    and grids that differ have different keys."""
    rng = np.random.default_rng(7)
    faces = np.arange(0, 30) * RES
    heights = np.concatenate([rng.uniform(-0.2, 3.1, 60), faces[:20]])
    grids: dict[str, np.ndarray] = {}
    for z in heights:
        key, grid = _slice_key(float(z)), slice_map(tree, float(z)).data
        if key in grids:
            assert np.array_equal(grids[key], grid), z
        grids[key] = grid
    bands: dict[str, np.ndarray] = {}
    for _ in range(60):
        lo, hi = sorted(
            rng.choice(np.concatenate([faces, rng.uniform(0, 3, 30)]), 2, replace=False)
        )
        key, grid = _band_key(float(lo), float(hi)), project_map(tree, float(lo), float(hi)).data
        if key in bands:
            assert np.array_equal(bands[key], grid), (lo, hi)
        bands[key] = grid
    assert len(set(grids)) > 10 and len(set(bands)) > 10


def test_coarser_depths_and_thresholds(tree):  # type: ignore[no-untyped-def]
    assert _slice_key(0.71, depth=15) != _slice_key(0.71)
    assert _same(slice_map(tree, 0.71, max_depth=14), slice_map(tree, 0.79, max_depth=14))
    assert threshold_key(None) == threshold_key(0.5)
    assert _slice_key(0.3, None) == _slice_key(0.3, 0.5)
    assert _slice_key(0.3, 0.5) != _slice_key(0.3, 0.6)
