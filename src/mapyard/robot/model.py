"""The robot model: links with collision geometry, joints, and one joint state.

A :class:`RobotModel` is immutable; :meth:`RobotModel.with_joints` returns the same robot at another
joint state. All poses and bounds are in the root link's frame (REP 103 axes, metres, radians):

- :meth:`RobotModel.link_pose` is ``T_root_link``;
- :meth:`RobotModel.height_band` is the lowest and highest point of all collision geometry (exact,
  see :mod:`mapyard.robot.collision`);
- :attr:`RobotModel.footprint_polygon` and :attr:`RobotModel.footprint_radius` describe the
  projection of all collision geometry onto the root's xy plane (conservative by at most 0.12 % of
  circle radii);
- :attr:`RobotModel.floor_height` is the floor's z: the user's value, else 0 when the root is a
  footprint frame (REP 120 ``base_footprint``: its name contains "footprint"), else the lowest
  collision point.

Meshes whose files were not found are listed in :attr:`RobotModel.unresolved_meshes` and left out of
the bounds, which are then too small; callers should show that list next to the numbers.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Protocol, TypeVar

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from mapyard.errors import RobotModelError
from mapyard.geometry.transforms import F64
from mapyard.robot.collision import Collision, Mesh, shape_bounds, shape_outline
from mapyard.robot.kinematics import (
    Joint,
    forward_kinematics,
    resolve_joint_state,
    tree_root,
    unknown_link,
)

LASER_WORDS = ("laser", "scan", "lidar")
"""Substrings of link names (case-insensitive) that make a link a laser candidate."""

HORIZONTAL_TOLERANCE = np.deg2rad(1.0)
"""Largest tilt (rad) of a laser link's z axis from the root's z axis for a level scan plane."""


@dataclass(frozen=True, slots=True)
class Link:
    """One URDF link.

    Attributes:
        name: link name.
        collisions: collision elements, each placed in this link's frame.
        laser: declared a laser scanner (URDF ``type="laser"``, a Gazebo ``ray``/``gpu_ray`` sensor
            referencing it, or laser sensor data in SRDL), as opposed to merely named like one.
    """

    name: str
    collisions: tuple[Collision, ...] = ()
    laser: bool = False


class _Named(Protocol):
    @property
    def name(self) -> str: ...


_T = TypeVar("_T", bound=_Named)


def _by_name(kind: str, items: Iterable[_T], source: str) -> dict[str, _T]:
    table: dict[str, _T] = {}
    for item in items:
        if item.name in table:
            raise RobotModelError(f"{source}: two {kind}s are named {item.name!r}")
        table[item.name] = item
    return table


def _frozen_poses(poses: Mapping[str, F64]) -> Mapping[str, F64]:
    for pose in poses.values():
        pose.flags.writeable = False
    return MappingProxyType(dict(poses))


@dataclass(frozen=True, slots=True, eq=False)
class RobotModel:
    """A robot at one joint state.

    Attributes:
        name: robot name.
        links: links by name, in document order.
        joints: joints by name, in document order.
        joint_state: on input the requested positions (rad or m) of movable joints; after
            construction the resolved positions of all movable joints (defaults clamped to their
            limits, mimic joints following their leaders).
        floor: the floor's z in the root frame if the user gave it, else ``None``.
        source: where the description came from, for messages.
        root: the root link (computed).
    """

    name: str
    links: Mapping[str, Link]
    joints: Mapping[str, Joint]
    joint_state: Mapping[str, float] = field(default_factory=dict)
    floor: float | None = None
    source: str = "<string>"
    root: str = field(init=False)
    _poses: Mapping[str, F64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for kind, items in (("link", self.links), ("joint", self.joints)):
            for key, item in items.items():
                if key != item.name:
                    raise RobotModelError(f"{self.source}: {kind} {item.name!r} filed as {key!r}")
        if self.floor is not None and not np.isfinite(self.floor):
            raise RobotModelError(f"floor height must be finite, got {self.floor!r}")
        links, joints = MappingProxyType(dict(self.links)), MappingProxyType(dict(self.joints))
        root = tree_root(links, joints, self.source)
        try:
            state = resolve_joint_state(joints, self.joint_state)
        except RobotModelError as exc:
            raise RobotModelError(f"{self.source}: {exc}") from None
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "root", root)
        object.__setattr__(self, "joint_state", MappingProxyType(state))
        object.__setattr__(self, "_poses", _frozen_poses(forward_kinematics(root, joints, state)))

    def __reduce__(self) -> tuple[type[RobotModel], tuple[object, ...]]:
        # Mapping proxies do not pickle; rebuilding keeps models usable in process pools.
        args = (dict(self.links), dict(self.joints), dict(self.joint_state))
        return (RobotModel, (self.name, *args, self.floor, self.source))

    @classmethod
    def from_parts(
        cls,
        name: str,
        links: Iterable[Link],
        joints: Iterable[Joint],
        joint_state: Mapping[str, float] | None = None,
        *,
        floor: float | None = None,
        source: str = "<string>",
    ) -> RobotModel:
        """Build a model from link and joint lists, refusing duplicate names."""
        return cls(
            name,
            _by_name("link", links, source),
            _by_name("joint", joints, source),
            dict(joint_state or {}),
            floor,
            source,
        )

    def with_joints(self, positions: Mapping[str, float]) -> RobotModel:
        """The same robot with the given joint positions changed (others keep theirs)."""
        return RobotModel(
            self.name,
            self.links,
            self.joints,
            {**self.joint_state, **positions},
            self.floor,
            self.source,
        )

    def link_pose(self, link: str) -> F64:
        """(4, 4) float64 ``T_root_link`` at this joint state."""
        if link not in self._poses:
            raise RobotModelError(f"{self.source}: {unknown_link(link, self.links)}")
        return np.array(self._poses[link])

    @property
    def movable_joints(self) -> list[str]:
        """Names of the revolute, continuous and prismatic joints, in document order."""
        return [name for name, joint in self.joints.items() if joint.movable]

    def _placed(self) -> Iterator[tuple[str, Collision, F64]]:
        for link in self.links.values():
            for collision in link.collisions:
                yield link.name, collision, self._poses[link.name] @ collision.origin

    @property
    def unresolved_meshes(self) -> list[tuple[str, str]]:
        """``(link, filename)`` of every collision mesh whose file was not found."""
        return [
            (link, c.shape.filename)
            for link, c, _ in self._placed()
            if isinstance(c.shape, Mesh) and not c.shape.resolved
        ]

    def _no_geometry(self) -> RobotModelError:
        missing = (
            f" ({len(self.unresolved_meshes)} meshes unresolved)" if self.unresolved_meshes else ""
        )
        return RobotModelError(
            f"{self.source}: robot {self.name!r} has no collision geometry of known size{missing}"
        )

    def height_band(self) -> tuple[float, float]:
        """``(z_min, z_max)`` in metres of all collision geometry, in the root frame."""
        bounds = [shape_bounds(c.shape, t) for _, c, t in self._placed()]
        known = [b for b in bounds if b is not None]
        if not known:
            raise self._no_geometry()
        return float(min(b[0][2] for b in known)), float(max(b[1][2] for b in known))

    def _outline_xy(self) -> F64:
        parts = [shape_outline(c.shape, t) for _, c, t in self._placed()]
        known = [p[:, :2] for p in parts if p is not None]
        if not known:
            raise self._no_geometry()
        return np.vstack(known)

    @property
    def footprint_radius(self) -> float:
        """Largest horizontal distance (m) of collision geometry from the root's z axis."""
        return float(np.max(np.hypot(*self._outline_xy().T)))

    @property
    def footprint_polygon(self) -> F64:
        """(K, 2) float64 convex polygon (counter-clockwise, m) of the projection onto xy."""
        points = np.unique(self._outline_xy(), axis=0)
        if len(points) >= 3:
            try:
                return np.ascontiguousarray(points[ConvexHull(points).vertices])
            except QhullError:
                pass  # all points on one line: keep its two ends
        direction = points[-1] - points[0]
        order = np.argsort(points @ direction)
        return points[[order[0], order[-1]]] if len(points) > 1 else points

    @property
    def floor_rule(self) -> str:
        """Which rule gives :attr:`floor_height`: "given", "footprint frame" or "lowest point"."""
        if self.floor is not None:
            return "given"
        return "footprint frame" if "footprint" in self.root.lower() else "lowest point"

    @property
    def floor_height(self) -> float:
        """z (m) of the floor in the root frame (see the module docstring for the rule)."""
        rule = self.floor_rule
        if rule == "given":
            return float(self.floor)  # type: ignore[arg-type]  # "given" means not None
        return 0.0 if rule == "footprint frame" else self.height_band()[0]

    def laser_links(self) -> list[str]:
        """Laser candidates: declared lasers, then links named like lasers, in document order."""
        declared = [name for name, link in self.links.items() if link.laser]
        named = [
            name
            for name in self.links
            if name not in declared and any(word in name.lower() for word in LASER_WORDS)
        ]
        return declared + named

    def is_horizontal(self, link: str, tolerance: float = HORIZONTAL_TOLERANCE) -> bool:
        """Whether ``link``'s xy plane (a laser's scan plane) is level within ``tolerance`` rad."""
        return bool(abs(self.link_pose(link)[2, 2]) >= np.cos(tolerance))

    def base_laser(self, name: str | None = None) -> str:
        """The base laser: ``name`` if given, else the lowest horizontal laser candidate.

        Declared lasers win over links that are only named like one (Amigo's ``lasertop`` cap sits
        at the height of its ``base_laser``); among equals the lowest wins, then document order.
        """
        if name is not None:
            self.link_pose(name)  # raises for unknown links
            return name
        candidates = self.laser_links()
        if not candidates:
            raise RobotModelError(
                f"{self.source}: no laser link found (none declared, none named with "
                f"{'/'.join(LASER_WORDS)}); give the laser link's name"
            )
        for group in ([c for c in candidates if self.links[c].laser], candidates):
            level = [c for c in group if self.is_horizontal(c)]
            if level:
                return min(level, key=lambda c: self._poses[c][2, 3])
        raise RobotModelError(
            f"{self.source}: no laser candidate is horizontal at this joint state "
            f"({', '.join(candidates)}); give the laser link's name"
        )

    def laser_height_above_floor(self, link: str | None = None) -> float:
        """Height (m) of ``link``'s origin (default: :meth:`base_laser`) above the floor."""
        laser = self.base_laser(link)
        return float(self._poses[laser][2, 3] - self.floor_height)
