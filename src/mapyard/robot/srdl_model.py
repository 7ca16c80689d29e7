"""A :class:`~mapyard.robot.model.RobotModel` from SRDL, so SRDL uploads get the same API as URDF.

mapyard's own SRDL (:mod:`mapyard.robot.srdl_write`) rebuilds the written model: URDF origins
(``myr:jointOrigin``), positions, axes, limits, mimics and collision geometry. Other SRDL, such as
KnowRob's, has only the ``knowrob:RotationMatrix3D`` of each joint: the model then takes each matrix
as the joint's origin at position zero, knows no axes (those joints cannot be moved) and no
collision geometry (height band and footprint raise). Laser links are recognised from
``myr:laserSensor`` or the Gazebo ray-sensor properties KnowRob copies onto links.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pyoxigraph

from mapyard.errors import RobotModelError
from mapyard.geometry.transforms import F64
from mapyard.robot._xml import DEFAULT_MAX_BYTES
from mapyard.robot.collision import Box, Collision, Cylinder, Mesh, Shape, Sphere
from mapyard.robot.kinematics import Joint, JointType, Mimic
from mapyard.robot.mesh import load_mesh_points
from mapyard.robot.model import Link, RobotModel
from mapyard.robot.srdl_read import (
    Graph,
    SrdlJoint,
    Term,
    check_chain,
    knowrob_to_urdf_rotation,
    link_names,
    read_graph,
    read_matrix,
    srdl_joints,
)
from mapyard.robot.vocabulary import JOINT_CLASSES, KNOWROB_LASER_PROPERTIES

_TYPES_BY_CLASS = {f"comp:{cls}": kind for kind, cls in JOINT_CLASSES.items()}
_MATRIX_TOLERANCE = 1e-9


def _numbers(graph: Graph, node: Term, props: Sequence[str], what: str) -> list[float] | None:
    values = [graph.number(node, p, what) for p in props]
    present = [v for v in values if v is not None]
    if not present:
        return None
    if len(present) != len(values):
        raise graph.error(node, f"{what}: needs all of {', '.join(props)}")
    return present


def _required(graph: Graph, node: Term, props: Sequence[str], what: str) -> list[float]:
    values = _numbers(graph, node, props, what)
    if values is None:
        raise graph.error(node, f"{what}: needs {', '.join(props)}")
    return values


def _hull(graph: Graph, node: Term, what: str) -> F64 | None:
    text = graph.text(node, "myr:hullPoints", what)
    if text is None:
        return None
    try:
        values = np.array(text.split(), dtype=np.float64)
    except ValueError:
        raise graph.error(node, f"{what}: myr:hullPoints holds non-numbers") from None
    if len(values) == 0 or len(values) % 3:
        raise graph.error(node, f"{what}: myr:hullPoints must hold x y z triples")
    return values.reshape(-1, 3)


def _shape(graph: Graph, node: Term, what: str, package_paths: Sequence[str | Path]) -> Shape:
    kind = graph.text(node, "myr:shape", what)
    if kind == "box":
        return Box(np.array(_required(graph, node, ["myr:sizeX", "myr:sizeY", "myr:sizeZ"], what)))
    if kind == "cylinder":
        radius, length = _required(graph, node, ["myr:radius", "myr:length"], what)
        return Cylinder(radius, length)
    if kind == "sphere":
        return Sphere(_required(graph, node, ["myr:radius"], what)[0])
    if kind == "mesh":
        filename = graph.text(node, "myr:meshFilename", what)
        if not filename:
            raise graph.error(node, f"{what}: mesh without myr:meshFilename")
        props = ["myr:meshScaleX", "myr:meshScaleY", "myr:meshScaleZ"]
        scale = np.array(_numbers(graph, node, props, what) or [1.0, 1.0, 1.0])
        points = _hull(graph, node, what)
        if points is None:
            points = load_mesh_points(filename, scale, package_paths)
        return Mesh(filename, scale, points)
    raise graph.error(node, f"{what}: unknown myr:shape {kind!r}")


def _collision(
    graph: Graph, node: Term, what: str, package_paths: Sequence[str | Path]
) -> Collision:
    origin_node = graph.one(node, "myr:collisionOrigin", what)
    origin = read_matrix(graph, origin_node, what) if origin_node is not None else np.eye(4)
    try:
        return Collision(_shape(graph, node, what, package_paths), origin)
    except RobotModelError as exc:
        if str(exc).startswith(graph.source):
            raise
        raise graph.error(node, f"{what}: {exc}") from None


def _link(graph: Graph, node: Term, name: str, package_paths: Sequence[str | Path]) -> Link:
    what = f"link {name!r}"
    nodes = graph.all(node, "myr:hasCollision")
    ordered = sorted(nodes, key=lambda n: graph.number(n, "myr:collisionIndex", what) or 0.0)
    collisions = tuple(
        _collision(graph, n, f"{what} collision {i}", package_paths) for i, n in enumerate(ordered)
    )
    props = graph.props.get(node, {})
    knowrob_laser = any(f"comp:{p}" in props for p in KNOWROB_LASER_PROPERTIES)
    laser = graph.text(node, "myr:laserSensor", what) in ("true", "1") or knowrob_laser
    return Link(name, collisions, laser)


def _joint_type(graph: Graph, joint: SrdlJoint) -> JointType:
    kinds = {_TYPES_BY_CLASS[c] for c in joint.classes if c in _TYPES_BY_CLASS}
    if len(kinds) != 1:
        found = ", ".join(sorted(kinds)) or "only the generic srdl2-comp:UrdfJoint"
        raise graph.error(joint.node, f"joint {joint.name!r} needs one joint class, has {found}")
    kind = kinds.pop()
    return kind  # type: ignore[return-value]  # values of JOINT_CLASSES are JointType


def _mimic(graph: Graph, node: Term, what: str) -> Mimic | None:
    leader = graph.text(node, "myr:mimicJoint", what)
    if leader is None:
        return None
    multiplier = graph.number(node, "myr:mimicMultiplier", what)
    offset = graph.number(node, "myr:mimicOffset", what)
    return Mimic(leader, 1.0 if multiplier is None else multiplier, offset or 0.0)


def _joint(graph: Graph, srdl: SrdlJoint, repair: bool) -> tuple[Joint, float | None]:
    what = f"joint {srdl.name!r}"
    node = srdl.node
    origin_node = graph.one(node, "myr:jointOrigin", what)
    matrix = knowrob_to_urdf_rotation(srdl.matrix) if repair else srdl.matrix
    origin = read_matrix(graph, origin_node, what) if origin_node is not None else matrix
    axis = _numbers(graph, node, ["myr:axisX", "myr:axisY", "myr:axisZ"], what)
    position = graph.number(node, "myr:jointPosition", what)
    try:
        joint = Joint(
            srdl.name,
            _joint_type(graph, srdl),
            srdl.parent,
            srdl.child,
            origin,
            None if axis is None else np.array(axis),
            graph.number(node, "myr:lowerLimit", what),
            graph.number(node, "myr:upperLimit", what),
            _mimic(graph, node, what),
        )
    except RobotModelError as exc:
        if str(exc).startswith(graph.source):
            raise
        raise graph.error(node, str(exc)) from None
    if origin_node is not None:
        gap = np.max(np.abs(joint.transform(position or 0.0) - srdl.matrix))
        if gap > _MATRIX_TOLERANCE:
            raise graph.error(
                node, f"{what}: knowrob:orientation disagrees with myr:jointOrigin/jointPosition"
            )
    return joint, position


def _robot_node(
    graph: Graph, links: Mapping[Term, str], joint_nodes: set[Term]
) -> tuple[str, Term | None]:
    """The robot individual (it points at a link by srdl2-comp:succeedingLink) and its name."""
    candidates = [
        node
        for node, props in graph.props.items()
        if node not in joint_nodes and any(t in links for t in props.get("comp:succeedingLink", []))
    ]
    named = [n for n in candidates if graph.text(n, "myr:robotName", "robot")]
    if not (named or candidates):
        return "robot", None
    node = (named or candidates)[0]
    name = graph.text(node, "myr:robotName", "robot")
    if not name and isinstance(node, pyoxigraph.NamedNode):
        name = node.value.rsplit("#", 1)[-1].rsplit("/", 1)[-1]
    return name or "robot", node


def robot_from_graph(
    graph: Graph,
    *,
    joints: Mapping[str, float] | None = None,
    package_paths: Sequence[str | Path] = (),
    floor: float | None = None,
    repair_knowrob_rotations: bool = False,
) -> RobotModel:
    """Build a :class:`RobotModel` from a parsed SRDL graph (see :func:`parse_srdl`)."""
    links = link_names(graph)
    found = srdl_joints(graph, links)
    check_chain(graph, found)
    model_joints: list[Joint] = []
    positions: dict[str, float] = {}
    for srdl in found.values():
        joint, position = _joint(graph, srdl, repair_knowrob_rotations)
        model_joints.append(joint)
        if position is not None and joint.movable and joint.mimic is None:
            positions[joint.name] = position
    name, robot = _robot_node(graph, links, {j.node for j in found.values()})
    if floor is None and robot is not None:
        floor = graph.number(robot, "myr:floorHeight", "robot")
    return RobotModel.from_parts(
        name,
        [_link(graph, node, link, package_paths) for node, link in links.items()],
        model_joints,
        {**positions, **(joints or {})},
        floor=floor,
        source=graph.source,
    )


def parse_srdl(
    text: str | bytes,
    source: str = "<string>",
    *,
    joints: Mapping[str, float] | None = None,
    package_paths: Sequence[str | Path] = (),
    floor: float | None = None,
    repair_knowrob_rotations: bool = False,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> RobotModel:
    """Parse an SRDL document (OWL, RDF/XML) into a :class:`RobotModel`.

    Args:
        text: the document.
        source: its name in error messages.
        joints: joint positions overriding those in the document (rad or m).
        package_paths: where to look for meshes that the document names without hull points.
        floor: the floor's z (m) in the root frame, overriding ``myr:floorHeight``.
        repair_knowrob_rotations: read matrices as KnowRob's Rx·Ry·Rz and rebuild URDF rotations
            (see :mod:`mapyard.robot.srdl_read`).
        max_bytes: size limit of the document.

    Raises:
        RobotModelError: hostile or malformed input, or an inconsistent robot.
    """
    graph = read_graph(text, source, max_bytes=max_bytes)
    return robot_from_graph(
        graph,
        joints=joints,
        package_paths=package_paths,
        floor=floor,
        repair_knowrob_rotations=repair_knowrob_rotations,
    )
