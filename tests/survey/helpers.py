"""Synthetic scans for the survey tests: an empty walled room and a numpy ray caster for boxes
and circles (independent of the simulator), with optional seeded Gaussian range noise."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mapyard.grid.occupancy import OccupancyGrid
from mapyard.scan.types import ScanBatch, ScanGeometry

F64 = NDArray[np.float64]
RES = 0.05
LMS = ScanGeometry(math.radians(-135.0), math.radians(0.25), 1081, 0.5, 20.0)
COARSE = ScanGeometry(math.radians(-90.0), math.radians(1.0), 181, 0.05, 10.0)


def room(width: float = 8.0, height: float = 6.0, wall: float = 0.1) -> OccupancyGrid:
    """Walls around ``[0, width] x [0, height]`` (map frame), 0.05 m cells, origin at -wall."""
    w, h, t = round((width + 2 * wall) / RES), round((height + 2 * wall) / RES), round(wall / RES)
    data = np.full((h, w), 100, np.int8)
    data[t : h - t, t : w - t] = 0
    return OccupancyGrid(data, RES, (-wall, -wall, 0.0))


def box_edges(center: tuple[float, float], size: tuple[float, float], yaw: float = 0.0) -> F64:
    """(4, 4) edges ``x0, y0, x1, y1`` of a box, counter-clockwise."""
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = size[0] / 2, size[1] / 2
    local = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
    pts = local @ np.array([[c, s], [-s, c]]) + np.asarray(center)
    return np.concatenate([pts, np.roll(pts, -1, axis=0)], axis=1)


def room_edges(width: float = 8.0, height: float = 6.0) -> F64:
    """The inner faces of the room's walls as edges."""
    return box_edges((width / 2, height / 2), (width, height))


NO_EDGES, NO_CIRCLES = np.zeros((0, 4)), np.zeros((0, 3))


def cast(
    pose: F64, geometry: ScanGeometry, edges: F64 = NO_EDGES, circles: F64 = NO_CIRCLES
) -> F64:
    """(N,) exact ranges from a laser at ``pose`` to the nearest edge or circle; inf if none."""
    a = pose[2] + geometry.angles
    d = np.stack([np.cos(a), np.sin(a)], axis=1)
    o = pose[:2]
    out = np.full(len(a), np.inf)
    for x0, y0, x1, y1 in edges:
        e = np.array([x1 - x0, y1 - y0])
        q = np.array([x0, y0]) - o
        den = d[:, 0] * e[1] - d[:, 1] * e[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (q[0] * e[1] - q[1] * e[0]) / den
            u = (q[0] * d[:, 1] - q[1] * d[:, 0]) / den
        ok = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
        out[ok] = np.minimum(out[ok], t[ok])
    for cx, cy, r in circles:
        f = np.array([cx, cy]) - o
        proj = d @ f
        disc = proj * proj - (f @ f - r * r)
        t = proj - np.sqrt(np.maximum(disc, 0.0))
        ok = (disc >= 0) & (t > 0)
        out[ok] = np.minimum(out[ok], t[ok])
    out[out >= geometry.range_max] = np.inf
    return out


def scans(
    poses: F64,
    stamps: F64,
    geometry: ScanGeometry,
    edges_at: object,
    circles_at: object = None,
    *,
    noise: float = 0.0,
    seed: int = 0,
) -> ScanBatch:
    """A batch of scans; ``edges_at(t)`` / ``circles_at(t)`` give what exists at time t."""
    rng = np.random.default_rng(seed)
    rows = []
    for pose, t in zip(poses, stamps, strict=True):
        edges = edges_at(t)  # type: ignore[operator]
        circles = np.zeros((0, 3)) if circles_at is None else circles_at(t)  # type: ignore[operator]
        r = cast(pose, geometry, edges, circles)
        r = r + noise * rng.standard_normal(len(r))
        r[r < geometry.range_min] = -np.inf
        rows.append(r)
    return ScanBatch(np.asarray(stamps, float), np.asarray(rows, np.float32), geometry)


def straight_drive(
    x0: float, x1: float, y: float, speed: float, rate: float = 50.0
) -> tuple[F64, F64]:
    """Poses (yaw 0) and stamps of a drive along y from x0 to x1."""
    n = round(abs(x1 - x0) / speed * rate) + 1
    x = np.linspace(x0, x1, n)
    poses = np.stack([x, np.full(n, y), np.zeros(n)], axis=1)
    return poses, np.arange(n) / rate
