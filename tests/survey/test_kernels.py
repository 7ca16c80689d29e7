"""The change-grid kernel against a slow reference that tests every beam against every cell,
written from the definitions in ``survey._kernels`` (no angular culling, no cheap rejections)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapyard.scan.types import ScanGeometry
from mapyard.survey import _kernels as _k
from mapyard.survey.config import EvidenceConfig, ReferenceConfig
from mapyard.survey.evidence import ChangeGrid
from mapyard.survey.reference import Reference
from tests.survey.helpers import box_edges, cast, room, room_edges

F32 = np.float32


def ref_axial(ex: list[float], ey: list[float], j: int, spacing: float, baseline: float):
    k = max(3, math.ceil(baseline / spacing))
    if j - k < 0 or j + k >= len(ex):
        return 0.0, 0.0
    a, b, p = (ex[j - k], ey[j - k]), (ex[j + k], ey[j + k]), (ex[j], ey[j])
    limit = 6.0 * k * spacing
    for q in (a, b):
        d = math.hypot(q[0] - p[0], q[1] - p[1])
        if not d < limit:  # NaN too
            return 0.0, 0.0
    tx, ty = b[0] - a[0], b[1] - a[1]
    n = tx * tx + ty * ty
    return ((tx * tx - ty * ty) / n, 2 * tx * ty / n) if n > 0 else (0.0, 0.0)


def ref_saw_through(m, tangent, o, u, reach, cfg: EvidenceConfig) -> bool:
    radius, behind, sin_min, consistency, _, _ = cfg.miss_test
    dx, dy = m[0] - o[0], m[1] - o[1]
    if math.hypot(dx, dy) <= radius:
        return True
    if math.hypot(*tangent) >= consistency:
        phi = 0.5 * math.atan2(tangent[1], tangent[0])
        tx, ty = math.cos(phi), math.sin(phi)
        across = u[0] * ty - u[1] * tx
        if abs(across) < sin_min:
            return False
        along = (dx * ty - dy * tx) / across
        offset = (along * u[0] - dx) * tx + (along * u[1] - dy) * ty
        return along > 0 and abs(offset) < radius and (reach - along) * abs(across) >= behind
    along = dx * u[0] + dy * u[1]
    return along > 0 and abs(dx * u[1] - dy * u[0]) < radius and reach >= along + behind


def reference(ranges, geometry, poses, stamps, ref: Reference, cfg: EvidenceConfig):
    """dict cell -> state, after integrating the scans (the semantics of ChangeGrid)."""
    hit, miss, lo, hi, occ, forget = (F32(v) for v in cfg.log_odds)
    gap, ring, clear = cfg.dwell_gap, cfg.points_per_cell, geometry.range_max
    n = geometry.num_beams
    angles = geometry.angle_min + geometry.angle_increment * np.arange(n)
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    h, w = ref.shape
    cells: dict[int, dict] = {}
    for r, pose, t in zip(ranges, poses, stamps, strict=True):
        c, s = math.cos(pose[2]), math.sin(pose[2])
        ex, ey, reach = [math.nan] * n, [math.nan] * n, [-1.0] * n
        for j in range(n):
            rj = float(r[j])
            if geometry.range_min <= rj < geometry.range_max:
                ux = c * dirs[j, 0] - s * dirs[j, 1]
                uy = s * dirs[j, 0] + c * dirs[j, 1]
                ex[j], ey[j], reach[j] = pose[0] + rj * ux, pose[1] + rj * uy, rj
            elif rj >= geometry.range_max:
                reach[j] = clear
        moved: set[int] = set()
        for j in range(n):
            if math.isnan(ex[j]):
                continue
            col = math.floor((ex[j] - ref.origin[0]) / ref.resolution)
            row = math.floor((ey[j] - ref.origin[1]) / ref.resolution)
            if not (0 <= col < w and 0 <= row < h) or ref.excluded[row, col]:
                continue
            idx = row * w + col
            st = cells.setdefault(
                idx,
                {
                    "L": F32(0),
                    "first": t,
                    "last": t,
                    "run": math.nan,
                    "pts": [],
                    "count": 0,
                    "tan": [0.0, 0.0],
                },
            )
            if idx not in moved:
                moved.add(idx)
                old = st["L"]
                st["L"] = F32(min(old + hit, hi))
                if old < occ <= st["L"] or (st["L"] >= occ and t - st["last"] > gap):
                    st["run"] = t
            st["last"] = t
            st["pts"] = ([*st["pts"], (F32(ex[j]), F32(ey[j]))])[-ring:]
            st["count"] += 1
            a0, a1 = ref_axial(
                ex, ey, j, reach[j] * abs(geometry.angle_increment), cfg.tangent_baseline
            )
            if a0 or a1:
                st["tan"] = [
                    st["tan"][0] + cfg.tangent_rate * (a0 - st["tan"][0]),
                    st["tan"][1] + cfg.tangent_rate * (a1 - st["tan"][1]),
                ]
        for idx in list(cells):
            st = cells[idx]
            if idx in moved:
                continue
            m = np.mean(np.array(st["pts"], dtype=np.float64), axis=0)
            seen = math.hypot(m[0] - pose[0], m[1] - pose[1]) <= cfg.miss_radius  # laser on it
            for j in range(n):
                if seen or reach[j] < 0:
                    continue
                u = (c * dirs[j, 0] - s * dirs[j, 1], s * dirs[j, 0] + c * dirs[j, 1])
                seen = ref_saw_through(m, st["tan"], pose[:2], u, reach[j], cfg)
            if not seen:
                continue
            old = st["L"]
            st["L"] = F32(max(old + miss, lo))
            if old >= occ > st["L"]:
                st["run"] = math.nan
            if st["L"] < forget:
                del cells[idx]
    return cells


def _scene(seed: int):
    rng = np.random.default_rng(seed)
    geometry = ScanGeometry(-math.pi / 2, math.radians(1.0), 181, 0.05, 3.0)
    base = room(4.0, 4.0)
    boxes = [
        box_edges(
            tuple(rng.uniform(1.0, 3.0, 2)),
            tuple(rng.uniform(0.2, 0.5, 2)),
            float(rng.uniform(0, np.pi)),
        )
        for _ in range(2)
    ]
    rows, poses = [], []
    for s in range(30):
        pose = np.array([*rng.uniform(0.3, 3.7, 2), rng.uniform(-np.pi, np.pi)])
        person = np.array([[*rng.uniform(0.5, 3.5, 2), 0.25]])
        edges = np.concatenate([room_edges(4.0, 4.0), *boxes[: 1 + s % 2]])
        r = cast(pose, geometry, edges, person if s % 3 else np.zeros((0, 3)))
        rows.append(r + 0.01 * rng.standard_normal(len(r)))
        poses.append(pose)
    return base, geometry, np.asarray(rows, np.float32), np.asarray(poses), np.arange(30) * 0.4


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_matches_brute_force_reference(seed: int) -> None:
    base, geometry, ranges, poses, stamps = _scene(seed)
    cfg = EvidenceConfig(points_per_cell=4, dwell_gap=0.5)
    ref = Reference.from_config(ReferenceConfig(), base)
    grid = ChangeGrid(ref, cfg, initial_slots=2)  # forces the slot arrays to grow
    grid.integrate(ranges[:13], geometry, poses[:13], stamps[:13])
    grid.integrate(ranges[13:], geometry, poses[13:], stamps[13:])
    expected = reference(ranges, geometry, poses, stamps, ref, cfg)
    high = int(grid._state[_k.HIGH])
    used = np.flatnonzero(grid._cell_of[:high] >= 0)
    got = {int(grid._cell_of[s]): int(s) for s in used}
    assert len(expected) > 20  # the scene produces evidence and misses
    assert set(got) == set(expected)
    for idx, st in expected.items():
        s = got[idx]
        assert grid._log_odds[s] == st["L"]
        assert grid._times[s, _k.FIRST_HIT] == st["first"]
        assert grid._times[s, _k.LAST_HIT] == st["last"]
        np.testing.assert_equal(grid._times[s, _k.RUN_START], st["run"])
        assert grid._count[s] == st["count"]
        np.testing.assert_allclose(
            grid._mean[s], np.mean(np.array(st["pts"], float), axis=0), rtol=0, atol=1e-9
        )
        np.testing.assert_allclose(grid._tangent[s], st["tan"], rtol=0, atol=1e-12)
    assert grid.evidence_cells == len(expected)


def test_fast_atan2_is_within_its_stated_error() -> None:
    rng = np.random.default_rng(3)
    xy = np.concatenate(
        [rng.normal(size=(20000, 2)), [[1, 0], [0, 1], [-1, 0], [0, -1], [-1, -1e-9]]]
    )
    err = [abs(_k.fast_atan2(y, x) - math.atan2(y, x)) for x, y in xy]
    assert max(err) < 2e-5


@pytest.mark.parametrize(
    ("origin", "direction", "reach", "expected"),
    [
        ((0.0, 0.0), (0.0, 1.0), 3.0, True),  # crosses the element at 90 degrees, ends 2 m behind
        ((-math.tan(0.1), 0.0), (math.sin(0.1), math.cos(0.1)), 3.0, True),  # at 84 degrees
        ((0.0, 0.0), (math.sin(0.1), math.cos(0.1)), 3.0, False),  # crosses 10 cm beside it
        ((-2.0, 1.003), (1.0, 0.0), 4.0, False),  # runs along the face 3 mm from it: no miss
        ((-2.0, 0.0), (2.0 / math.sqrt(5), 1 / math.sqrt(5)), 4.0, True),  # crosses at 26.6 deg
        ((-1 / math.tan(0.1745), 0.0), (math.cos(0.1745), math.sin(0.1745)), 8.0, True),  # 10 deg
        ((-1 / math.tan(0.0524), 0.0), (math.cos(0.0524), math.sin(0.0524)), 30.0, False),  # 3 deg
        ((0.0, 0.0), (0.0, 1.0), 1.02, False),  # ends 2 cm behind: within noise of the surface
        ((0.0, 0.0), (0.0, 1.0), 0.9, False),  # ends in front: occluded, no information
    ],
)
def test_surface_element_test_by_hand(origin, direction, reach, expected) -> None:
    # evidence at (0, 1) on a face along x (axial vector of phi = 0 is (1, 0))
    params = np.zeros(13)
    params[_k.RADIUS], params[_k.BEHIND] = 0.02, 0.03
    params[_k.SIN_MIN], params[_k.CONSISTENCY] = math.sin(math.radians(5)), 0.5
    surface, tx, ty = _k.element(np.array([1.0, 0.0]), 0.5)
    assert surface and (tx, ty) == pytest.approx((1.0, 0.0))
    got = _k.saw_through(0.0, 1.0, surface, tx, ty, *origin, *direction, reach, params)
    assert got is expected


def test_point_test_by_hand() -> None:
    params = np.zeros(13)
    params[_k.RADIUS], params[_k.BEHIND] = 0.02, 0.03
    # no consistent direction: a point; a beam 1.5 cm beside it that goes on counts, 2.5 cm not
    for lateral, expected in ((0.015, True), (0.025, False)):
        u = np.array([lateral, 1.0]) / math.hypot(lateral, 1.0)
        assert (
            _k.saw_through(0.0, 1.0, False, 1.0, 0.0, 0.0, 0.0, u[0], u[1], 2.0, params) is expected
        )
