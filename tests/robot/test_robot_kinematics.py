"""Forward kinematics: hand-computed poses, joint state rules, and a differential test vs scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapyard.errors import RobotModelError
from mapyard.geometry.transforms import matrix_to_rpy, rpy_matrix
from mapyard.robot import parse_urdf
from tests.robot.helpers import box, joint, link, random_robot_strategy, reference_poses, robot

HALF_PI = math.pi / 2

ARM = robot(
    link("base"),
    link("upper"),
    link("fore"),
    link("tool"),
    joint(
        "shoulder",
        "revolute",
        "base",
        "upper",
        xyz=(0, 0, 0.5),
        axis=(0, 0, 1),
        limits=(-math.pi, math.pi),
    ),
    joint(
        "elbow",
        "revolute",
        "upper",
        "fore",
        xyz=(1, 0, 0),
        axis=(0, 0, 1),
        limits=(-math.pi, math.pi),
    ),
    joint("tool_joint", "fixed", "fore", "tool", xyz=(0.5, 0, 0)),
    name="arm",
)


def test_two_joint_arm_poses_by_hand() -> None:
    model = parse_urdf(ARM, joints={"shoulder": HALF_PI, "elbow": -HALF_PI})
    # The shoulder turns the upper arm to +y; the elbow turns back: the forearm points along +x.
    np.testing.assert_allclose(model.link_pose("fore")[:3, 3], [0, 1, 0.5], atol=1e-12)
    np.testing.assert_allclose(model.link_pose("tool")[:3, 3], [0.5, 1, 0.5], atol=1e-12)
    np.testing.assert_allclose(model.link_pose("tool")[:3, :3], np.eye(3), atol=1e-12)

    straight = model.with_joints({"elbow": 0.0})
    np.testing.assert_allclose(straight.link_pose("tool")[:3, 3], [0, 1.5, 0.5], atol=1e-12)
    np.testing.assert_allclose(straight.link_pose("tool")[:3, 0], [0, 1, 0], atol=1e-12)
    assert model.joint_state["elbow"] == -HALF_PI  # with_joints left the original alone


def test_optical_frame_rpy_is_rz_ry_rx() -> None:
    urdf = robot(
        link("base"),
        link("optical"),
        joint("j", "fixed", "base", "optical", xyz=(1, 2, 3), rpy=(-HALF_PI, 0, -HALF_PI)),
    )
    r = parse_urdf(urdf).link_pose("optical")[:3, :3]
    # The camera convention: optical z looks forward (+x), x to the right (-y), y down (-z).
    np.testing.assert_allclose(r[:, 2], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(r[:, 0], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(r[:, 1], [0, 0, -1], atol=1e-12)


def _torso(lower: float) -> str:
    return robot(
        link("base_footprint"),
        link("base_link", box((0.6, 0.6, 0.2), xyz=(0, 0, 0.1))),
        link("torso", box((0.2, 0.2, 0.4), xyz=(0, 0, 0.2))),
        joint("base_joint", "fixed", "base_footprint", "base_link", xyz=(0, 0, 0.05)),
        joint(
            "torso_lift",
            "prismatic",
            "base_link",
            "torso",
            xyz=(0, 0, 0.8),
            axis=(0, 0, 1),
            limits=(lower, 0.3),
        ),
    )


def test_prismatic_torso_and_default_clamped_to_limits() -> None:
    raised = parse_urdf(_torso(0.0), joints={"torso_lift": 0.2})
    assert raised.link_pose("torso")[2, 3] == pytest.approx(0.05 + 0.8 + 0.2)
    assert raised.height_band() == pytest.approx((0.05, 0.05 + 0.8 + 0.2 + 0.4))
    clamped = parse_urdf(_torso(0.1))
    assert clamped.joint_state["torso_lift"] == 0.1
    assert clamped.link_pose("torso")[2, 3] == pytest.approx(0.95)


def test_mimic_joint_follows_its_leader() -> None:
    urdf = robot(
        link("palm"),
        link("a"),
        link("b"),
        joint("finger", "revolute", "palm", "a", axis=(0, 0, 1), limits=(-1, 1)),
        joint(
            "twin",
            "revolute",
            "palm",
            "b",
            axis=(0, 0, 1),
            limits=(-2, 2),
            mimic=("finger", -2.0, 0.1),
        ),
    )
    model = parse_urdf(urdf, joints={"finger": 0.3})
    assert model.joint_state["twin"] == pytest.approx(-0.5)
    rotation = model.link_pose("b")[:3, :3]
    assert math.atan2(rotation[1, 0], rotation[0, 0]) == pytest.approx(-0.5)
    assert model.with_joints({"twin": -0.5}).joint_state["twin"] == pytest.approx(-0.5)
    with pytest.raises(RobotModelError, match="mimic"):
        model.with_joints({"twin": 0.7})


def test_continuous_joint_has_no_limits() -> None:
    urdf = robot(link("a"), link("b"), joint("wheel", "continuous", "a", "b", axis=(0, 1, 0)))
    model = parse_urdf(urdf, joints={"wheel": 10.0})
    rotation = model.link_pose("b")[:3, :3]
    assert math.atan2(rotation[0, 2], rotation[0, 0]) == pytest.approx(
        math.remainder(10.0, 2 * math.pi)
    )


@pytest.mark.parametrize(
    ("state", "message"),
    [
        ({"shouldr": 0.1}, "unknown joint 'shouldr'; did you mean 'shoulder'"),
        ({"tool_joint": 0.1}, "fixed"),
        ({"shoulder": 4.0}, "outside its limits"),
        ({"elbow": float("nan")}, "finite"),
    ],
)
def test_bad_joint_states_are_refused(state: dict[str, float], message: str) -> None:
    with pytest.raises(RobotModelError, match=message):
        parse_urdf(ARM, joints=state)


def test_floating_joint_stays_at_identity_and_cannot_be_set() -> None:
    urdf = robot(
        link("world"), link("body"), joint("free", "floating", "world", "body", xyz=(1, 0, 0))
    )
    model = parse_urdf(urdf)
    np.testing.assert_allclose(model.link_pose("body")[:3, 3], [1, 0, 0])
    with pytest.raises(RobotModelError, match="floating"):
        model.with_joints({"free": 0.1})


def test_link_pose_of_unknown_link_suggests_names() -> None:
    with pytest.raises(RobotModelError, match="did you mean 'tool'"):
        parse_urdf(ARM).link_pose("toll")


angles = st.floats(-math.pi, math.pi, allow_nan=False)


@settings(database=None, max_examples=200)
@given(angles, st.floats(-HALF_PI, HALF_PI, allow_nan=False), angles)
def test_rpy_round_trip(roll: float, pitch: float, yaw: float) -> None:
    matrix = rpy_matrix(roll, pitch, yaw)
    np.testing.assert_allclose(rpy_matrix(*matrix_to_rpy(matrix)), matrix, atol=1e-9)


@settings(database=None, max_examples=60, deadline=None)
@given(random_robot_strategy())
def test_forward_kinematics_matches_scipy_reference(case: tuple) -> None:  # type: ignore[type-arg]
    text, joints, state = case
    model = parse_urdf(text, joints=state)
    expected = reference_poses("l0", joints, state)
    assert model.root == "l0"
    for name, pose in expected.items():
        np.testing.assert_allclose(model.link_pose(name), pose, atol=1e-9)


def test_models_pickle_for_process_pools() -> None:
    import pickle

    model = parse_urdf(ARM, joints={"shoulder": 0.4}, floor=0.1)
    again = pickle.loads(pickle.dumps(model))
    assert dict(again.joint_state) == dict(model.joint_state) and again.floor == 0.1
    np.testing.assert_array_equal(again.link_pose("tool"), model.link_pose("tool"))
