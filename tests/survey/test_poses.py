"""Pose sources and mounts, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapyard.errors import ParameterError
from mapyard.scan.types import ScanBatch, ScanGeometry, SensorMount, Trajectory
from mapyard.survey.poses import (
    PoseSource,
    TrajectoryPoses,
    laser_poses,
    mounted_geometry,
    odometry_poses,
)

GEOM = ScanGeometry(-1.0, 0.5, 5, 0.1, 10.0)


def _batch(stamps) -> ScanBatch:
    return ScanBatch(np.asarray(stamps, float), np.ones((len(stamps), 5), np.float32), GEOM)


def test_trajectory_poses_interpolate_transform_and_skip_outside() -> None:
    traj = Trajectory(np.array([0.0, 2.0]), np.array([[0, 0, 0], [2, 0, 0]], float), "odom")
    src = TrajectoryPoses(traj, T_map_frame=(1.0, 0.0, math.pi / 2), offset_s=0.5)
    assert isinstance(src, PoseSource)
    got = src.poses_for(_batch([0.5, 1.5, 3.0]))
    assert got.valid.tolist() == [True, True, False]  # 1.5 + 0.5 = 2.0: the last sample
    np.testing.assert_allclose(got.poses[0], (1.0, 1.0, math.pi / 2), atol=1e-12)
    np.testing.assert_allclose(got.poses[1], (1.0, 2.0, math.pi / 2), atol=1e-12)


def test_span_ends_are_inclusive() -> None:
    traj = Trajectory(np.array([0.0, 2.0]), np.array([[0, 0, 0], [2, 0, 0]], float))
    got = TrajectoryPoses(traj).poses_for(_batch([0.0, 2.0, 2.01]))
    assert got.valid.tolist() == [True, True, False]


def test_odometry_is_placed_at_the_start_pose() -> None:
    odom = Trajectory(np.array([0.0, 1.0]), np.array([[5, 5, math.pi], [4, 5, math.pi]], float))
    src = odometry_poses(odom, (1.0, 2.0, 0.0))
    got = src.poses_for(_batch([0.0, 1.0])).poses
    np.testing.assert_allclose(got, [[1, 2, 0], [2, 2, 0]], atol=1e-12)  # drove 1 m forward


def test_mount_and_upside_down_laser() -> None:
    base = np.array([[1.0, 1.0, math.pi / 2]])
    mount = SensorMount(pose=(0.2, 0.0, 0.0), height=0.3)
    np.testing.assert_allclose(laser_poses(base, mount), [[1.0, 1.2, math.pi / 2]], atol=1e-12)
    assert mounted_geometry(GEOM, mount) is GEOM
    flipped = mounted_geometry(GEOM, SensorMount(upside_down=True))
    np.testing.assert_allclose(flipped.angles, -GEOM.angles)


def test_bad_sources_raise() -> None:
    traj = Trajectory(np.zeros(0), np.zeros((0, 3)))
    with pytest.raises(ParameterError):
        TrajectoryPoses(traj)
    with pytest.raises(ParameterError, match="T_map_frame"):
        TrajectoryPoses(Trajectory(np.zeros(1), np.zeros((1, 3))), T_map_frame=(0, 0))
