"""Joints, the kinematic tree and forward kinematics.

A :class:`Joint` connects ``parent`` to ``child``: ``T_parent_child(q) = origin @ motion(q)``, where
``origin`` is the URDF ``<origin>`` (rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``) and ``motion`` is
a rotation by ``q`` radians about ``axis`` (revolute, continuous), a translation by ``q`` metres
along ``axis`` (prismatic) or the identity (fixed). Floating and planar joints stand for the robot's
own motion in the world; they are kept in the tree at their identity state and cannot be set.

The joint state ("dynamic robot state" in the RoboEarth paper) maps movable joint names to
positions. Joints left out sit at zero clamped into their limits; mimic joints follow
``multiplier * leader + offset``.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal, Protocol, get_args

import numpy as np

from mapyard.errors import RobotModelError
from mapyard.geometry.transforms import F64, axis_angle_matrix, make_transform
from mapyard.robot.collision import frozen_transform

JointType = Literal["fixed", "revolute", "continuous", "prismatic", "floating", "planar"]
JOINT_TYPES: tuple[str, ...] = get_args(JointType)
MOVABLE_TYPES = frozenset({"revolute", "continuous", "prismatic"})
_LIMIT_SLACK = 1e-9


@dataclass(frozen=True, slots=True)
class Mimic:
    """``position = multiplier * position(joint) + offset``."""

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.multiplier) and np.isfinite(self.offset)):
            raise RobotModelError(f"mimic of {self.joint!r}: multiplier and offset must be finite")


@dataclass(frozen=True, slots=True)
class Joint:
    """One URDF joint.

    Attributes:
        name, type, parent, child: as in URDF.
        origin: (4, 4) float64 ``T_parent_jointframe`` (read-only).
        axis: (3,) float64 unit axis in the joint frame, or ``None`` when the source does not say
        (KnowRob
            SRDL); such a joint can only sit at position zero.
        lower, upper: limits in rad or m; ``None`` when unbounded (continuous joints always are).
        mimic: set for joints that follow another joint.
    """

    name: str
    type: JointType
    parent: str
    child: str
    origin: F64 = field(default_factory=lambda: np.eye(4))
    axis: F64 | None = None
    lower: float | None = None
    upper: float | None = None
    mimic: Mimic | None = None

    def __post_init__(self) -> None:
        where = f"joint {self.name!r}"
        if self.type not in JOINT_TYPES:
            raise RobotModelError(f"{where}: unknown type {self.type!r} (use one of {JOINT_TYPES})")
        object.__setattr__(self, "origin", frozen_transform(self.origin, f"{where} origin"))
        if self.axis is not None:
            axis = np.array(self.axis, dtype=np.float64)
            norm = float(np.linalg.norm(axis)) if axis.shape == (3,) else 0.0
            if not np.isfinite(norm) or norm < 1e-12:
                raise RobotModelError(f"{where}: axis must be a finite non-zero 3-vector")
            axis = axis / norm
            axis.flags.writeable = False
            object.__setattr__(self, "axis", axis)
        self._check_limits(where)

    def _check_limits(self, where: str) -> None:
        for bound in (self.lower, self.upper):
            if bound is not None and not np.isfinite(bound):
                raise RobotModelError(f"{where}: limits must be finite, got {bound!r}")
        if self.lower is not None and self.upper is not None and self.lower > self.upper:
            raise RobotModelError(f"{where}: lower limit {self.lower} > upper limit {self.upper}")

    @property
    def movable(self) -> bool:
        """Revolute, continuous and prismatic joints have a position."""
        return self.type in MOVABLE_TYPES

    def motion(self, position: float) -> F64:
        """(4, 4) transform of the joint frame's motion at ``position`` (rad or m)."""
        if not self.movable or position == 0.0:
            return np.eye(4)
        if self.axis is None:
            raise RobotModelError(
                f"joint {self.name!r}: axis unknown, cannot move it to {position}"
            )
        if self.type == "prismatic":
            return make_transform(translation=self.axis * position)
        return make_transform(axis_angle_matrix(self.axis, position))

    def transform(self, position: float = 0.0) -> F64:
        """(4, 4) ``T_parent_child`` at ``position``."""
        return self.origin @ self.motion(position)

    def default_position(self) -> float:
        """Zero, clamped into the limits."""
        lo = -np.inf if self.lower is None else self.lower
        hi = np.inf if self.upper is None else self.upper
        return float(np.clip(0.0, lo, hi)) if self.type != "continuous" else 0.0


def _unknown(kind: str, name: str, known: Iterable[str]) -> RobotModelError:
    close = difflib.get_close_matches(name, list(known), n=3)
    hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
    return RobotModelError(f"unknown {kind} {name!r}{hint}")


def unknown_link(name: str, known: Iterable[str]) -> RobotModelError:
    """The error for a link name that the robot does not have."""
    return _unknown("link", name, known)


class Edge(Protocol):
    """What :func:`tree_root` needs of a joint."""

    @property
    def name(self) -> str: ...
    @property
    def parent(self) -> str: ...
    @property
    def child(self) -> str: ...


def tree_root(links: Iterable[str], joints: Mapping[str, Edge], source: str) -> str:
    """Check that ``joints`` form one tree over ``links`` and return its root link.

    Raises:
        RobotModelError: a joint names an unknown link, a link has two parent joints, there is
            no root or more than one, or some links hang in a cycle unreachable from the root.
    """
    names = list(links)
    if not names:
        raise RobotModelError(f"{source}: the robot has no links")
    known = set(names)
    parent_of: dict[str, str] = {}
    for joint in joints.values():
        for end in (joint.parent, joint.child):
            if end not in known:
                raise RobotModelError(f"{source}: joint {joint.name!r}: {unknown_link(end, names)}")
        if joint.child in parent_of:
            raise RobotModelError(
                f"{source}: link {joint.child!r} is the child of two joints, "
                f"{parent_of[joint.child]!r} and {joint.name!r}"
            )
        parent_of[joint.child] = joint.name
    roots = [n for n in names if n not in parent_of]
    if not roots:
        raise RobotModelError(f"{source}: the joints form a cycle (no link is without a parent)")
    if len(roots) > 1:
        raise RobotModelError(f"{source}: more than one root link: {', '.join(map(repr, roots))}")
    children: dict[str, list[str]] = {}
    for joint in joints.values():
        children.setdefault(joint.parent, []).append(joint.child)
    reached, stack = {roots[0]}, [roots[0]]
    while stack:
        for child in children.get(stack.pop(), []):
            reached.add(child)
            stack.append(child)
    if len(reached) != len(names):
        stuck = sorted(known - reached)
        raise RobotModelError(f"{source}: the joints form a cycle through links {stuck}")
    return roots[0]


def _check_request(joint: Joint, value: float) -> float:
    where = f"joint {joint.name!r}"
    if not joint.movable:
        raise RobotModelError(
            f"{where} is {joint.type}; only revolute, continuous and prismatic move"
        )
    v = float(value)
    if not np.isfinite(v):
        raise RobotModelError(f"{where}: position must be finite, got {value!r}")
    if joint.type != "continuous":
        lo = -np.inf if joint.lower is None else joint.lower
        hi = np.inf if joint.upper is None else joint.upper
        if not lo - _LIMIT_SLACK <= v <= hi + _LIMIT_SLACK:
            raise RobotModelError(f"{where}: position {v} is outside its limits [{lo}, {hi}]")
    return v


def _follow_mimics(joints: Mapping[str, Joint], state: dict[str, float]) -> None:
    """Set the positions of mimic joints in ``state`` from their leaders (in place)."""
    # A requested mimic position is accepted only when it agrees with its leader, so that a model's
    # full state can be passed back in (dataclasses.replace, with_joints).
    requested_mimic = {n: state.pop(n) for n in list(state) if joints[n].mimic is not None}
    pending = {j.name: j.mimic for j in joints.values() if j.movable and j.mimic is not None}
    for name, mimic in pending.items():
        leader = joints.get(mimic.joint)
        if leader is None or not leader.movable:
            raise RobotModelError(f"joint {name!r} mimics {mimic.joint!r}, not a movable joint")
    while pending:
        ready = [n for n, m in pending.items() if m.joint in state]
        if not ready:
            raise RobotModelError(f"mimic joints form a cycle: {sorted(pending)}")
        for name in ready:
            mimic = pending.pop(name)
            state[name] = mimic.multiplier * state[mimic.joint] + mimic.offset
    for name, value in requested_mimic.items():
        if abs(state[name] - value) > _LIMIT_SLACK:
            raise RobotModelError(
                f"joint {name!r} is a mimic joint: its position {value} disagrees with its leader; "
                "set the leader instead"
            )


def resolve_joint_state(
    joints: Mapping[str, Joint], requested: Mapping[str, float] | None = None
) -> dict[str, float]:
    """Positions of every movable joint: requested, defaulted, or following its mimic leader.

    Raises:
        RobotModelError: unknown or immovable joint, non-finite value, value outside the
            limits, mimic of an unknown or immovable joint, or a mimic cycle.
    """
    state: dict[str, float] = {}
    for name, value in (requested or {}).items():
        if name not in joints:
            raise _unknown("joint", name, joints)
        state[name] = _check_request(joints[name], value)
    for joint in joints.values():
        if joint.movable and joint.mimic is None and joint.name not in state:
            state[joint.name] = joint.default_position()
    _follow_mimics(joints, state)
    return state


def forward_kinematics(
    root: str, joints: Mapping[str, Joint], state: Mapping[str, float]
) -> dict[str, F64]:
    """``T_root_link`` (4, 4) of every link reachable from ``root`` at joint ``state``."""
    by_parent: dict[str, list[Joint]] = {}
    for joint in joints.values():
        by_parent.setdefault(joint.parent, []).append(joint)
    poses = {root: np.eye(4)}
    stack = [root]
    while stack:
        link = stack.pop()
        for joint in by_parent.get(link, []):
            poses[joint.child] = poses[link] @ joint.transform(state.get(joint.name, 0.0))
            stack.append(joint.child)
    return poses
