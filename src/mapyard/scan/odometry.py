"""Odometry: wheel ticks to a trajectory, and robot poses at the times of scans.

``odometry_from_ticks`` integrates a differential drive from cumulative wheel encoder counts.
``align`` looks up (interpolates) the pose of the base at every scan's stamp, optionally shifted by
a constant time offset between the laser's and the odometry's clocks, and counts and skips the scans
that fall outside the trajectory's time span; ``AlignedScans`` does the same for a stream of scans.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError
from mapyard.geometry import se2
from mapyard.scan.types import LaserScan, ScanBatch, Trajectory

F64 = NDArray[np.float64]


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(f"{name} must be finite and > 0, got {value!r}")


def _tick_increments(ticks: NDArray[np.float64], modulus: int | None) -> F64:
    d = np.diff(ticks)
    if modulus is not None:
        # A counter that wraps at `modulus`: the shortest signed step is the real one.
        d = (d + modulus / 2) % modulus - modulus / 2
    return np.asarray(d, dtype=np.float64)


def _tick_arrays(stamps: ArrayLike, left: ArrayLike, right: ArrayLike) -> tuple[F64, F64, F64]:
    t = np.asarray(stamps, dtype=np.float64)
    lt = np.asarray(left, dtype=np.float64)
    rt = np.asarray(right, dtype=np.float64)
    if t.ndim != 1 or lt.shape != t.shape or rt.shape != t.shape or len(t) == 0:
        raise ParameterError(
            "stamps, left_ticks and right_ticks must be equal-length non-empty 1-D arrays, got "
            f"{t.shape}, {lt.shape}, {rt.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(lt)) and np.all(np.isfinite(rt))):
        raise ParameterError("stamps and ticks must be finite")
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        i = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise ParameterError(f"stamps must increase: stamps[{i}] = {t[i]} <= stamps[{i - 1}]")
    return t, lt, rt


def odometry_from_ticks(
    stamps: ArrayLike,
    left_ticks: ArrayLike,
    right_ticks: ArrayLike,
    *,
    wheel_radius: float,
    half_axle: float,
    ticks_per_rev: float,
    start: tuple[float, float, float] = (0.0, 0.0, 0.0),
    counter_modulus: int | None = None,
    frame_id: str = "odom",
    child_frame_id: str = "base_link",
) -> Trajectory:
    """Integrate a differential drive's cumulative wheel encoder counts into SE(2) poses.

    Per step k the wheels turn by ``dphi = 2 pi dticks / ticks_per_rev`` and travel
    ``ds_l, ds_r = wheel_radius * dphi``; the base moves ``ds = (ds_r + ds_l) / 2`` along the
    heading at mid-step and turns ``dtheta = (ds_r - ds_l) / (2 half_axle)``: the second-order
    (midpoint) update of Siegwart, Nourbakhsh & Scaramuzza, *Introduction to Autonomous Mobile
    Robots*, Equation (5.7), with ``b = 2 half_axle``. Positive ticks drive a wheel forwards.

    Args:
        stamps: (M,) seconds, strictly increasing.
        left_ticks, right_ticks: (M,) cumulative encoder counts of the left and right wheel.
        wheel_radius: metres. half_axle: half the distance between the wheels' contact points, m.
        ticks_per_rev: encoder counts per wheel revolution.
        start: pose of the base at ``stamps[0]`` in ``frame_id`` (x, y metres, theta radians).
        counter_modulus: if the counters wrap (e.g. ``2**16``), their period; None if they don't.
        frame_id, child_frame_id: frames of the returned trajectory.

    Returns:
        Trajectory of ``child_frame_id`` in ``frame_id``, one pose per sample.

    Raises:
        ParameterError: lengths differ, values are not finite, stamps do not increase, or a
            geometric parameter is not positive.
    """
    t, left, right = _tick_arrays(stamps, left_ticks, right_ticks)
    for name, value in (("wheel_radius", wheel_radius), ("half_axle", half_axle)):
        _positive(name, value)
    _positive("ticks_per_rev", ticks_per_rev)
    if counter_modulus is not None and counter_modulus < 2:
        raise ParameterError(f"counter_modulus must be >= 2 or None, got {counter_modulus}")
    metres_per_tick = 2.0 * math.pi * wheel_radius / ticks_per_rev
    ds_l = _tick_increments(left, counter_modulus) * metres_per_tick
    ds_r = _tick_increments(right, counter_modulus) * metres_per_tick
    ds = 0.5 * (ds_r + ds_l)
    dtheta = (ds_r - ds_l) / (2.0 * half_axle)
    theta = np.concatenate([[0.0], np.cumsum(dtheta)])
    heading = theta[:-1] + 0.5 * dtheta
    local = np.zeros((len(t), 3))
    local[1:, 0] = np.cumsum(ds * np.cos(heading))
    local[1:, 1] = np.cumsum(ds * np.sin(heading))
    local[:, 2] = theta
    poses = se2.compose(np.asarray(start, dtype=np.float64), local)
    return Trajectory(t, poses, frame_id, child_frame_id)


def _stamps_of(scans: ScanBatch | Sequence[LaserScan] | ArrayLike) -> F64:
    if isinstance(scans, ScanBatch):
        return np.asarray(scans.stamps, dtype=np.float64)
    if isinstance(scans, Sequence) and scans and isinstance(scans[0], LaserScan):
        return np.array([s.stamp for s in scans], dtype=np.float64)  # type: ignore[union-attr]
    stamps = np.asarray(scans, dtype=np.float64)
    if stamps.ndim != 1:
        raise ParameterError(f"scan stamps must be 1-D, got shape {stamps.shape}")
    return stamps


@dataclass(frozen=True, slots=True)
class Alignment:
    """Poses of the base at the scans that fall inside a trajectory's time span.

    Attributes:
        indices: (K,) int64 positions of the kept scans in the input.
        stamps: (K,) float64 the kept scans' own stamps, seconds (without the offset).
        poses: (K, 3) float64 (x, y, theta) of the trajectory's child frame in its parent frame.
        skipped_before, skipped_after: scans whose shifted stamp lies before the first / after the
            last trajectory sample (or is not finite: counted as before).
        offset_s: the offset that was added to the scan stamps, seconds.
    """

    indices: NDArray[np.int64]
    stamps: F64
    poses: F64
    skipped_before: int
    skipped_after: int
    offset_s: float

    def __len__(self) -> int:
        return len(self.indices)

    @property
    def skipped(self) -> int:
        return self.skipped_before + self.skipped_after


def align(
    scans: ScanBatch | Sequence[LaserScan] | ArrayLike,
    trajectory: Trajectory,
    *,
    offset_s: float = 0.0,
) -> Alignment:
    """Interpolate the trajectory at every scan's stamp plus ``offset_s``.

    The pose of scan i is ``trajectory.interpolate(stamp_i + offset_s)`` (linear in x, y; shortest
    arc in theta). If the laser stamps its scans ``d`` seconds after the moment the odometry clock
    would (a driver delay, like the constant 72 ms measured for a Hokuyo on USB), use
    ``offset_s = -d``. Scans whose shifted stamp lies outside ``[first, last]`` sample are not
    extrapolated: they are counted and skipped.

    Args:
        scans: a ScanBatch, a sequence of LaserScan, or (M,) stamps in seconds.
        trajectory: poses of the base (e.g. ``base_link`` in ``odom``), at least one sample.
        offset_s: seconds added to the scan stamps before the lookup.

    Returns:
        The kept scans' indices, stamps and poses, and the skip counts.
    """
    if not math.isfinite(offset_s):
        raise ParameterError(f"offset_s must be finite, got {offset_s!r}")
    if len(trajectory) == 0:
        raise ParameterError("cannot align scans with an empty trajectory")
    stamps = _stamps_of(scans)
    query = stamps + offset_s
    first, last = trajectory.stamps[0], trajectory.stamps[-1]
    after = query > last
    before = ~after & ~(query >= first)  # also catches NaN
    keep = ~(before | after)
    indices = np.flatnonzero(keep).astype(np.int64)
    poses = trajectory.interpolate(query[keep]) if len(indices) else np.zeros((0, 3))
    return Alignment(
        indices, stamps[keep], poses, int(before.sum()), int(after.sum()), float(offset_s)
    )


class AlignedScans:
    """Stream of ``(scan, pose)`` for the scans inside a trajectory's span; counts the others.

    The streaming form of :func:`align`: scans are pulled one at a time, so a long log never has
    to fit in memory. After (or during) iteration ``skipped_before`` and ``skipped_after`` hold
    the counts of scans that were skipped.
    """

    def __init__(
        self, scans: Iterable[LaserScan], trajectory: Trajectory, *, offset_s: float = 0.0
    ) -> None:
        if not math.isfinite(offset_s):
            raise ParameterError(f"offset_s must be finite, got {offset_s!r}")
        if len(trajectory) == 0:
            raise ParameterError("cannot align scans with an empty trajectory")
        self._scans = scans
        self._trajectory = trajectory
        self.offset_s = float(offset_s)
        self.skipped_before = 0
        self.skipped_after = 0

    def __iter__(self) -> Iterator[tuple[LaserScan, F64]]:
        first, last = self._trajectory.stamps[0], self._trajectory.stamps[-1]
        for scan in self._scans:
            t = scan.stamp + self.offset_s
            if t > last:
                self.skipped_after += 1
            elif not t >= first:
                self.skipped_before += 1
            else:
                yield scan, self._trajectory.interpolate(t)[0]
