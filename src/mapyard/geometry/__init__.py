"""Rigid transforms in SE(3) as 4x4 homogeneous matrices (REP 103 axes, radians, metres)."""

from mapyard.geometry.transforms import (
    axis_angle_matrix,
    invert_transform,
    make_transform,
    matrix_to_rpy,
    rpy_matrix,
    transform_points,
)

__all__ = [
    "axis_angle_matrix",
    "invert_transform",
    "make_transform",
    "matrix_to_rpy",
    "rpy_matrix",
    "transform_points",
]
