"""The grid ray caster: numba kernel vs a slow reference, and walls at known distances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapyard.grid.occupancy import OccupancyGrid
from mapyard.sim import _kernels
from mapyard.sim.config import MapConfig
from mapyard.sim.lidar import cast_grid
from mapyard.sim.scenario import room_grid
from mapyard.sim.world import clearance


def slow_cast(occ: np.ndarray, x: float, y: float, dx: float, dy: float, limit: float) -> float:
    """Nearest entry into any occupied unit cell (slab method per cell), cells; inf if none."""
    best = math.inf
    for row, col in zip(*np.nonzero(occ), strict=True):
        t_lo, t_hi = 0.0, math.inf
        for origin, d, lo in ((x, dx, col), (y, dy, row)):
            if d == 0.0:
                if not lo <= origin <= lo + 1:
                    t_lo, t_hi = 1.0, 0.0
                continue
            a, b = (lo - origin) / d, (lo + 1 - origin) / d
            t_lo, t_hi = max(t_lo, min(a, b)), min(t_hi, max(a, b))
        if t_lo <= t_hi:
            best = min(best, t_lo)
    return best if best <= limit else math.inf


def kernel(occ: np.ndarray, x: float, y: float, angles: np.ndarray, limits: np.ndarray):
    out = np.empty(len(angles))
    clear = clearance(occ.astype(bool))
    return _kernels.cast_grid(clear, x, y, np.cos(angles), np.sin(angles), limits, 1.0, out)


@pytest.mark.parametrize("seed", range(12))
def test_kernel_matches_slow_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    h, w = rng.integers(4, 40, size=2)
    density = [0.01, 0.05, 0.2, 0.5][seed % 4]
    occ = (rng.random((h, w)) < density).astype(np.uint8)
    # origins inside (free or occupied cells) and outside the grid
    x = float(rng.uniform(-5, w + 5)) if seed % 3 == 0 else float(rng.uniform(0, w))
    y = float(rng.uniform(-5, h + 5)) if seed % 3 == 0 else float(rng.uniform(0, h))
    angles = np.concatenate(
        [rng.uniform(-np.pi, np.pi, 60), [0.0, np.pi / 2, np.pi, -np.pi / 2, np.pi / 4]]
    )
    limits = np.where(rng.random(len(angles)) < 0.3, rng.uniform(0, 20, len(angles)), 1e3)
    got = kernel(occ, x, y, angles, limits)
    want = [
        slow_cast(occ, x, y, math.cos(a), math.sin(a), lim)
        for a, lim in zip(angles, limits, strict=True)
    ]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_kernel_jumps_through_open_space_exactly() -> None:
    """A large sparse grid: most of each ray is crossed by clearance jumps, the hit stays exact."""
    rng = np.random.default_rng(99)
    occ = np.zeros((120, 150), np.uint8)
    occ[rng.integers(0, 120, 25), rng.integers(0, 150, 25)] = 1
    angles = rng.uniform(-np.pi, np.pi, 80)
    got = kernel(occ, 75.3, 60.7, angles, np.full(80, 1e3))
    want = [slow_cast(occ, 75.3, 60.7, math.cos(a), math.sin(a), 1e3) for a in angles]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_clearance_is_a_safe_jump() -> None:
    """From anywhere in a free cell, no occupied cell lies nearer than its clearance."""
    rng = np.random.default_rng(3)
    occ = rng.random((15, 17)) < 0.08
    clear = clearance(occ)
    assert np.all(clear[occ] == -1.0)
    occupied = np.argwhere(occ)  # (row, col)
    for row, col in np.argwhere(~occ):
        for px, py in rng.uniform(0, 1, (8, 2)) + np.array([col, row]):
            # distance from the point to the nearest point of each occupied square
            gap_x = np.maximum(np.maximum(occupied[:, 1] - px, px - occupied[:, 1] - 1), 0)
            gap_y = np.maximum(np.maximum(occupied[:, 0] - py, py - occupied[:, 0] - 1), 0)
            assert np.hypot(gap_x, gap_y).min() >= clear[row, col] - 1e-6


def test_empty_grid_sees_nothing() -> None:
    occ = np.zeros((10, 10), np.uint8)
    got = kernel(occ, 5.0, 5.0, np.linspace(-3, 3, 7), np.full(7, 100.0))
    assert np.all(np.isinf(got))


def _room_distance(x: float, y: float, a: float, width: float, height: float) -> float:
    """Distance from (x, y) inside [0, width] x [0, height] to the wall in direction a."""
    c, s = math.cos(a), math.sin(a)
    ts = []
    if c > 1e-12:
        ts.append((width - x) / c)
    if c < -1e-12:
        ts.append(-x / c)
    if s > 1e-12:
        ts.append((height - y) / s)
    if s < -1e-12:
        ts.append(-y / s)
    return min(ts)


def test_square_room_walls_at_known_ranges() -> None:
    """8 x 6 m room at 0.05 m: each beam meets the inner wall face at its analytic distance."""
    grid = room_grid(MapConfig(kind="room", size=(8.0, 6.0), resolution=0.05, wall_thickness=0.1))
    clear = clearance(grid.data >= 65)
    origin = np.array([2.3, 1.7])
    angles = np.radians(np.arange(-180.0, 180.0, 0.25))
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    got = cast_grid(clear, grid, origin, dirs, np.full(len(angles), 50.0))
    want = [_room_distance(2.3, 1.7, a, 8.0, 6.0) for a in angles]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert got[angles.tolist().index(0.0)] == pytest.approx(8.0 - 2.3, abs=1e-12)
    assert got[angles.tolist().index(-180.0 * math.pi / 180.0)] == pytest.approx(2.3, abs=1e-12)


def test_rotated_grid_origin() -> None:
    """A grid whose origin is turned by 90 degrees: the same wall seen in the map frame."""
    data = np.zeros((10, 20), np.int8)
    data[:, 15] = 100  # column 15: x in [15, 16] in the grid frame
    grid = OccupancyGrid(data, 1.0, (0.0, 0.0, math.pi / 2))
    # grid x axis = map y axis: the wall is the band y in [15, 16] (map), x in [-10, 0]
    dirs = np.array([[0.0, 1.0], [1.0, 0.0]])
    got = cast_grid(clearance(data >= 65), grid, np.array([-5.0, 2.0]), dirs, np.full(2, 100.0))
    assert got[0] == pytest.approx(13.0, abs=1e-9)
    assert math.isinf(got[1])


def test_limit_hides_farther_hits() -> None:
    occ = np.zeros((5, 30), np.uint8)
    occ[:, 20] = 1
    got = kernel(occ, 0.5, 2.5, np.zeros(3), np.array([19.4, 19.5, 19.6]))
    assert math.isinf(got[0])
    assert got[1] == pytest.approx(19.5) and got[2] == pytest.approx(19.5)
