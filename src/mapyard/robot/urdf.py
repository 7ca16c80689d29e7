"""URDF reader: ``<robot>`` XML to :class:`~mapyard.robot.model.RobotModel`.

Follows the URDF XML specification (wiki.ros.org/urdf/XML) and urdfdom's behaviour where the
specification is silent: ``<origin rpy>`` means ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, ``<axis>``
defaults to ``1 0 0``, revolute and prismatic joints need a ``<limit>`` (``lower``/``upper`` default
0), a ``<geometry>`` uses its first child shape, and only direct ``<link>``/``<joint>`` children of
``<robot>`` count (``<transmission>`` also has ``<joint>`` elements). Visual geometry is ignored.

A link is a declared laser when it has ``type="laser"`` or a ``<gazebo reference="link">`` holds a
``<sensor type="ray">`` (also ``gpu_ray``, ``lidar``, ``gpu_lidar``) or an old-style namespaced
``<sensor:ray>`` element.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from mapyard.errors import RobotModelError
from mapyard.geometry.transforms import F64, make_transform, rpy_matrix
from mapyard.robot._xml import DEFAULT_MAX_BYTES, local_name, namespace, parse_xml
from mapyard.robot.collision import Box, Collision, Cylinder, Mesh, Shape, Sphere
from mapyard.robot.kinematics import JOINT_TYPES, Joint, Mimic
from mapyard.robot.mesh import load_mesh_points
from mapyard.robot.model import Link, RobotModel

RAY_SENSOR_TYPES = frozenset({"ray", "gpu_ray", "lidar", "gpu_lidar"})


class _Context:
    """What element parsing needs besides the element: names for messages and mesh lookup."""

    def __init__(
        self,
        source: str,
        package_paths: Sequence[str | Path],
        base_dir: str | Path | None,
        max_bytes: int,
    ) -> None:
        self.source = source
        self.package_paths = package_paths
        self.base_dir = base_dir
        self.max_bytes = max_bytes

    def error(self, where: str, message: str) -> RobotModelError:
        return RobotModelError(f"{self.source}: {where}: {message}")


def _numbers(text: str, count: int, what: str, ctx: _Context, where: str) -> F64:
    try:
        values = np.array([float(v) for v in text.split()], dtype=np.float64)
    except ValueError:
        raise ctx.error(where, f"{what}={text!r} is not {count} numbers") from None
    if values.shape != (count,):
        raise ctx.error(where, f"{what}={text!r} needs {count} numbers, got {len(values)}")
    if not np.all(np.isfinite(values)):
        raise ctx.error(where, f"{what}={text!r} holds a non-finite number")
    return values


def _number(element: ET.Element, attr: str, ctx: _Context, where: str) -> float | None:
    text = element.get(attr)
    return None if text is None else float(_numbers(text, 1, attr, ctx, where)[0])


def _required(element: ET.Element, attr: str, ctx: _Context, where: str) -> str:
    value = element.get(attr)
    if value is None or not value.strip():
        raise ctx.error(where, f"<{element.tag}> needs a {attr!r} attribute")
    return value


def _origin(parent: ET.Element, ctx: _Context, where: str) -> F64:
    origin = parent.find("origin")
    if origin is None:
        return np.eye(4)
    xyz = _numbers(origin.get("xyz", "0 0 0"), 3, "origin xyz", ctx, where)
    rpy = _numbers(origin.get("rpy", "0 0 0"), 3, "origin rpy", ctx, where)
    return make_transform(rpy_matrix(*rpy), xyz)


def _shape(geometry: ET.Element, ctx: _Context, where: str) -> Shape:
    shapes = list(geometry)
    if not shapes:
        raise ctx.error(where, "<geometry> is empty")
    shape = shapes[0]
    kind = shape.tag
    if kind == "box":
        return Box(_numbers(_required(shape, "size", ctx, where), 3, "box size", ctx, where))
    if kind == "sphere":
        radius = _number(shape, "radius", ctx, where)
        if radius is None:
            raise ctx.error(where, "<sphere> needs a radius attribute")
        return Sphere(radius)
    if kind == "cylinder":
        radius = _number(shape, "radius", ctx, where)
        length = _number(shape, "length", ctx, where)
        if radius is None or length is None:
            raise ctx.error(where, "<cylinder> needs radius and length attributes")
        return Cylinder(radius, length)
    if kind == "mesh":
        filename = _required(shape, "filename", ctx, where)
        scale = _numbers(shape.get("scale", "1 1 1"), 3, "mesh scale", ctx, where)
        points = load_mesh_points(
            filename, scale, ctx.package_paths, ctx.base_dir, max_bytes=ctx.max_bytes
        )
        return Mesh(filename, scale, points)
    raise ctx.error(where, f"unknown geometry <{kind}> (use box, cylinder, sphere or mesh)")


def _collision(element: ET.Element, ctx: _Context, where: str) -> Collision:
    geometry = element.find("geometry")
    if geometry is None:
        raise ctx.error(where, "<collision> has no <geometry>")
    try:
        return Collision(_shape(geometry, ctx, where), _origin(element, ctx, where))
    except RobotModelError as exc:
        if str(exc).startswith(ctx.source):
            raise
        raise ctx.error(where, str(exc)) from None


def _link(element: ET.Element, lasers: set[str], ctx: _Context) -> Link:
    name = _required(element, "name", ctx, "<link>")
    collisions = tuple(
        _collision(c, ctx, f"link {name!r} <collision> {i}")
        for i, c in enumerate(element.findall("collision"))
    )
    return Link(name, collisions, laser=element.get("type") == "laser" or name in lasers)


def _limits(
    element: ET.Element, kind: str, ctx: _Context, where: str
) -> tuple[float | None, float | None]:
    if kind not in ("revolute", "prismatic"):
        return None, None
    limit = element.find("limit")
    if limit is None:
        raise ctx.error(where, f"a {kind} joint needs a <limit>")
    lower = _number(limit, "lower", ctx, where)
    upper = _number(limit, "upper", ctx, where)
    return (0.0 if lower is None else lower), (0.0 if upper is None else upper)


def _mimic(element: ET.Element, ctx: _Context, where: str) -> Mimic | None:
    mimic = element.find("mimic")
    if mimic is None:
        return None
    multiplier = _number(mimic, "multiplier", ctx, where)
    offset = _number(mimic, "offset", ctx, where)
    return Mimic(
        _required(mimic, "joint", ctx, where),
        1.0 if multiplier is None else multiplier,
        0.0 if offset is None else offset,
    )


def _end(element: ET.Element, tag: str, ctx: _Context, where: str) -> str:
    end = element.find(tag)
    if end is None:
        raise ctx.error(where, f"joint has no <{tag}>")
    return _required(end, "link", ctx, where)


def _joint(element: ET.Element, ctx: _Context) -> Joint:
    name = _required(element, "name", ctx, "<joint>")
    where = f"joint {name!r}"
    kind = _required(element, "type", ctx, where)
    if kind not in JOINT_TYPES:
        raise ctx.error(where, f"unknown joint type {kind!r} (use one of {', '.join(JOINT_TYPES)})")
    axis_element = element.find("axis")
    axis_text = axis_element.get("xyz", "1 0 0") if axis_element is not None else "1 0 0"
    axis = _numbers(axis_text, 3, "axis xyz", ctx, where)
    if kind in ("fixed", "floating") and not np.any(axis):
        axis = np.array([1.0, 0.0, 0.0])  # ignored by these joints; zero is harmless there
    lower, upper = _limits(element, kind, ctx, where)
    try:
        return Joint(
            name,
            kind,  # type: ignore[arg-type]  # checked against JOINT_TYPES above
            _end(element, "parent", ctx, where),
            _end(element, "child", ctx, where),
            _origin(element, ctx, where),
            axis,
            lower,
            upper,
            _mimic(element, ctx, where),
        )
    except RobotModelError as exc:  # Joint's own checks name the joint already
        if str(exc).startswith(ctx.source):
            raise
        raise RobotModelError(f"{ctx.source}: {exc}") from None


def _ray_sensor_links(robot: ET.Element) -> set[str]:
    found = set()
    for gazebo in robot.findall("gazebo"):
        reference = gazebo.get("reference")
        if not reference:
            continue
        for element in gazebo.iter():
            tag = local_name(element.tag)
            # <sensor type="ray"> (SDF style) or <sensor:ray> (old Gazebo XML schema namespace)
            typed = tag == "sensor" and element.get("type") in RAY_SENSOR_TYPES
            if typed or (namespace(element.tag) and tag in RAY_SENSOR_TYPES):
                found.add(reference)
    return found


def robot_from_urdf_tree(
    robot: ET.Element,
    source: str = "<string>",
    *,
    joints: Mapping[str, float] | None = None,
    package_paths: Sequence[str | Path] = (),
    base_dir: str | Path | None = None,
    floor: float | None = None,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> RobotModel:
    """Build a model from an already parsed ``<robot>`` element (see :func:`parse_urdf`)."""
    ctx = _Context(source, package_paths, base_dir, max_bytes)
    if robot.tag != "robot":
        raise ctx.error(f"<{robot.tag}>", "the root element of a URDF must be <robot>")
    lasers = _ray_sensor_links(robot)
    return RobotModel.from_parts(
        robot.get("name") or "robot",
        [_link(element, lasers, ctx) for element in robot.findall("link")],
        [_joint(element, ctx) for element in robot.findall("joint")],
        joints,
        floor=floor,
        source=source,
    )


def parse_urdf(
    text: str | bytes,
    source: str = "<string>",
    *,
    joints: Mapping[str, float] | None = None,
    package_paths: Sequence[str | Path] = (),
    base_dir: str | Path | None = None,
    floor: float | None = None,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> RobotModel:
    """Parse URDF text into a :class:`RobotModel`.

    Args:
        text: the URDF document.
        source: its name in error messages (a path or ``"<string>"``).
        joints: joint positions (rad or m) by joint name; the rest sit at zero clamped to limits.
        package_paths: directories searched for ``package://`` meshes (see :mod:`.mesh`).
        base_dir: directory of the URDF, for relative mesh paths.
        floor: the floor's z (m) in the root frame, when the default rule does not fit.
        max_bytes: size limit of the document and of each mesh file.

    Raises:
        RobotModelError: malformed or hostile XML, or an inconsistent robot; the message names
            ``source`` and the element.
    """
    robot = parse_xml(text, source, max_bytes=max_bytes)
    return robot_from_urdf_tree(
        robot,
        source,
        joints=joints,
        package_paths=package_paths,
        base_dir=base_dir,
        floor=floor,
        max_bytes=max_bytes,
    )
