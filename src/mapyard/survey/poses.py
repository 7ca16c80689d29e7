"""Where the survey's poses come from: one small interface, so a localizer can be plugged in later.

A :class:`PoseSource` turns a batch of scans into the pose of the robot's base in the map frame
at each scan (or says it has none there). The survey itself only ever sees laser poses in the map
frame; :func:`laser_poses` composes base poses with the laser's mount (REP 105 frames:
``T_map_laser = T_map_base ⊕ T_base_laser``).

Implementations here:

* :class:`TrajectoryPoses`: any stamped trajectory, e.g. the simulator's ground truth
  (``map -> base_link``) or a log's reference such as ``/pose_ground_truth``, optionally given in
  another frame placed in the map by ``T_map_frame`` (Jarvis's NAV350 reference needs one) and
  with a clock offset between the laser and the trajectory (``scan.odometry.align`` semantics:
  no extrapolation; scans outside the span have no pose).
* :func:`odometry_poses`: wheel odometry (``odom -> base_link``) placed in the map at a known
  start pose: dead reckoning, which drifts; the report names the source.

A localizer would implement ``poses_for`` using the scans themselves (and odometry), e.g. AMCL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError
from mapyard.geometry import se2
from mapyard.scan.types import ScanBatch, ScanGeometry, SensorMount, Trajectory

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PoseLookup:
    """Base poses for a batch of scans.

    Attributes:
        poses: (M, 3) float64 x, y, yaw of the base in the map frame (rows with ``valid`` False
            are undefined).
        valid: (M,) bool, True where the source has a pose for the scan.
    """

    poses: F64
    valid: NDArray[np.bool_]


@runtime_checkable
class PoseSource(Protocol):
    """Anything that gives the base's map-frame pose at each scan of a batch."""

    name: str

    def poses_for(self, batch: ScanBatch) -> PoseLookup:
        """Base poses at the scans of ``batch`` (in order; a localizer may use the ranges)."""
        ...


class TrajectoryPoses:
    """Poses interpolated from a trajectory (linear in x, y, shortest arc in yaw).

    Args:
        trajectory: stamped base poses in ``trajectory.frame_id``.
        T_map_frame: (3,) pose of the trajectory's frame in the map (identity by default).
        offset_s: seconds added to the scan stamps before the lookup (``-latency`` if the laser
            stamps its scans that much late).
        name: what the report calls this source.
    """

    def __init__(
        self,
        trajectory: Trajectory,
        *,
        T_map_frame: ArrayLike = (0.0, 0.0, 0.0),
        offset_s: float = 0.0,
        name: str | None = None,
    ) -> None:
        if not isinstance(trajectory, Trajectory) or len(trajectory) == 0:
            raise ParameterError("trajectory must be a non-empty Trajectory")
        transform = np.asarray(T_map_frame, dtype=np.float64)
        if transform.shape != (3,) or not np.all(np.isfinite(transform)):
            raise ParameterError(f"T_map_frame must be (3,) finite x, y, yaw, got {T_map_frame!r}")
        if not math.isfinite(offset_s):
            raise ParameterError(f"offset_s must be finite, got {offset_s!r}")
        self.trajectory, self.transform, self.offset_s = trajectory, transform, float(offset_s)
        self.name = name or f"trajectory {trajectory.frame_id} -> {trajectory.child_frame_id}"

    def poses_for(self, batch: ScanBatch) -> PoseLookup:
        """Poses at ``batch.stamps + offset_s``; scans outside the trajectory's span are invalid."""
        t = np.asarray(batch.stamps, dtype=np.float64) + self.offset_s
        stamps = self.trajectory.stamps
        valid = (t >= stamps[0]) & (t <= stamps[-1])
        poses = np.zeros((len(t), 3))
        if valid.any():
            poses[valid] = se2.compose(self.transform, self.trajectory.interpolate(t[valid]))
        return PoseLookup(poses, valid)


def odometry_poses(
    odometry: Trajectory, start: ArrayLike, *, offset_s: float = 0.0
) -> TrajectoryPoses:
    """Dead reckoning: odometry placed so that its first pose lands on ``start`` (map frame)."""
    first = odometry.poses[0] if len(odometry) else np.zeros(3)
    T_map_odom = se2.compose(np.asarray(start, dtype=np.float64), se2.inverse(first))
    return TrajectoryPoses(
        odometry, T_map_frame=T_map_odom, offset_s=offset_s, name="odometry (dead reckoning)"
    )


def laser_poses(base_poses: ArrayLike, mount: SensorMount) -> F64:
    """(M, 3) laser poses in the map frame from (M, 3) base poses and the laser's mount."""
    base = np.asarray(base_poses, dtype=np.float64).reshape(-1, 3)
    return np.asarray(se2.compose(base, np.asarray(mount.pose, dtype=np.float64)))


def mounted_geometry(geometry: ScanGeometry, mount: SensorMount) -> ScanGeometry:
    """The beam layout as seen in the mount's frame: an upside-down laser turns clockwise."""
    if not mount.upside_down:
        return geometry
    return ScanGeometry(
        angle_min=-geometry.angle_min,
        angle_increment=-geometry.angle_increment,
        num_beams=geometry.num_beams,
        range_min=geometry.range_min,
        range_max=geometry.range_max,
    )
