"""Occupancy grid mapping: the traversal kernel against exact references, hand-computed cases,
OctoMap's update rules (set semantics, end cell wins, clamping), growth, and OctoMap itself."""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from mapyard.errors import ParameterError
from mapyard.grid import _kernels as _k
from mapyard.grid.config import MappingConfig
from mapyard.grid.mapping import GridMapper
from mapyard.octree.tree import SensorModel, logodds
from mapyard.scan.types import (
    INVALID,
    MAX_RANGE,
    RETURN,
    TOO_CLOSE,
    ScanBatch,
    ScanGeometry,
    range_status,
)

F32 = np.float32
HIT, MISS = F32(logodds(0.7)), F32(logodds(0.4))
LO, HI = F32(logodds(0.1192)), F32(logodds(0.971))
ONE_BEAM = ScanGeometry(
    angle_min=0.0, angle_increment=0.01, num_beams=1, range_min=0.0, range_max=50.0
)


# --- slow references ----------------------------------------------------------------------------
def reference_ray_cells(x0: float, y0: float, x1: float, y1: float) -> list[tuple[int, int]]:
    """Cells of the ray in exact rational arithmetic: border crossings sorted by their parameter
    t in [0, 1], y before x at equal t; the end cell dropped."""
    p0, q0, p1, q1 = (Fraction(v) for v in (x0, y0, x1, y1))
    cx, cy, ex, ey = math.floor(p0), math.floor(q0), math.floor(p1), math.floor(q1)
    events: list[tuple[Fraction, int, int]] = []  # (t, axis: 0 = y first, 1 = x, step)
    for axis, c, e, start, delta in ((1, cx, ex, p0, p1 - p0), (0, cy, ey, q0, q1 - q0)):
        step = 1 if e > c else -1
        borders = range(c + 1, e + 1) if step > 0 else range(c, e, -1)
        events += [((b - start) / delta, axis, step) for b in borders]
    cells = [(cx, cy)]
    for _, axis, step in sorted(events):
        col, row = cells[-1]
        cells.append((col + step, row) if axis == 1 else (col, row + step))
    assert cells[-1] == (ex, ey)
    return cells[:-1]


def reference_integrate(
    scans: list[tuple[tuple[float, float], list[tuple[float, float]], list[bool]]],
) -> dict[tuple[int, int], np.float32]:
    """OctoMap's insertPointCloud in 2D, one dict entry per known cell (float32 arithmetic)."""
    cells: dict[tuple[int, int], np.float32] = {}
    for (ox, oy), ends, hits in scans:
        occupied = {
            (math.floor(x), math.floor(y)) for (x, y), h in zip(ends, hits, strict=True) if h
        }
        free: set[tuple[int, int]] = set()
        for x, y in ends:
            free.update(reference_ray_cells(ox, oy, x, y))
        for key in free - occupied:
            cells[key] = _clamped(cells.get(key, F32(0.0)) + MISS)
        for key in occupied:
            cells[key] = _clamped(cells.get(key, F32(0.0)) + HIT)
    return cells


def _clamped(value: np.float32) -> np.float32:
    return F32(min(max(F32(value), LO), HI))


def _kernel_cells(x0: float, y0: float, x1: float, y1: float) -> list[tuple[int, int]]:
    out = np.empty(
        (abs(math.floor(x1) - math.floor(x0)) + abs(math.floor(y1) - math.floor(y0)), 2), np.int64
    )
    n = _k.ray_cells(x0, y0, x1, y1, out)
    assert n == len(out)
    return [(int(c), int(r)) for c, r in out[:n]]


def _mapper_cells(mapper: GridMapper) -> dict[tuple[int, int], np.float32]:
    """Known cells of a mapper by global key."""
    k0 = (round(mapper.origin[0] / mapper.resolution), round(mapper.origin[1] / mapper.resolution))
    rows, cols = np.nonzero(mapper.known)
    return {
        (int(c) + k0[0], int(r) + k0[1]): mapper.log_odds[r, c]
        for r, c in zip(rows, cols, strict=True)
    }


# --- the traversal kernel -----------------------------------------------------------------------
lattice = st.integers(-40 * 16, 40 * 16).map(lambda k: k / 16)  # dyadic: the kernel is exact here
on_lines = st.integers(-40, 40).map(float)  # grid lines and corners
coord = st.one_of(lattice, on_lines)


@settings(max_examples=400, deadline=None)
@given(x0=coord, y0=coord, x1=coord, y1=coord)
def test_ray_cells_match_exact_reference(x0: float, y0: float, x1: float, y1: float) -> None:
    assert _kernel_cells(x0, y0, x1, y1) == reference_ray_cells(x0, y0, x1, y1)


@settings(max_examples=200, deadline=None)
@given(x=on_lines, y0=coord, y1=coord, horizontal=st.booleans())
def test_rays_along_grid_lines_match_reference(
    x: float, y0: float, y1: float, horizontal: bool
) -> None:
    ray = (y0, x, y1, x) if horizontal else (x, y0, x, y1)
    assert _kernel_cells(*ray) == reference_ray_cells(*ray)


@settings(max_examples=200, deadline=None)
@given(
    c0=st.integers(-20, 20),
    r0=st.integers(-20, 20),
    n=st.integers(1, 20),
    sx=st.sampled_from([-1, 1]),
    sy=st.sampled_from([-1, 1]),
)
def test_diagonals_through_corners_match_reference(
    c0: int, r0: int, n: int, sx: int, sy: int
) -> None:
    ray = (float(c0), float(r0), float(c0 + sx * n), float(r0 + sy * n))
    assert _kernel_cells(*ray) == reference_ray_cells(*ray)


finite = st.floats(-300.0, 300.0, allow_nan=False, allow_subnormal=False)


@settings(max_examples=300, deadline=None)
@given(x0=finite, y0=finite, x1=finite, y1=finite)
def test_ray_cells_form_a_4_connected_path_along_the_segment(
    x0: float, y0: float, x1: float, y1: float
) -> None:
    cells = _kernel_cells(x0, y0, x1, y1)
    start, end = (math.floor(x0), math.floor(y0)), (math.floor(x1), math.floor(y1))
    if start == end:
        assert cells == []
        return
    assert cells[0] == start
    path = [*cells, end]
    steps = np.abs(np.diff(np.array(path), axis=0)).sum(axis=1)
    assert np.all(steps == 1)
    assert len(set(path)) == len(path)
    # each cell's square, widened by rounding, meets the segment (Liang-Barsky clipping)
    c = np.array(cells, np.float64)
    eps = 1e-9 * (1.0 + max(abs(x0), abs(y0), abs(x1), abs(y1)))
    t0, t1 = np.zeros(len(c)), np.ones(len(c))
    for axis, (p, q) in enumerate(((x0, x1), (y0, y1))):
        lo, hi = c[:, axis] - eps, c[:, axis] + 1.0 + eps
        if p == q:
            assert np.all((lo <= p) & (p <= hi))
            continue
        ta, tb = (lo - p) / (q - p), (hi - p) / (q - p)
        t0, t1 = np.maximum(t0, np.minimum(ta, tb)), np.minimum(t1, np.maximum(ta, tb))
    assert np.all(t0 <= t1)


def test_ray_cells_hand_computed() -> None:
    assert _kernel_cells(0.5, 0.5, 3.5, 0.5) == [(0, 0), (1, 0), (2, 0)]
    assert _kernel_cells(0.5, 0.5, 0.5, 0.7) == []
    # through the corners (1, 1) and (2, 2): y steps first at each tie, as OctoMap's DDA in a plane
    assert _kernel_cells(0.0, 0.0, 2.5, 2.5) == [(0, 0), (0, 1), (1, 1), (1, 2)]
    # x border -1 and y border 0 both at t = 1/4: the corner (-1, 0) again steps y first
    assert _kernel_cells(-0.5, 0.25, -2.5, -0.75) == [(-1, 0), (-1, -1), (-2, -1)]
    out = np.empty((2, 2), np.int64)
    assert _k.ray_cells(0.5, 0.5, 3.5, 0.5, out) == -1  # too short a buffer


# --- the integration kernel against the slow reference --------------------------------------------
scan_strategy = st.tuples(
    st.tuples(lattice, lattice),
    st.lists(st.tuples(st.tuples(coord, coord), st.booleans()), min_size=1, max_size=12),
)


@settings(max_examples=150, deadline=None)
@given(scans=st.lists(scan_strategy, min_size=1, max_size=6))
def test_integrate_scans_matches_reference(scans: list) -> None:
    ref = reference_integrate(
        [(o, [e for e, _ in beams], [h for _, h in beams]) for o, beams in scans]
    )
    origins = np.array([o for o, _ in scans], np.float64)
    ends = np.array([e for _, beams in scans for e, _ in beams], np.float64)
    hits = np.array([h for _, beams in scans for _, h in beams], bool)
    bounds = np.cumsum([0] + [len(b) for _, b in scans]).astype(np.int64)
    keys = np.floor(np.concatenate([origins, ends])).astype(np.int64)
    k0 = keys.min(axis=0) - 1  # one spare cell around the keys
    width, height = keys.max(axis=0) - k0 + 2
    log_odds, marks = np.zeros((height, width), np.float32), np.zeros((height, width), np.uint8)
    model = np.array([HIT, MISS, LO, HI], np.float32)
    updates = _k.integrate_scans(
        log_odds,
        marks,
        _k.FIRST_MARK,
        int(k0[0]),
        int(k0[1]),
        origins,
        ends[:, 0].copy(),
        ends[:, 1].copy(),
        hits,
        bounds,
        model,
    )
    rows, cols = np.nonzero(marks)
    got = {
        (int(c) + k0[0], int(r) + k0[1]): log_odds[r, c] for r, c in zip(rows, cols, strict=True)
    }
    assert got == ref
    assert np.all(log_odds[marks == _k.UNKNOWN] == 0.0)
    assert updates >= len(ref)


# --- hand-computed mapping cases -----------------------------------------------------------------
def test_one_beam_hand_computed() -> None:
    mapper = GridMapper(0.5, growth_margin=0.0)
    mapper.integrate(np.array([1.6], np.float32), ONE_BEAM, (0.1, 0.1, 0.0))
    # from x = 0.1 to x = 1.7 at y = 0.1: cells 0, 1, 2 free, cell 3 (1.5 .. 2.0) occupied
    assert _mapper_cells(mapper) == {(0, 0): MISS, (1, 0): MISS, (2, 0): MISS, (3, 0): HIT}
    grid = mapper.to_occupancy_grid()
    np.testing.assert_array_equal(grid.data, [[0, 0, 0, 100]])
    assert grid.origin == (0.0, 0.0, 0.0)
    probs = mapper.to_occupancy_grid(trinary=False).data
    np.testing.assert_array_equal(probs, [[40, 40, 40, 70]])


def test_beam_pointing_down_left() -> None:
    geometry = ScanGeometry(
        angle_min=math.pi, angle_increment=0.1, num_beams=1, range_min=0.0, range_max=9.0
    )
    mapper = GridMapper(1.0, growth_margin=0.0)
    mapper.integrate(np.array([2.0], np.float32), geometry, (0.5, -0.5, 0.0))
    assert _mapper_cells(mapper) == {(0, -1): MISS, (-1, -1): MISS, (-2, -1): HIT}
    grid = mapper.to_occupancy_grid()
    assert grid.origin == (-2.0, -1.0, 0.0)
    np.testing.assert_array_equal(grid.data, [[100, 0, 0]])


def test_end_cell_wins_over_pass_through_in_one_scan() -> None:
    # two beams 1e-9 rad apart: the 4 m one passes the end cell of the 2 m one, in either order
    same_line = ScanGeometry(
        angle_min=0.0, angle_increment=1e-9, num_beams=2, range_min=0.0, range_max=9.0
    )
    for ranges in ([2.0, 4.0], [4.0, 2.0]):
        mapper = GridMapper(1.0)
        mapper.integrate(np.array(ranges, np.float32), same_line, (0.5, 0.5, 0.0))
        assert _mapper_cells(mapper) == {
            (0, 0): MISS,
            (1, 0): MISS,
            (2, 0): HIT,
            (3, 0): MISS,
            (4, 0): HIT,
        }
    # in the next scan the pass-through counts: the cell moves by one miss
    mapper.integrate(np.array([4.0, 4.0], np.float32), same_line, (0.5, 0.5, 0.0))
    assert _mapper_cells(mapper)[(2, 0)] == HIT + MISS


def test_each_cell_updated_once_per_scan() -> None:
    fan = ScanGeometry(
        angle_min=-0.01, angle_increment=0.0001, num_beams=201, range_min=0.0, range_max=20.0
    )
    mapper = GridMapper(0.1)
    mapper.integrate(np.full(201, 1.0, np.float32), fan, (0.05, 0.05, 0.0))
    cells = _mapper_cells(mapper)
    assert cells[(0, 0)] == MISS  # 201 beams start in this cell; it moves once
    assert set(cells.values()) <= {MISS, HIT}
    assert mapper.num_updates == len(cells)


def test_clamping_matches_float32_iteration() -> None:
    mapper = GridMapper(1.0)
    expected_hit, expected_miss = F32(0.0), F32(0.0)
    for _ in range(12):
        mapper.integrate(np.array([2.0], np.float32), ONE_BEAM, (0.5, 0.5, 0.0))
        expected_hit = _clamped(expected_hit + HIT)
        expected_miss = _clamped(expected_miss + MISS)
        cells = _mapper_cells(mapper)
        assert cells[(2, 0)] == expected_hit and cells[(0, 0)] == expected_miss
    assert expected_hit == HI and expected_miss == LO  # both bounds reached within 12 scans


@pytest.mark.parametrize("batched", [True, False])
def test_set_semantics_hold_across_mark_resets(batched: bool) -> None:
    # 400 scans (> 127, the uint8 marks' cycle) alternate a 2 m and a 4 m beam along +x: cell 2 is
    # the end of one and passed by the next, so a stale stamp would skip or double an update
    ranges = np.tile(np.array([[2.0], [4.0]], np.float32), (200, 1))
    poses = np.tile([0.5, 0.5, 0.0], (400, 1))
    mapper = GridMapper(1.0)
    if batched:
        mapper.integrate_ranges(ranges, ONE_BEAM, poses)
    else:
        for r, pose in zip(ranges, poses, strict=True):
            mapper.integrate(r, ONE_BEAM, pose)
    expected: dict[tuple[int, int], np.float32] = {}
    for r in ranges[:, 0]:
        end = int(r)
        for col in range(end):
            expected[(col, 0)] = _clamped(expected.get((col, 0), F32(0.0)) + MISS)
        expected[(end, 0)] = _clamped(expected.get((end, 0), F32(0.0)) + HIT)
    assert _mapper_cells(mapper) == expected
    assert mapper.num_updates == 200 * 3 + 200 * 5


def test_custom_sensor_model_threshold() -> None:
    model = SensorModel(prob_hit=0.6, prob_miss=0.45, occupancy_threshold=0.65)
    mapper = GridMapper(1.0, sensor_model=model)
    mapper.integrate(np.array([2.0], np.float32), ONE_BEAM, (0.5, 0.5, 0.0))
    np.testing.assert_array_equal(mapper.to_occupancy_grid().data, [[0, 0, 0]])  # 0.6 < 0.65
    mapper.integrate(np.array([2.0], np.float32), ONE_BEAM, (0.5, 0.5, 0.0))
    np.testing.assert_array_equal(mapper.to_occupancy_grid().data, [[0, 0, 100]])  # 0.69


# --- non-returns ---------------------------------------------------------------------------------
def _one_beam(value: float, **kwargs: Any) -> dict[tuple[int, int], np.float32]:
    geometry = ScanGeometry(
        angle_min=0.0, angle_increment=0.1, num_beams=1, range_min=0.5, range_max=4.0
    )
    mapper = GridMapper(1.0, **kwargs)
    mapper.integrate(np.array([value], np.float32), geometry, (0.5, 0.5, 0.0))
    return _mapper_cells(mapper)


def test_max_range_clears_up_to_clear_max_range_only() -> None:
    assert _one_beam(np.inf) == {}
    assert _one_beam(np.inf, clear_max_range=2.0) == {(0, 0): MISS, (1, 0): MISS}
    # capped at range_max = 4 m; a value >= range_max is max range too
    four = {(0, 0): MISS, (1, 0): MISS, (2, 0): MISS, (3, 0): MISS}
    assert _one_beam(np.inf, clear_max_range=10.0) == four
    assert _one_beam(7.0, clear_max_range=10.0) == four


def test_too_close_and_invalid_clear_only_when_configured() -> None:
    for value, flag in (
        (-np.inf, "clear_too_close"),
        (0.2, "clear_too_close"),
        (np.nan, "clear_invalid"),
    ):
        assert _one_beam(value, clear_max_range=2.0) == {}
        assert _one_beam(value, clear_max_range=2.0, **{flag: True}) == {(0, 0): MISS, (1, 0): MISS}


@pytest.mark.parametrize("flags", [(False, False), (True, False), (False, True), (True, True)])
def test_beam_classification_matches_range_status(flags: tuple[bool, bool]) -> None:
    geometry = ScanGeometry(
        angle_min=0.0, angle_increment=0.1, num_beams=12, range_min=0.5, range_max=4.0
    )
    values = [np.nan, -np.inf, np.inf, -1.0, 0.0, 0.4999, 0.5, 1.0, 3.9999, 4.0, 4.5, 1e30]
    ranges = np.array([values], np.float64)
    too_close, invalid = flags
    mapper = GridMapper(1.0, clear_max_range=3.0, clear_too_close=too_close, clear_invalid=invalid)
    lengths, hits, use = mapper._beam_lengths(ranges, geometry)
    status = range_status(ranges, geometry)
    cleared = (status == MAX_RANGE) | (too_close & (status == TOO_CLOSE))
    cleared |= invalid & (status == INVALID)
    np.testing.assert_array_equal(hits, status == RETURN)
    np.testing.assert_array_equal(use, hits | cleared)
    np.testing.assert_array_equal(lengths[use], np.where(hits, ranges, 3.0)[use])


# --- growth and output frames --------------------------------------------------------------------
def test_far_scan_grows_the_grid_and_keeps_old_content() -> None:
    rng = np.random.default_rng(3)
    fan = ScanGeometry(
        angle_min=-2.0, angle_increment=0.01, num_beams=400, range_min=0.1, range_max=10.0
    )
    mapper = GridMapper(0.05, growth_margin=1.0)
    mapper.integrate(rng.uniform(0.5, 5.0, 400).astype(np.float32), fan, (0.0, 0.0, 0.3))
    before, shape_before = _mapper_cells(mapper), mapper.log_odds.shape
    mapper.integrate(rng.uniform(0.5, 5.0, 400).astype(np.float32), fan, (-80.0, 55.0, 2.0))
    after = _mapper_cells(mapper)
    assert mapper.log_odds.shape[0] > shape_before[0] and mapper.log_odds.shape[1] > shape_before[1]
    assert all(after[key] == value for key, value in before.items())
    assert len(after) > len(before)


def test_growth_is_amortised() -> None:
    fan = ScanGeometry(
        angle_min=-1.0, angle_increment=0.02, num_beams=100, range_min=0.1, range_max=10.0
    )
    mapper = GridMapper(0.1, growth_margin=0.0)
    shapes = set()
    for i in range(200):  # drive 200 m east
        mapper.integrate(np.full(100, 3.0, np.float32), fan, (float(i), 0.0, 0.0))
        shapes.add(mapper.log_odds.shape)
    assert len(shapes) <= 15  # re-allocations grow geometrically, not once per scan


def test_occupancy_grid_frame_agrees_with_world_to_cell() -> None:
    rng = np.random.default_rng(7)
    fan = ScanGeometry(
        angle_min=-math.pi,
        angle_increment=2 * math.pi / 360,
        num_beams=360,
        range_min=0.1,
        range_max=30.0,
    )
    mapper = GridMapper(0.05)
    pose = np.array([-3.21, 4.56, 0.7])
    ranges = rng.uniform(1.0, 8.0, 360)
    mapper.integrate(ranges.astype(np.float32), fan, pose)
    grid = mapper.to_occupancy_grid()
    angles = fan.angles + pose[2]
    ends = pose[:2] + ranges.astype(np.float32)[:, None] * np.stack(
        [np.cos(angles), np.sin(angles)], 1
    )
    cols, rows = grid.world_to_cell(ends).T
    assert np.all(grid.data[rows, cols] == 100)
    col, row = grid.world_to_cell(pose[:2])[0]
    assert grid.data[row, col] == 0
    full = mapper.to_occupancy_grid(crop=False)
    cols, rows = full.world_to_cell(ends).T
    assert np.all(full.data[rows, cols] == 100)
    assert {k: v for k, v in full.counts().items() if k != "unknown"} == {
        k: v for k, v in grid.counts().items() if k != "unknown"
    }


def test_empty_mapper_gives_empty_grid() -> None:
    grid = GridMapper(0.1).to_occupancy_grid()
    assert grid.data.shape == (0, 0)


def test_batch_equals_scan_by_scan() -> None:
    rng = np.random.default_rng(11)
    fan = ScanGeometry(
        angle_min=-2.3, angle_increment=0.05, num_beams=93, range_min=0.2, range_max=6.0
    )
    ranges = rng.uniform(0.0, 7.0, (300, 93)).astype(np.float32)
    ranges[rng.random(ranges.shape) < 0.05] = np.nan
    poses = np.cumsum(rng.normal(0, 0.2, (300, 3)), axis=0)
    batch = ScanBatch(stamps=np.arange(300) * 0.02, ranges=ranges, geometry=fan)
    a, b = GridMapper(0.1, clear_max_range=3.0), GridMapper(0.1, clear_max_range=3.0)
    a.integrate_batch(batch, poses)
    for i in range(300):
        b.integrate(ranges[i], fan, poses[i])
    assert _mapper_cells(a) == _mapper_cells(b)
    assert a.num_scans == b.num_scans == 300 and a.num_updates == b.num_updates


# --- configuration and bad input -----------------------------------------------------------------
def test_from_config() -> None:
    config = MappingConfig(resolution=0.1, clear_max_range=3.0, prob_hit=0.65, clear_invalid=True)
    mapper = GridMapper.from_config(config)
    assert mapper.resolution == 0.1 and mapper.clear_max_range == 3.0 and mapper.clear_invalid
    assert mapper.sensor_model == SensorModel(prob_hit=0.65)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"resolution": 0.0},
        {"resolution": float("nan")},
        {"clear_max_range": -1.0},
        {"prob_hit": 0.4},
        {"clamp_min": 0.6},  # above the threshold
        {"max_cells": 0},
        {"unknown_field": 1},
    ],
)
def test_config_rejects(kwargs: dict[str, Any]) -> None:
    with pytest.raises(ValidationError):
        MappingConfig(**kwargs)


def test_bad_input_raises_parameter_error() -> None:
    mapper = GridMapper(0.1)
    with pytest.raises(ParameterError, match="laser_pose"):
        mapper.integrate(np.ones(1, np.float32), ONE_BEAM, (0.0, 0.0))
    with pytest.raises(ParameterError, match="finite"):
        mapper.integrate(np.ones(1, np.float32), ONE_BEAM, (0.0, np.nan, 0.0))
    with pytest.raises(ParameterError, match="ranges"):
        mapper.integrate(np.ones(3, np.float32), ONE_BEAM, (0.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="resolution"):
        GridMapper(-1.0)
    with pytest.raises(ParameterError, match="max_cells"):
        GridMapper(0.1, max_cells=1000).integrate(np.array([40.0], np.float32), ONE_BEAM, (0, 0, 0))


# --- OctoMap itself ------------------------------------------------------------------------------
def _octomap_cells(tree: Any, res: float) -> dict[tuple[int, int], np.float32]:
    cells = {}
    for leaf in tree.begin_leafs():
        x, y, z = leaf.getCoordinate()
        assert leaf.getDepth() == 16 and math.floor(z / res) == 0  # one voxel layer, never pruned
        cells[(math.floor(x / res), math.floor(y / res))] = F32(leaf.current_node.getLogOdds())
    return cells


def compare_with_octomap(pyoctomap: Any, seed: int, num_scans: int = 6) -> tuple[float, float, int]:
    """(share of cells with the same state, share with the same log-odds, cells in the union)."""
    rng = np.random.default_rng(seed)
    res = float(rng.choice([0.05, 0.1, 0.2]))
    geometry = ScanGeometry(
        angle_min=-3 * math.pi / 4,
        angle_increment=1.5 * math.pi / 360,
        num_beams=361,
        range_min=0.05,
        range_max=8.0,
    )
    mapper = GridMapper(res, clear_max_range=geometry.range_max)
    tree = pyoctomap.OcTree(res)
    pose = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-math.pi, math.pi)])
    for _ in range(num_scans):
        pose = pose + rng.normal(0.0, [0.3, 0.3, 0.2])
        ranges = rng.uniform(0.2, 9.0, geometry.num_beams).astype(np.float32)  # >= 8 m: max range
        mapper.integrate(ranges, geometry, pose)
        # OctoMap gets the returns, and points beyond maxrange for the max-range beams, which it
        # cuts to maxrange and only clears along (insertPointCloud's maxrange rule)
        traced = np.where(ranges < geometry.range_max, ranges, 2 * geometry.range_max)
        angles = geometry.angles + pose[2]
        points = np.stack(
            [
                pose[0] + traced * np.cos(angles),
                pose[1] + traced * np.sin(angles),
                np.full(len(angles), res / 2),
            ],
            axis=1,
        )
        tree.insertPointCloud(points, np.array([pose[0], pose[1], res / 2]), geometry.range_max)
    ours, theirs = _mapper_cells(mapper), _octomap_cells(tree, res)
    union = set(ours) | set(theirs)
    threshold = F32(0.0)

    def state(cells: dict[tuple[int, int], np.float32], key: tuple[int, int]) -> int:
        return -1 if key not in cells else int(cells[key] >= threshold)

    same_state = sum(state(ours, k) == state(theirs, k) for k in union)
    same_value = sum(ours.get(k) == theirs.get(k) for k in union)
    return same_state / len(union), same_value / len(union), len(union)


@pytest.mark.octomap
@pytest.mark.parametrize("seed", range(6))
def test_agrees_with_octomap_insert_point_cloud_in_a_plane(seed: int, pyoctomap: Any) -> None:
    same_state, same_value, n = compare_with_octomap(pyoctomap, seed)
    # OctoMap traces in float32 with running tMax sums; we trace the float64 end points exactly.
    # The two pick different cells only where a ray passes within rounding of a cell corner or
    # an end point lies within float32 rounding of a cell border.
    assert same_state >= 0.999, f"{same_state:.5%} of {n} cells agree in state"
    assert same_value >= 0.998, f"{same_value:.5%} of {n} cells agree in log-odds"
