"""Laser scans, trajectories and sensor mounting: the hot data of the survey half.

Range conventions follow REP 117: a finite range in [range_min, range_max) is a return; ``+inf``
(or a value at or beyond ``range_max``) is *no return within range* (max range: the beam saw free
space up to its limit); ``-inf`` is *too close*; ``NaN`` is an invalid measurement. Readers map the
quirks of each log format onto these.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import ParameterError
from mapyard.geometry import se2

RETURN, MAX_RANGE, TOO_CLOSE, INVALID = 0, 1, 2, 3


def _finite(name: str, value: float) -> None:
    if not math.isfinite(value):
        raise ParameterError(f"{name} must be finite, got {value!r}")


@dataclass(frozen=True, slots=True)
class ScanGeometry:
    """Beam layout of a 2D laser (sensor_msgs/LaserScan without the ranges).

    Attributes:
        angle_min: angle of the first beam, radians, counter-clockwise from the laser's x axis.
        angle_increment: angle between beams, radians (> 0, or < 0 for reversed scanners).
        num_beams: beams per scan.
        range_min, range_max: valid range limits, metres.
    """

    angle_min: float
    angle_increment: float
    num_beams: int
    range_min: float
    range_max: float

    def __post_init__(self) -> None:
        for name in ("angle_min", "angle_increment", "range_min", "range_max"):
            _finite(name, getattr(self, name))
        if self.angle_increment == 0:
            raise ParameterError("angle_increment must be non-zero")
        if self.num_beams < 1:
            raise ParameterError(f"num_beams must be >= 1, got {self.num_beams}")
        if not 0 <= self.range_min < self.range_max:
            raise ParameterError(
                f"need 0 <= range_min < range_max, got {self.range_min}, {self.range_max} m"
            )

    @property
    def angles(self) -> NDArray[np.float64]:
        """(N,) beam angles in radians."""
        return np.asarray(
            self.angle_min + self.angle_increment * np.arange(self.num_beams), dtype=np.float64
        )


def range_status(ranges: NDArray[np.floating], geometry: ScanGeometry) -> NDArray[np.int8]:
    """Per beam: RETURN, MAX_RANGE, TOO_CLOSE or INVALID (REP 117), vectorised over any shape."""
    r = np.asarray(ranges)
    out = np.full(r.shape, INVALID, np.int8)
    out[(r >= geometry.range_min) & (r < geometry.range_max)] = RETURN
    out[r >= geometry.range_max] = MAX_RANGE  # includes +inf
    out[(r < geometry.range_min) | np.isneginf(r)] = TOO_CLOSE
    out[np.isnan(r)] = INVALID
    return out


@dataclass(frozen=True, slots=True)
class LaserScan:
    """One scan.

    Attributes:
        stamp: time of the first beam, seconds.
        ranges: (N,) float32 metres, REP 117 conventions.
        geometry: the beam layout.
        frame_id: the laser frame.
    """

    stamp: float
    ranges: NDArray[np.float32]
    geometry: ScanGeometry
    frame_id: str = "laser"

    def __post_init__(self) -> None:
        if self.ranges.shape != (self.geometry.num_beams,) or self.ranges.dtype != np.float32:
            raise ParameterError(
                f"ranges must be ({self.geometry.num_beams},) float32, got "
                f"{self.ranges.shape} {self.ranges.dtype}"
            )

    def status(self) -> NDArray[np.int8]:
        return range_status(self.ranges, self.geometry)

    def points(self) -> NDArray[np.float64]:
        """(K, 2) end points of the returns in the laser frame, metres."""
        ok = self.status() == RETURN
        a = self.geometry.angles[ok]
        r = self.ranges[ok].astype(np.float64)
        return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


@dataclass(frozen=True, slots=True)
class ScanBatch:
    """M scans of one geometry as one array, for vectorised work.

    Attributes:
        stamps: (M,) float64 seconds, non-decreasing.
        ranges: (M, N) float32 metres.
        geometry: the beam layout.
        frame_id: the laser frame.
    """

    stamps: NDArray[np.float64]
    ranges: NDArray[np.float32]
    geometry: ScanGeometry
    frame_id: str = "laser"

    def __post_init__(self) -> None:
        m = len(self.stamps)
        if self.ranges.shape != (m, self.geometry.num_beams) or self.ranges.dtype != np.float32:
            raise ParameterError(f"ranges must be ({m}, {self.geometry.num_beams}) float32")
        if m and not np.all(np.isfinite(self.stamps)):
            raise ParameterError("stamps must be finite")

    def __len__(self) -> int:
        return len(self.stamps)

    def scan(self, i: int) -> LaserScan:
        return LaserScan(float(self.stamps[i]), self.ranges[i], self.geometry, self.frame_id)


@dataclass(frozen=True, slots=True)
class Trajectory:
    """Stamped SE(2) poses of one frame in another (e.g. ``base_link`` in ``odom`` or ``map``).

    Attributes:
        stamps: (M,) float64 seconds, strictly increasing.
        poses: (M, 3) float64 (x, y, theta), metres and radians.
        frame_id: the parent frame; child_frame_id: the moving frame.
    """

    stamps: NDArray[np.float64]
    poses: NDArray[np.float64]
    frame_id: str = "odom"
    child_frame_id: str = "base_link"

    def __post_init__(self) -> None:
        m = len(self.stamps)
        if self.poses.shape != (m, 3):
            raise ParameterError(f"poses must be ({m}, 3), got {self.poses.shape}")
        if not (np.all(np.isfinite(self.stamps)) and np.all(np.isfinite(self.poses))):
            raise ParameterError("stamps and poses must be finite")
        if m > 1 and np.any(np.diff(self.stamps) <= 0):
            raise ParameterError("trajectory stamps must be strictly increasing")

    def __len__(self) -> int:
        return len(self.stamps)

    def interpolate(self, t: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Poses at times ``t`` (linear in x, y; shortest arc in theta), clamped to the ends."""
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if len(self) == 0:
            raise ParameterError("cannot interpolate an empty trajectory")
        idx = np.clip(np.searchsorted(self.stamps, tt, side="right") - 1, 0, len(self) - 1)
        nxt = np.minimum(idx + 1, len(self) - 1)
        span = self.stamps[nxt] - self.stamps[idx]
        w = np.where(span > 0, (tt - self.stamps[idx]) / np.where(span > 0, span, 1.0), 0.0)
        w = np.clip(w, 0.0, 1.0)
        a, b = self.poses[idx], self.poses[nxt]
        dtheta = se2.wrap_angle(b[:, 2] - a[:, 2])
        out = np.empty((len(tt), 3))
        out[:, :2] = a[:, :2] + w[:, None] * (b[:, :2] - a[:, :2])
        out[:, 2] = se2.wrap_angle(a[:, 2] + w * dtheta)
        return out


@dataclass(frozen=True, slots=True)
class SensorMount:
    """Pose of the laser on the robot base (``T_base_laser`` reduced to the plane) and its height.

    Attributes:
        pose: (3,) x, y, yaw of the laser in the base frame, metres and radians.
        height: laser height above the base frame origin, metres.
        upside_down: True if the laser is mounted upside down (beams run clockwise).
    """

    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    height: float = 0.0
    upside_down: bool = False

    def __post_init__(self) -> None:
        for v in (*self.pose, self.height):
            _finite("mount", v)
