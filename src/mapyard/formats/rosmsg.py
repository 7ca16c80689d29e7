"""Conversions between ROS message fields and mapyard's types: stamps, frames, quaternions.

Shared by the bag reader (``rosbag``) and writer (``writer``). Quaternions are ``(x, y, z, w)``
as in geometry_msgs/Quaternion; stamps are builtin_interfaces/Time (``sec``, ``nanosec``), which
rosbags also uses for ROS1's ``time``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mapyard.geometry.transforms import make_transform, matrix_to_rpy
from mapyard.scan.types import LaserScan, ScanGeometry, SensorMount

F64 = NDArray[np.float64]
NS = 1_000_000_000


def frame_name(name: str) -> str:
    """A tf frame name without the leading slash of old ``tf`` (``/base_link`` → ``base_link``)."""
    return name.lstrip("/")


def stamp_seconds(stamp: Any) -> float:
    """builtin_interfaces/Time (or ROS1 time) to float seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def split_stamp(seconds: float) -> tuple[int, int]:
    """Float seconds to ``(sec, nanosec)``, rounded to the nearest nanosecond.

    The fraction is taken before scaling (``seconds - floor(seconds)`` is exact), so a stamp read
    with :func:`stamp_seconds` comes back to the same float.
    """
    sec = math.floor(seconds)
    nsec = round((seconds - sec) * NS)
    if nsec == NS:
        sec, nsec = sec + 1, 0
    return sec, nsec


def stamp_ns(seconds: float) -> int:
    """Float seconds to integer nanoseconds (a bag's message time)."""
    sec, nsec = split_stamp(seconds)
    return sec * NS + nsec


def quaternion_matrix(x: float, y: float, z: float, w: float) -> F64:
    """(3, 3) rotation of a quaternion; normalised first (recorded ones drift from unit length)."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(n) and n > 0):
        raise ValueError(f"quaternion ({x}, {y}, {z}, {w}) has no direction")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_yaw(x: float, y: float, z: float, w: float) -> float:
    """Heading (rotation about z) of a quaternion, radians: the yaw of its x axis in the plane."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``yaw`` radians about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def transform_matrix(translation: Sequence[float], quaternion: Sequence[float]) -> F64:
    """(4, 4) ``T_parent_child`` from a translation (x, y, z) and a quaternion (x, y, z, w)."""
    return make_transform(quaternion_matrix(*quaternion), translation)


def planar_pose(translation: Any, rotation: Any) -> tuple[float, float, float]:
    """(x, y, yaw) of a 3D pose given as ROS fields."""
    yaw = quaternion_yaw(rotation.x, rotation.y, rotation.z, rotation.w)
    return float(translation.x), float(translation.y), yaw


def mount_from_matrix(t_base_laser: F64) -> tuple[SensorMount, float]:
    """SensorMount of a (4, 4) ``T_base_laser``, and its tilt (largest of |roll|, |pitch|, rad).

    A laser rolled by about pi (mounted upside down) gets ``upside_down=True`` and the tilt is
    measured from that flipped attitude.
    """
    roll, pitch, _ = matrix_to_rpy(t_base_laser[:3, :3])
    upside_down = abs(roll) > math.pi / 2
    # The laser's x axis projected on the base plane gives the planar heading for either attitude.
    yaw = math.atan2(t_base_laser[1, 0], t_base_laser[0, 0])
    tilt_roll = math.pi - abs(roll) if upside_down else abs(roll)
    pose = (float(t_base_laser[0, 3]), float(t_base_laser[1, 3]), yaw)
    mount = SensorMount(pose, float(t_base_laser[2, 3]), upside_down)
    return mount, max(tilt_roll, abs(pitch))


GeometryKey = tuple[float, float, int, float, float]


def laser_scan(
    msg: Any, stamp: float, cache: dict[GeometryKey, ScanGeometry]
) -> tuple[LaserScan, str]:
    """sensor_msgs/LaserScan to a LaserScan; a note if its new beam layout is inconsistent.

    The beam count is the number of ranges; angles follow ``angle_min`` and ``angle_increment``
    (``angle_max`` is only checked). ``cache`` shares one ScanGeometry between equal layouts.

    Raises:
        ParameterError: the layout is impossible (no beams, zero increment, bad range limits).
    """
    ranges = np.array(msg.ranges, dtype=np.float32)
    key = (
        float(msg.angle_min),
        float(msg.angle_increment),
        len(ranges),
        float(msg.range_min),
        float(msg.range_max),
    )
    note = ""
    geometry = cache.get(key)
    if geometry is None:
        geometry = cache[key] = ScanGeometry(*key)
        expected = key[0] + (key[2] - 1) * key[1]
        if abs(expected - float(msg.angle_max)) > abs(key[1]) / 2:
            note = (
                f"angle_max {msg.angle_max:.6f} disagrees with angle_min + (n - 1) increment = "
                f"{expected:.6f}: beam angles follow angle_min and increment"
            )
    return LaserScan(stamp, ranges, geometry, frame_name(msg.header.frame_id) or "laser"), note


def message_pose(msg: Any) -> tuple[float, float, float]:
    """(x, y, yaw) of an Odometry, PoseStamped or PoseWithCovarianceStamped."""
    pose = msg.pose
    pose = pose.pose if hasattr(pose, "pose") else pose
    return planar_pose(pose.position, pose.orientation)
