"""Homogeneous transforms. ``T_a_b`` maps points given in frame ``b`` into frame ``a``."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]


def rpy_matrix(roll: float, pitch: float, yaw: float) -> F64:
    """Rotation of URDF/ROS fixed-axis roll-pitch-yaw: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.

    Returns:
        (3, 3) float64 rotation matrix.
    """
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_rpy(rotation: ArrayLike) -> tuple[float, float, float]:
    """Inverse of :func:`rpy_matrix` (pitch in [-pi/2, pi/2])."""
    r = np.asarray(rotation, dtype=np.float64)
    pitch = float(np.arctan2(-r[2, 0], np.hypot(r[0, 0], r[1, 0])))
    if np.isclose(abs(pitch), np.pi / 2, atol=1e-12):
        # Gimbal lock: only roll - yaw (or roll + yaw) is defined; put it all in roll.
        roll = float(np.arctan2(-r[1, 2], r[1, 1]))
        return roll, pitch, 0.0
    roll = float(np.arctan2(r[2, 1], r[2, 2]))
    yaw = float(np.arctan2(r[1, 0], r[0, 0]))
    return roll, pitch, yaw


def axis_angle_matrix(axis: ArrayLike, angle: float) -> F64:
    """Rotation by ``angle`` radians about the unit vector ``axis`` (Rodrigues' formula)."""
    a = np.asarray(axis, dtype=np.float64)
    norm = float(np.linalg.norm(a))
    if norm == 0.0:
        raise ValueError("axis must be non-zero")
    x, y, z = a / norm
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def make_transform(rotation: ArrayLike | None = None, translation: ArrayLike | None = None) -> F64:
    """4x4 homogeneous transform from a (3, 3) rotation and a (3,) translation in metres."""
    t = np.eye(4)
    if rotation is not None:
        t[:3, :3] = np.asarray(rotation, dtype=np.float64)
    if translation is not None:
        t[:3, 3] = np.asarray(translation, dtype=np.float64)
    return t


def invert_transform(transform: ArrayLike) -> F64:
    """Inverse of a rigid 4x4 transform, exact for orthonormal rotations."""
    t = np.asarray(transform, dtype=np.float64)
    r = t[:3, :3]
    out = np.eye(4)
    out[:3, :3] = r.T
    out[:3, 3] = -r.T @ t[:3, 3]
    return out


def transform_points(transform: ArrayLike, points: ArrayLike) -> F64:
    """Apply a 4x4 transform to (N, 3) points; returns (N, 3) float64."""
    t = np.asarray(transform, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return p @ t[:3, :3].T + t[:3, 3]
