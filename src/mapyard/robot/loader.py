"""Loading a robot description file of any supported kind, recognised by its content.

``.xacro`` files (or ``<robot>`` documents using the xacro namespace or ``${...}``/``$(...)``
substitutions) go through xacro; other ``<robot>`` documents are URDF; ``<rdf:RDF>`` documents are
SRDL (``.owl``, ``.srdl`` or anything else).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

from mapyard.errors import RobotModelError
from mapyard.robot._xacro import XACRO_NAMESPACES, expand_xacro
from mapyard.robot._xml import DEFAULT_MAX_BYTES, namespace, parse_xml, read_limited
from mapyard.robot.model import RobotModel
from mapyard.robot.srdl_model import robot_from_graph
from mapyard.robot.srdl_read import graph_from_tree
from mapyard.robot.urdf import robot_from_urdf_tree
from mapyard.robot.vocabulary import RDF


def _uses_xacro(robot: ET.Element) -> bool:
    for element in robot.iter():
        if namespace(element.tag) in XACRO_NAMESPACES:
            return True
        if any("${" in value or "$(" in value for value in element.attrib.values()):
            return True
    return False


def load_robot(
    path: str | Path,
    joints: Mapping[str, float] | None = None,
    *,
    package_paths: Sequence[str | Path] = (),
    floor: float | None = None,
    xacro_args: Mapping[str, str] | None = None,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> RobotModel:
    """Load a URDF, xacro or SRDL file into a :class:`RobotModel`.

    Args:
        path: the robot description file.
        joints: joint positions (rad or m) by name, e.g. ``{"torso_lift_joint": 0.3}``; the other
            movable joints sit at zero clamped into their limits.
        package_paths: directories searched for ``package://`` meshes and xacro's ``$(find)``.
        floor: the floor's z (m) in the root frame, when the default rule does not fit.
        xacro_args: arguments for xacro files.
        max_bytes: size limit of the file (and of each mesh file).

    Raises:
        RobotModelError: unreadable, oversized, hostile or inconsistent input.
    """
    p = Path(path)
    source = str(p)
    root = parse_xml(read_limited(p, max_bytes), source, max_bytes=max_bytes)
    if root.tag == "robot":
        if p.suffix.lower() == ".xacro" or _uses_xacro(root):
            text = expand_xacro(
                p, mappings=xacro_args, package_paths=package_paths, max_bytes=max_bytes
            )
            root = parse_xml(text, source, max_bytes=max_bytes)
        return robot_from_urdf_tree(
            root,
            source,
            joints=joints,
            package_paths=package_paths,
            base_dir=p.parent,
            floor=floor,
            max_bytes=max_bytes,
        )
    if root.tag == f"{{{RDF}}}RDF":
        return robot_from_graph(
            graph_from_tree(root, source), joints=joints, package_paths=package_paths, floor=floor
        )
    raise RobotModelError(
        f"{source}: root element <{root.tag}> is neither a URDF <robot> nor an SRDL <rdf:RDF>"
    )
