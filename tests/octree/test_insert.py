"""Scan insertion: the DDA kernel against a slow transcription of OctoMap's C++, the builder against
a dictionary reference, hand-computed cases, properties, and OctoMap itself (pyoctomap, graph2tree).
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapyard.errors import ParameterError
from mapyard.formats.graph import read_scan_graph
from mapyard.octree import _insert_kernels as kernels
from mapyard.octree.insert import OcTreeBuilder, finest_voxels, insert_scans
from mapyard.octree.io import read_octree
from mapyard.octree.tree import OcTree, SensorModel
from tests.conftest import data_file, need

LOG_HIT = float(np.float32(math.log(0.7 / 0.3)))
LOG_MISS = float(np.float32(math.log(0.4 / 0.6)))
CLAMP_MIN = np.float32(math.log(0.1192 / 0.8808))
CLAMP_MAX = np.float32(math.log(0.971 / 0.029))
F32 = np.float32


# --- slow reference: OctoMap's computeRayKeys / computeUpdate, line by line -------------------
def _ref_key(c: np.float32, res: float) -> int | None:
    scaled = math.floor((1.0 / res) * float(c))
    return scaled + 32768 if -32768 <= scaled < 32768 else None


def _ref_ray(o: tuple, e: tuple, res: float) -> list[tuple[int, int, int]] | None:
    ko = [_ref_key(c, res) for c in o]
    ke = [_ref_key(c, res) for c in e]
    if None in ko or None in ke:
        return None
    if ko == ke:
        return []
    ray = [tuple(ko)]
    d = [F32(e[i] - o[i]) for i in range(3)]
    length = F32(math.sqrt(float(F32(F32(d[0] * d[0] + d[1] * d[1]) + d[2] * d[2]))))
    if length == 0:  # squares underflow: OctoMap loops (and crashes) unless only z differs
        return ray
    d = [F32(x / length) for x in d]
    step, t_max, t_delta, cur = [0] * 3, [0.0] * 3, [0.0] * 3, list(ko)
    for i in range(3):
        step[i] = 1 if d[i] > 0 else (-1 if d[i] < 0 else 0)
        if step[i]:
            border = (float(cur[i] - 32768) + 0.5) * res
            border += float(F32(step[i] * res * 0.5))
            t_max[i] = (border - float(o[i])) / float(d[i])
            t_delta[i] = res / abs(float(d[i]))
        else:
            t_max[i] = t_delta[i] = np.finfo(np.float64).max
    while True:
        if t_max[0] < t_max[1]:
            dim = 0 if t_max[0] < t_max[2] else 2
        else:
            dim = 1 if t_max[1] < t_max[2] else 2
        cur[dim] = (cur[dim] + step[dim]) & 0xFFFF
        t_max[dim] += t_delta[dim]
        if cur == ke or min(t_max) > float(length):
            return ray
        ray.append(tuple(cur))


def _ref_update(points: np.ndarray, origin: np.ndarray, res: float, max_range: float) -> tuple:
    """Free and occupied key sets of one scan (``computeUpdate`` without bounding box)."""
    o = tuple(F32(c) for c in origin)
    free, occ = set(), set()
    for p in points.astype(np.float32):
        v = [F32(p[i] - o[i]) for i in range(3)]
        norm = math.sqrt(float(F32(F32(v[0] * v[0] + v[1] * v[1]) + v[2] * v[2])))
        if max_range < 0 or norm <= max_range:
            end = tuple(p)
            key = [_ref_key(c, res) for c in end]
            if None not in key:
                occ.add(tuple(key))
        else:
            end = tuple(F32(o[i] + F32(v[i] / F32(norm)) * F32(max_range)) for i in range(3))
        free.update(_ref_ray(o, end, res) or [])
    return free - occ, occ


def _ref_insert(scans: list, res: float, max_range: float = -1.0) -> dict:
    values: dict[tuple[int, int, int], np.float32] = {}
    for points, origin in scans:
        free, occ = _ref_update(np.asarray(points), np.asarray(origin), res, max_range)
        for keys, delta in ((free, F32(LOG_MISS)), (occ, F32(LOG_HIT))):
            for k in keys:
                v = F32(values.get(k, F32(0.0)) + delta)
                values[k] = min(max(v, CLAMP_MIN), CLAMP_MAX)
    return values


def _pack(keys: list | np.ndarray) -> np.ndarray:
    k = np.asarray(list(keys), dtype=np.int64).reshape(-1, 3)
    return (k[:, 0] << 32) | (k[:, 1] << 16) | k[:, 2]


def _kernel_ray(o: np.ndarray, e: np.ndarray, res: float) -> np.ndarray | None:
    out = np.empty(1 << 18, np.int64)
    o32, e32 = o.astype(np.float32), e.astype(np.float32)
    n = kernels.ray_keys(*o32, *e32, res, out, 0)
    return None if n < 0 else out[:n]


def _random_rays(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray, float]]:
    rays = []
    for _ in range(n):
        res = float(rng.choice([0.01, 0.05, 0.1, 0.25, 1 / 3]))
        o = rng.normal(0, 2, 3)
        e = o + rng.normal(0, 3, 3)
        kind = rng.integers(4)
        if kind == 1:  # ends on voxel borders: the cases rounding decides
            o, e = np.round(o / res) * res, np.round(e / res) * res
        elif kind == 2:  # axis-parallel or planar rays
            axes = rng.choice(3, size=int(rng.integers(1, 3)), replace=False)
            e[axes] = o[axes]
        elif kind == 3:  # diagonals through voxel corners
            e = o + rng.integers(-9, 10) * res * np.array([1.0, 1.0, 1.0])
        rays.append((o, e, res))
    return rays


def test_kernel_ray_matches_reference_transcription() -> None:
    for o, e, res in _random_rays(np.random.default_rng(1), 1500):
        ref = _ref_ray(tuple(o.astype(np.float32)), tuple(e.astype(np.float32)), res)
        got = _kernel_ray(o, e, res)
        assert got is not None and ref is not None
        np.testing.assert_array_equal(got, _pack(ref))


def test_ray_along_x_hand_computed() -> None:
    # from the centre of voxel 0 to the centre of voxel 4 along x: voxels 0..3 are crossed
    got = _kernel_ray(np.array([0.05, 0.05, 0.05]), np.array([0.45, 0.05, 0.05]), 0.1)
    expected = [(32768 + i, 32768, 32768) for i in range(4)]
    np.testing.assert_array_equal(got, _pack(expected))


def test_ray_with_both_ends_in_one_voxel_is_empty_and_outside_is_rejected() -> None:
    assert len(_kernel_ray(np.array([0.01, 0.01, 0.01]), np.array([0.09, 0.02, 0.03]), 0.1)) == 0
    assert _kernel_ray(np.zeros(3), np.array([5000.0, 0, 0]), 0.1) is None


def test_ray_too_short_to_square_in_float32_marks_the_origin_voxel() -> None:
    # |e - o| ~ 1e-30 m: the float32 squares underflow to 0 and OctoMap divides by a zero length
    for end in ([0.0, 0.0, -1e-31], [1e-30, -1e-30, 2e-31]):
        got = _kernel_ray(np.zeros(3), np.array(end), 0.05)
        np.testing.assert_array_equal(got, _pack([(32768, 32768, 32768)]))
    tree = insert_scans([(np.array([[1e-30, -1e-30, 2e-31]]), np.zeros(3))], 0.05)
    assert tree.num_leaves == 2


@pytest.mark.parametrize("max_range", [-1.0, 0.0, 1.0, 2.5])
def test_scan_update_matches_reference(max_range: float) -> None:
    rng = np.random.default_rng(2)
    for _ in range(20):
        origin = rng.normal(0, 1, 3)
        points = origin + rng.normal(0, 2, (int(rng.integers(1, 60)), 3))
        res = float(rng.choice([0.05, 0.1, 0.3]))
        builder = OcTreeBuilder(res, max_range=max_range)
        builder.add_scan(points, origin)
        free, occ = _ref_update(points, origin, res, max_range)
        tree = builder.to_tree(prune_tree=False)
        keys = _pack(tree.keys.astype(np.int64))
        values = dict(zip(keys.tolist(), tree.log_odds.tolist(), strict=True))
        assert set(values) == set(_pack(free).tolist()) | set(_pack(occ).tolist())
        assert all(values[k] == LOG_HIT for k in _pack(occ).tolist())
        assert all(values[k] == LOG_MISS for k in _pack(free).tolist())


def test_many_scans_match_dictionary_reference_with_clamping() -> None:
    rng = np.random.default_rng(3)
    wall = np.stack([np.full(40, 2.0), rng.uniform(-1, 1, 40), rng.uniform(-1, 1, 40)], axis=1)
    scans = [(wall + rng.normal(0, 0.02, wall.shape), rng.normal(0, 0.05, 3)) for _ in range(25)]
    ref = _ref_insert(scans, 0.1)
    builder = OcTreeBuilder(0.1)
    for points, origin in scans:
        builder.add_scan(points, origin)
    unpruned = builder.to_tree(prune_tree=False)
    got = dict(zip(_pack(unpruned.keys).tolist(), unpruned.log_odds.tolist(), strict=True))
    assert got == {int(_pack([k])[0]): float(v) for k, v in ref.items()}
    assert float(CLAMP_MAX) in got.values() and float(CLAMP_MIN) in got.values()


def test_one_update_per_scan_and_occupied_wins() -> None:
    # five points in one voxel update it once; the second ray crosses the first ray's end voxel
    origin = np.array([0.05, 0.05, 0.05])
    points = np.array([[0.55, 0.05, 0.05]] * 5 + [[1.05, 0.05, 0.05]])
    tree = OcTreeBuilder(0.1)
    tree.add_scan(points, origin)
    leaves = tree.to_tree(prune_tree=False)
    values = dict(zip(leaves.keys[:, 0].tolist(), leaves.log_odds.tolist(), strict=True))
    assert values[32768 + 5] == LOG_HIT
    assert values[32768 + 10] == LOG_HIT
    assert [values[32768 + i] for i in (0, 1, 4, 6, 9)] == [LOG_MISS] * 5


def test_max_range_clears_without_hit() -> None:
    builder = OcTreeBuilder(0.1, max_range=0.5)
    builder.add_scan(np.array([[2.05, 0.05, 0.05]]), np.array([0.05, 0.05, 0.05]))
    leaves = builder.to_tree(prune_tree=False)
    assert np.all(leaves.log_odds == F32(LOG_MISS))
    assert sorted(leaves.keys[:, 0].tolist()) == [32768 + i for i in range(5)]


def test_out_of_range_rays_are_skipped_and_counted() -> None:
    builder = OcTreeBuilder(0.01)
    builder.add_scan(np.array([[400.0, 0, 0], [0.5, 0, 0]]), np.zeros(3))
    assert builder.num_skipped == 1
    assert builder.num_voxels == 51


def test_pruned_tree_expands_back_to_the_voxels() -> None:
    rng = np.random.default_rng(4)
    builder = OcTreeBuilder(0.2)
    builder.add_scan(rng.normal(0, 3, (300, 3)), np.zeros(3))
    full, pruned = builder.to_tree(prune_tree=False), builder.to_tree()
    assert pruned.num_leaves < full.num_leaves
    keys, values = finest_voxels(pruned)
    order = np.argsort(_pack(full.keys))
    np.testing.assert_array_equal(keys, _pack(full.keys)[order])
    np.testing.assert_array_equal(values, full.log_odds[order])


def test_builder_continues_an_existing_tree() -> None:
    rng = np.random.default_rng(5)
    scans = [(rng.normal(0, 2, (100, 3)), rng.normal(0, 0.3, 3)) for _ in range(3)]
    first = insert_scans(scans[:1], 0.1)
    builder = OcTreeBuilder(0.1, initial=first)
    for points, origin in scans[1:]:
        builder.add_scan(points, origin)
    expected = finest_voxels(insert_scans(scans, 0.1))
    got = finest_voxels(builder.to_tree())
    np.testing.assert_array_equal(got[0], expected[0])
    np.testing.assert_array_equal(got[1], expected[1])


def test_expansion_is_bounded_and_resolutions_must_match() -> None:
    coarse = OcTree(
        resolution=0.1,
        keys=(np.indices((2, 2, 2)).reshape(3, -1).T * 32768).astype(np.uint16),
        depths=np.ones(8, np.uint8),
        log_odds=np.zeros(8, np.float32),
    )
    with pytest.raises(ParameterError, match="max_voxels"):
        finest_voxels(coarse)
    with pytest.raises(ParameterError, match="resolution"):
        OcTreeBuilder(0.2, initial=insert_scans([(np.ones((1, 3)), np.zeros(3))], 0.1))


def test_small_ray_buffer_gives_the_same_tree() -> None:
    rng = np.random.default_rng(6)
    points = rng.normal(0, 4, (3000, 3))
    small = OcTreeBuilder(0.02, ray_buffer=1)
    small.add_scan(points, np.zeros(3))
    big = OcTreeBuilder(0.02)
    big.add_scan(points, np.zeros(3))
    assert small.num_voxels == big.num_voxels
    np.testing.assert_array_equal(small.to_tree().log_odds, big.to_tree().log_odds)


def test_progress_and_sensor_model() -> None:
    calls: list[tuple[int, int]] = []
    model = SensorModel(prob_hit=0.6, prob_miss=0.2)
    scans = [(np.array([[1.0, 0.0, 0.0]]), np.zeros(3))] * 2
    tree = insert_scans(scans, 0.1, sensor_model=model, progress=lambda i, n: calls.append((i, n)))
    assert calls == [(1, 2), (2, 2)]
    assert tree.sensor_model is model
    hit = np.float32(math.log(0.6 / 0.4))
    assert np.float32(hit + hit) in tree.log_odds


@pytest.mark.parametrize(
    ("points", "origin", "match"),
    [
        (np.zeros((3, 2)), np.zeros(3), "shape"),
        (np.array([[np.nan, 0, 0]]), np.zeros(3), "finite"),
        (np.zeros((1, 3)), np.array([0, np.inf, 0]), "origin"),
        (np.zeros((1, 3)), np.zeros(2), "origin"),
    ],
)
def test_bad_scans_are_rejected(points: np.ndarray, origin: np.ndarray, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        OcTreeBuilder(0.1).add_scan(points, origin)


@pytest.mark.parametrize(
    "kwargs", [{"resolution": 0.0}, {"resolution": math.nan}, {"max_range": math.nan}]
)
def test_bad_parameters_are_rejected(kwargs: dict) -> None:
    args = {"resolution": 0.1, **kwargs}
    with pytest.raises(ParameterError):
        OcTreeBuilder(args.pop("resolution"), **args)


def test_empty_scan_gives_empty_tree() -> None:
    assert insert_scans([(np.zeros((0, 3)), np.zeros(3))], 0.1).num_leaves == 0


# --- properties ---------------------------------------------------------------------------------
coords = st.floats(-5, 5, allow_nan=False, width=32)
clouds = st.lists(st.tuples(coords, coords, coords), min_size=1, max_size=30)


@settings(max_examples=60, deadline=None)
@given(points=clouds, origin=st.tuples(coords, coords, coords), res=st.sampled_from([0.05, 0.2]))
def test_every_end_point_voxel_is_occupied(points: list, origin: tuple, res: float) -> None:
    pts = np.array(points, dtype=np.float64)
    tree = insert_scans([(pts, np.array(origin))], res)
    keys, values = finest_voxels(tree)
    # OctoMap's coordToKey of the float32 point: floor(x * (1 / res)) + 32768
    scaled = pts.astype(np.float32).astype(np.float64) * (1.0 / res)
    end = _pack(np.floor(scaled).astype(np.int64) + 32768)
    at = np.searchsorted(keys, end)
    assert np.all(keys[at] == end)
    assert np.all(values[at] == F32(LOG_HIT))


@settings(max_examples=60, deadline=None)
@given(points=clouds, origin=st.tuples(coords, coords, coords), res=st.sampled_from([0.05, 0.2]))
def test_free_voxels_lie_on_rays(points: list, origin: tuple, res: float) -> None:
    pts, org = np.array(points, dtype=np.float64), np.array(origin, dtype=np.float64)
    keys, values = finest_voxels(insert_scans([(pts, org)], res))
    free = keys[values < 0]
    xyz = np.stack([free >> 32, (free >> 16) & 0xFFFF, free & 0xFFFF], axis=1)
    centres = (xyz - 32768 + 0.5) * res
    seg = pts - org
    sq = np.maximum((seg * seg).sum(-1), 1e-300)
    t = np.clip(((centres[:, None, :] - org) * seg).sum(-1) / sq, 0, 1)
    gap = np.linalg.norm(centres[:, None, :] - (org + t[..., None] * seg), axis=-1).min(axis=1)
    assert np.all(gap <= res * math.sqrt(3) / 2 * (1 + 1e-4))


# --- OctoMap itself -----------------------------------------------------------------------------
@pytest.mark.octomap
@pytest.mark.parametrize("seed", range(12))
def test_agrees_with_pyoctomap_insert_point_cloud(
    seed: int, tmp_path: Path, pyoctomap: Any
) -> None:
    rng = np.random.default_rng(seed)
    res = float(rng.choice([0.05, 0.1, 0.2, 0.37]))
    max_range = float(rng.choice([-1.0, 1.5, 3.0]))
    cpp = pyoctomap.OcTree(res)
    scans = []
    for _ in range(int(rng.integers(1, 4))):
        origin = rng.uniform(-1, 1, 3)
        points = origin + rng.normal(0, 2, (int(rng.integers(1, 300)), 3))
        cpp.insertPointCloud(points, origin, max_range)
        scans.append((points, origin))
    assert cpp.write(str(tmp_path / "cpp.ot"))
    ref_keys, ref_values = finest_voxels(read_octree(tmp_path / "cpp.ot"))
    keys, values = finest_voxels(insert_scans(scans, res, max_range=max_range))
    np.testing.assert_array_equal(keys, ref_keys)
    np.testing.assert_array_equal(values, ref_values)


@pytest.mark.realdata
@pytest.mark.parametrize(("res", "max_range"), [(0.1, -1.0), (0.05, 3.0)])
def test_agrees_with_graph2tree_on_the_real_scan(
    res: float, max_range: float, tmp_path: Path
) -> None:
    graph = data_file("octomap/spherical_scan.graph")
    exe = shutil.which("graph2tree")
    if exe is None:
        need("graph2tree is not installed (apt-get install octomap-tools)")
    out = tmp_path / "ref.bt"
    cmd = [exe, "-i", str(graph), "-o", str(out), "-res", str(res), "-m", str(max_range)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    ref_keys, ref_values = finest_voxels(read_octree(f"{out}.ot"))  # full log-odds, pruned
    scans = read_scan_graph(graph).scans()
    keys, values = finest_voxels(insert_scans(scans, res, max_range=max_range))
    union = np.union1d(keys, ref_keys)
    ours = np.zeros(len(union), np.int8)
    theirs = np.zeros(len(union), np.int8)
    # OctoMap's isNodeOccupied at the default threshold 0.5: log-odds >= 0
    ours[np.searchsorted(union, keys)] = np.where(values >= 0, 1, -1)
    theirs[np.searchsorted(union, ref_keys)] = np.where(ref_values >= 0, 1, -1)
    agreement = float(np.mean(ours == theirs))
    assert agreement == 1.0, f"{agreement:.6%} of {len(union)} voxels agree"
    np.testing.assert_array_equal(values, ref_values)
