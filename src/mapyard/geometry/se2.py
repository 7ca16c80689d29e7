"""SE(2) poses as (..., 3) float64 arrays ``(x, y, theta)``: metres and radians, REP 103.

Every function is vectorised over leading dimensions. ``compose(a, b)`` is ``a ⊕ b``: the pose ``b``
given in frame ``a``, expressed in ``a``'s parent frame (``T_w_b = T_w_a @ T_a_b``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]


def wrap_angle(theta: ArrayLike) -> F64:
    """Angles wrapped into [-pi, pi)."""
    t = np.asarray(theta, dtype=np.float64)
    return (t + np.pi) % (2.0 * np.pi) - np.pi


def compose(a: ArrayLike, b: ArrayLike) -> F64:
    """``a ⊕ b`` for (..., 3) poses (broadcasting)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack([x, y, wrap_angle(a[..., 2] + b[..., 2])], axis=-1)


def inverse(a: ArrayLike) -> F64:
    """``⊖ a``: the pose of the parent frame seen from ``a``."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = -c * a[..., 0] - s * a[..., 1]
    y = s * a[..., 0] - c * a[..., 1]
    return np.stack([x, y, wrap_angle(-a[..., 2])], axis=-1)


def between(a: ArrayLike, b: ArrayLike) -> F64:
    """``⊖ a ⊕ b``: the pose ``b`` seen from ``a`` (odometry increments)."""
    return compose(inverse(a), b)


def transform_points(pose: ArrayLike, points: ArrayLike) -> F64:
    """(N, 2) points given in frame ``pose`` to its parent frame; ``pose`` is (3,)."""
    p = np.asarray(pose, dtype=np.float64)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    c, s = np.cos(p[2]), np.sin(p[2])
    return np.stack([p[0] + c * pts[:, 0] - s * pts[:, 1], p[1] + s * pts[:, 0] + c * pts[:, 1]], 1)


def to_matrix(pose: ArrayLike) -> F64:
    """(3,) pose to a 3x3 homogeneous matrix."""
    x, y, t = np.asarray(pose, dtype=np.float64)
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def from_matrix(matrix: ArrayLike) -> F64:
    """3x3 homogeneous matrix (or the x/y/yaw part of a 4x4 one) to a (3,) pose."""
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape == (4, 4):
        return np.array([m[0, 3], m[1, 3], np.arctan2(m[1, 0], m[0, 0])])
    return np.array([m[0, 2], m[1, 2], np.arctan2(m[1, 0], m[0, 0])])
