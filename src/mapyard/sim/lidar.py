"""The simulated 2D laser: all beams of a scan cast at once, then range noise and REP 117 limits.

Each scan casts every beam against (1) the base map's occupied cells with a numba traversal
(``_kernels.cast_grid``: the first occupied cell along the ray, exact distance to its boundary) and
(2) the objects present at that instant analytically, as flat numpy arrays of (beam, edge) and
(beam, circle) pairs, culled to the beams within each edge's or circle's angular extent (back
faces and circles beyond range_max skipped); the range is the smaller of the two. The grid walk
stops at the analytic hit, so objects also save grid steps. True ranges at or beyond
``range_max`` become ``+inf`` (no return within range); measured ranges are
``true + N(0, noise_sigma²)``, then ``+inf`` at or beyond ``range_max`` and ``-inf`` below
``range_min`` (REP 117). All beams of a scan are taken from the pose at its acquisition time (no
motion distortion within the 20 ms of an LMS100 sweep).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.scan.types import LaserScan, ScanGeometry, SensorMount
from mapyard.sim import _kernels
from mapyard.sim.config import LidarConfig
from mapyard.sim.world import Shapes, World

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class BeamFan:
    """The beams of one scan in the map frame.

    Attributes:
        first: angle of beam 0 in the map frame, radians.
        increment: angle between beams, radians (> 0).
        dirs: (N, 2) float64 unit directions ``(cos, sin)``.
    """

    first: float
    increment: float
    dirs: F64

    @classmethod
    def of(cls, first: float, increment: float, num_beams: int) -> BeamFan:
        angles = first + increment * np.arange(num_beams)
        dirs = np.empty((num_beams, 2))
        np.cos(angles, out=dirs[:, 0])
        np.sin(angles, out=dirs[:, 1])
        return cls(first, increment, dirs)

    def rotated(self, angle: float) -> BeamFan:
        """The fan turned by ``angle`` radians (one 2 x 2 product instead of N cos and sin)."""
        c, s = math.cos(angle), math.sin(angle)
        dirs = self.dirs @ np.array([[c, s], [-s, c]])
        return BeamFan(self.first + angle, self.increment, dirs)

    def pairs(self, start: F64, span: F64) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(item, beam) index pairs of every beam whose angle lies in an item's angular interval
        ``[start, start + span]`` (radians, map frame, ``0 <= span < 2 pi``), ragged but flat."""
        n, inc = len(self.dirs), self.increment
        period = 2.0 * np.pi / inc
        u = np.mod(start - self.first, 2.0 * np.pi) / inc
        end = u + span / inc
        items, lo, hi = np.arange(len(u)), np.ceil(u), np.floor(end)
        wraps = np.flatnonzero(end >= period)
        if len(wraps):  # an interval across the seam at ``first`` + 2 pi: its part from 0 on
            items = np.concatenate([items, wraps])
            lo = np.concatenate([lo, np.ceil(u[wraps] - period)])
            hi = np.concatenate([hi, np.floor(end[wraps] - period)])
        lo = np.maximum(lo, 0.0).astype(np.intp)
        hi = np.minimum(hi, n - 1).astype(np.intp)
        length = np.maximum(hi - lo + 1, 0)
        item = np.repeat(items, length)
        offset = np.repeat(lo - (np.cumsum(length) - length), length)
        return item, offset + np.arange(len(item))


def cast_segments(origin: F64, beams: BeamFan, segments: F64) -> F64:
    """(N,) distance from ``origin`` along each beam to the nearest front-facing edge, or inf.

    Args:
        origin: (2,) ray origin, metres, map frame.
        beams: the scan's beams.
        segments: (E, 4) edges of counter-clockwise polygons; an edge is seen only from outside
            (back faces are culled, so a ray starting inside a polygon passes through it).

    With P, Q the edge ends relative to the origin, P x Q < 0 marks a front face, which the beams
    with angles from angle(Q) counter-clockwise to angle(P) meet, at t = (P x Q) / (d x (Q - P)).
    Only those (beam, edge) pairs are computed: a flat numpy array per scan, no Python loop.
    """
    out = np.full(len(beams.dirs), np.inf)
    p = segments[:, :2] - origin
    q = segments[:, 2:] - origin
    c = p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
    keep = c < 0.0
    if not keep.any():
        return out
    p, q, c = p[keep], q[keep], c[keep]
    angle_q = np.arctan2(q[:, 1], q[:, 0])
    span = np.mod(np.arctan2(p[:, 1], p[:, 0]) - angle_q, 2.0 * np.pi)
    edge, beam = beams.pairs(angle_q, span)
    e = q - p
    d = beams.dirs[beam]
    denom = d[:, 0] * e[edge, 1] - d[:, 1] * e[edge, 0]
    parallel = denom == 0.0  # a beam along the edge never crosses it
    t = np.full(len(denom), np.inf)
    t[~parallel] = c[edge][~parallel] / denom[~parallel]
    np.minimum.at(out, beam, t)
    return out


def cast_circles(origin: F64, beams: BeamFan, circles: F64, range_max: float = np.inf) -> F64:
    """(N,) distance along each beam to the nearest circle ``(cx, cy, r)`` seen from outside.

    A circle at distance D subtends the beams within asin(r / D) of its centre's bearing; each
    such beam meets it at t = p - sqrt(r² - D² + p²), p the projection of the centre on the beam.
    """
    out = np.full(len(beams.dirs), np.inf)
    f = circles[:, :2] - origin
    dist = np.hypot(f[:, 0], f[:, 1])
    r = circles[:, 2]
    keep = (dist > r) & (dist - r < range_max)
    if not keep.any():
        return out
    f, dist, r = f[keep], dist[keep], r[keep]
    half = np.arcsin(r / dist)
    circle, beam = beams.pairs(np.arctan2(f[:, 1], f[:, 0]) - half, 2.0 * half)
    d = beams.dirs[beam]
    proj = d[:, 0] * f[circle, 0] + d[:, 1] * f[circle, 1]
    h = np.maximum(r[circle] ** 2 - dist[circle] ** 2 + proj * proj, 0.0)  # >= 0 but rounding
    np.minimum.at(out, beam, proj - np.sqrt(h))
    return out


def cast_grid(
    clear: NDArray[np.float32], grid: OccupancyGrid, origin: F64, dirs: F64, limits: F64
) -> F64:
    """(N,) distance from ``origin`` to the first occupied cell along each beam, or inf.

    Args:
        clear: (H, W) float32 clearance map of ``grid`` (``mapyard.sim.world.clearance``).
        grid: the grid's resolution and origin (any yaw).
        origin: (2,) ray origin in the map frame, metres.
        dirs: (N, 2) unit beam directions ``(cos, sin)`` in the map frame.
        limits: (N,) metres; hits beyond a beam's limit are reported as inf.
    """
    if clear.shape != grid.data.shape or clear.dtype != np.float32:
        raise ParameterError(
            f"clear must be a {grid.data.shape} float32 clearance map, got {clear.shape} "
            f"{clear.dtype}"
        )
    gx, gy, gyaw = grid.origin
    c, s = math.cos(gyaw), math.sin(gyaw)
    rx, ry = float(origin[0]) - gx, float(origin[1]) - gy
    x, y = c * rx + s * ry, -s * rx + c * ry
    cos_a, sin_a = dirs[:, 0], dirs[:, 1]
    if gyaw != 0.0:
        cos_a, sin_a = c * cos_a + s * sin_a, -s * cos_a + c * sin_a
    out = np.empty(len(dirs))
    res = grid.resolution
    _kernels.cast_grid(
        clear,
        x / res,
        y / res,
        np.ascontiguousarray(cos_a),
        np.ascontiguousarray(sin_a),
        np.ascontiguousarray(limits, dtype=np.float64),
        res,
        out,
    )
    return out


@dataclass(frozen=True, slots=True)
class Lidar:
    """A 2D laser model.

    Attributes:
        geometry: beam layout and range limits.
        rate_hz: scans per second.
        noise_sigma: standard deviation of the Gaussian range noise, metres.
        latency: constant delay added to each scan's stamp, seconds.
        mount: the laser's pose on ``base_link`` and its height above the floor.
    """

    geometry: ScanGeometry
    rate_hz: float
    noise_sigma: float = 0.0
    latency: float = 0.0
    mount: SensorMount = field(default_factory=SensorMount)
    frame_id: str = "laser"
    _fan: BeamFan = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ParameterError(f"rate_hz must be > 0, got {self.rate_hz!r}")
        if not (np.isfinite(self.noise_sigma) and self.noise_sigma >= 0):
            raise ParameterError(f"noise_sigma must be >= 0 metres, got {self.noise_sigma!r}")
        if not (np.isfinite(self.latency) and self.latency >= 0):
            raise ParameterError(f"latency must be >= 0 seconds, got {self.latency!r}")
        if self.geometry.angle_increment <= 0:
            raise ParameterError(
                "the simulated laser needs angle_increment > 0 (counter-clockwise)"
            )
        g = self.geometry
        object.__setattr__(self, "_fan", BeamFan.of(g.angle_min, g.angle_increment, g.num_beams))

    @classmethod
    def from_config(cls, config: LidarConfig) -> Lidar:
        """The laser a scenario's ``lidar`` section describes."""
        geometry = ScanGeometry(
            angle_min=config.angle_min,
            angle_increment=config.angle_increment,
            num_beams=config.num_beams,
            range_min=config.range_min,
            range_max=config.range_max,
        )
        m = config.mount
        mount = SensorMount(pose=(m.x, m.y, m.yaw), height=m.height)
        return cls(geometry, config.rate_hz, config.noise_sigma, config.latency, mount)

    def laser_pose(self, base_pose: ArrayLike) -> F64:
        """(3,) pose of the laser in the map frame for a ``base_link`` pose."""
        x, y, theta = (float(v) for v in np.asarray(base_pose, dtype=np.float64).reshape(3))
        mx, my, myaw = self.mount.pose
        c, s = math.cos(theta), math.sin(theta)
        return np.array([x + c * mx - s * my, y + s * mx + c * my, theta + myaw])

    def true_ranges(self, world: World, shapes: Shapes, base_pose: F64) -> F64:
        """(N,) exact float64 ranges from the laser at ``base_pose``; inf at or beyond range_max."""
        pose = self.laser_pose(base_pose)
        g = self.geometry
        beams = self._fan.rotated(float(pose[2]))
        origin = pose[:2]
        r = np.minimum(
            cast_segments(origin, beams, shapes.segments),
            cast_circles(origin, beams, shapes.circles, g.range_max),
        )
        limits = np.minimum(r, g.range_max)
        r = np.minimum(r, cast_grid(world.clear, world.grid, origin, beams.dirs, limits))
        r[r >= self.geometry.range_max] = np.inf
        return r

    def measure(self, true_ranges: F64, rng: np.random.Generator) -> NDArray[np.float32]:
        """(N,) float32 measured ranges with noise and REP 117 states.

        One normal sample is drawn per beam whatever the scene, so the noise stream of a seed
        does not depend on what the beams hit.
        """
        noise = rng.standard_normal(len(true_ranges)) * self.noise_sigma
        r = true_ranges + noise
        r[~np.isfinite(true_ranges)] = np.inf
        r[r >= self.geometry.range_max] = np.inf
        r[r < self.geometry.range_min] = -np.inf
        return r.astype(np.float32)

    def scan(self, world: World, t: float, base_pose: F64, rng: np.random.Generator) -> LaserScan:
        """The scan acquired at time ``t`` (s) from ``base_pose``, stamped ``t + latency``."""
        shapes = world.shapes_at(t, scan_height=self.mount.height)
        ranges = self.measure(self.true_ranges(world, shapes, base_pose), rng)
        return LaserScan(t + self.latency, ranges, self.geometry, self.frame_id)
