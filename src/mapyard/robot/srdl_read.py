"""SRDL reader: OWL (RDF/XML) robot descriptions to poses and :class:`RobotModel` objects.

The XML is screened by :mod:`mapyard.robot._xml` and re-serialised without its DTD before
pyoxigraph parses it. Terms are matched by local name within both namespace families
(``http://ias.cs.tum.edu/kb/...`` of the RoboEarth paper, ``http://knowrob.org/kb/...`` of later
KnowRob); a joint's matrix is found through ``knowrob:orientation`` or a ``knowrob:Proprioception``
event.

What the matrices mean, checked on KnowRob's ``PR2.owl`` and ``amigo.owl`` against their URDFs:
each matrix is the joint's URDF ``<origin>`` (joint position zero) relative to the parent link, and
its ``knowrob:relativeTo`` names the parent joint's matrix (all 94 PR2 and 112 Amigo joints agree;
the joints leaving the root have none). Translations match the URDF exactly. Rotations do not:
KnowRob's converter built ``R = Rx(roll) @ Ry(pitch) @ Rz(yaw)`` instead of URDF's
``Rz(yaw) @ Ry(pitch) @ Rx(roll)``, visible wherever two rpy angles are non-zero: 14 PR2 joints (all
camera and optical frames) and 8 Amigo joints (both shoulders and wrists, the neck, the Kinect
optical frames and the ``spindle_joint`` that carries Amigo's whole upper body, whose links then sit
up to 0.80 m off). The base laser chains do not meet such a joint: PR2 ``base_footprint_joint`` ->
``base_laser_joint`` gives (0.275, 0, 0.303) from ``base_footprint`` and Amigo ``base_link_joint``
-> ``base_laser_joint`` gives (0.31, 0, 0.24) from ``base_link``, identical to the URDF. PR2's
tilting laser (``torso_lift_joint`` -> ``laser_tilt_mount_joint`` -> ``laser_tilt_joint``, pure
translations) also agrees, at (0.04893, 0, 1.047675). ``repair_knowrob_rotations=True`` re-reads
such matrices as Rx·Ry·Rz and rebuilds the URDF rotation, which is exact away from pitch = ±90°.

Files written by :func:`mapyard.robot.srdl_write.write_srdl` carry URDF rotations, the joint state,
axes, limits and collision geometry, so they rebuild the written model exactly.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pyoxigraph

from mapyard.errors import RobotModelError
from mapyard.geometry.transforms import F64, rpy_matrix
from mapyard.robot._xml import DEFAULT_MAX_BYTES, parse_xml, to_plain_xml
from mapyard.robot.collision import frozen_transform
from mapyard.robot.kinematics import tree_root, unknown_link
from mapyard.robot.vocabulary import (
    JOINT_CLASSES,
    KNOWROB_NAMESPACES,
    MATRIX_ENTRIES,
    MYR,
    RDF,
    SRDL_COMP_NAMESPACES,
)

Term = pyoxigraph.NamedNode | pyoxigraph.BlankNode | pyoxigraph.Literal
_DEFAULT_BASE = "urn:mapyard:srdl"
_PREFIXES = (
    *((ns, "comp:") for ns in SRDL_COMP_NAMESPACES),
    *((ns, "kr:") for ns in KNOWROB_NAMESPACES),
    (MYR, "myr:"),
    (RDF, "rdf:"),
)


def _short(iri: str) -> str:
    for namespace, prefix in _PREFIXES:
        if iri.startswith(namespace):
            return prefix + iri[len(namespace) :]
    return iri


@dataclass
class Graph:
    """Triples indexed by subject, with both namespace families folded together.

    Predicates and classes are shortened to ``comp:``, ``kr:``, ``myr:`` and ``rdf:`` prefixes, so
    ``http://knowrob.org/kb/knowrob.owl#m00`` and ``http://ias.cs.tum.edu/kb/knowrob.owl#m00`` are
    both ``kr:m00``.
    """

    source: str
    props: dict[Term, dict[str, list[Term]]] = field(default_factory=dict)
    types: dict[Term, set[str]] = field(default_factory=dict)

    def add(self, subject: Term, predicate: str, obj: Term) -> None:
        short = _short(predicate)
        self.props.setdefault(subject, {}).setdefault(short, []).append(obj)
        if short == "rdf:type" and isinstance(obj, pyoxigraph.NamedNode):
            self.types.setdefault(subject, set()).add(_short(obj.value))

    def all(self, subject: Term, prop: str) -> list[Term]:
        return self.props.get(subject, {}).get(prop, [])

    def one(self, subject: Term, prop: str, what: str) -> Term | None:
        values = self.all(subject, prop)
        if len(values) > 1:
            raise self.error(subject, f"{what} has {len(values)} {prop} values, expected one")
        return values[0] if values else None

    def text(self, subject: Term, prop: str, what: str) -> str | None:
        value = self.one(subject, prop, what)
        if value is not None and not isinstance(value, pyoxigraph.Literal):
            raise self.error(subject, f"{what}: {prop} must be a literal")
        return None if value is None else value.value

    def number(self, subject: Term, prop: str, what: str) -> float | None:
        text = self.text(subject, prop, what)
        if text is None:
            return None
        try:
            value = float(text)
        except ValueError:
            raise self.error(subject, f"{what}: {prop} {text!r} is not a number") from None
        if not np.isfinite(value):
            raise self.error(subject, f"{what}: {prop} {text!r} is not finite")
        return value

    def of_type(self, *classes: str) -> list[Term]:
        return [s for s, t in self.types.items() if t.intersection(classes)]

    def error(self, subject: Term, message: str) -> RobotModelError:
        for short, prefix in (("comp:", "srdl2-comp:"), ("kr:", "knowrob:")):
            message = message.replace(f" {short}", f" {prefix}")
        return RobotModelError(f"{self.source}: {subject}: {message}")


def graph_from_tree(root: ET.Element, source: str = "<string>") -> Graph:
    """Parse a screened ``<rdf:RDF>`` tree (from :func:`mapyard.robot._xml.parse_xml`)."""
    if root.tag != f"{{{RDF}}}RDF":
        raise RobotModelError(
            f"{source}: the root element of SRDL must be <rdf:RDF>, not {root.tag}"
        )
    base = root.get("{http://www.w3.org/XML/1998/namespace}base") or _DEFAULT_BASE
    graph = Graph(source)
    try:
        quads = pyoxigraph.parse(
            to_plain_xml(root, source), format=pyoxigraph.RdfFormat.RDF_XML, base_iri=base
        )
        for quad in quads:
            graph.add(quad.subject, quad.predicate.value, quad.object)
    except (SyntaxError, ValueError) as exc:
        raise RobotModelError(f"{source}: not valid RDF/XML: {exc}") from None
    return graph


def read_graph(
    text: str | bytes, source: str = "<string>", *, max_bytes: int = DEFAULT_MAX_BYTES
) -> Graph:
    """Screen and parse an RDF/XML document into a :class:`Graph`.

    Raises:
        RobotModelError: hostile or malformed XML, or invalid RDF/XML.
    """
    return graph_from_tree(parse_xml(text, source, max_bytes=max_bytes), source)


def read_matrix(graph: Graph, matrix: Term, what: str) -> F64:
    """The (4, 4) ``knowrob:RotationMatrix3D`` ``matrix`` as a checked rigid transform."""
    values = []
    for entry in MATRIX_ENTRIES:
        value = graph.number(matrix, f"kr:{entry}", what)
        if value is None:
            raise graph.error(matrix, f"{what}: matrix lacks knowrob:{entry}")
        values.append(value)
    try:
        return frozen_transform(np.reshape(values, (4, 4)), f"{what} matrix")
    except RobotModelError as exc:
        raise graph.error(matrix, str(exc)) from None


def knowrob_to_urdf_rotation(matrix: F64) -> F64:
    """Rebuild URDF's ``Rz(y) @ Ry(p) @ Rx(r)`` from KnowRob's ``Rx(r) @ Ry(p) @ Rz(y)`` matrix.

    Both solutions of the Rx·Ry·Rz decomposition give the same Rz·Ry·Rx product, so the result is
    unique except at pitch = ±90° exactly, where only roll ± yaw survives in the input.
    """
    r = np.asarray(matrix, dtype=np.float64)[:3, :3]
    pitch = float(np.arcsin(np.clip(r[0, 2], -1.0, 1.0)))
    roll = float(np.arctan2(-r[1, 2], r[2, 2]))
    yaw = float(np.arctan2(-r[0, 1], r[0, 0]))
    out = np.array(matrix, dtype=np.float64)
    out[:3, :3] = rpy_matrix(roll, pitch, yaw)
    return out


@dataclass(frozen=True, slots=True)
class SrdlJoint:
    """The kinematic facts of one SRDL joint individual."""

    node: Term
    name: str
    classes: frozenset[str]
    parent: str
    child: str
    matrix_node: Term
    matrix: F64


def link_names(graph: Graph) -> dict[Term, str]:
    """``srdl2-comp:UrdfLink`` individuals and their ``urdfName``, refusing duplicates."""
    names: dict[Term, str] = {}
    for node in graph.of_type("comp:UrdfLink"):
        name = graph.text(node, "comp:urdfName", "link")
        if not name:
            raise graph.error(node, "link has no srdl2-comp:urdfName")
        if name in names.values():
            raise graph.error(node, f"two links are named {name!r}")
        names[node] = name
    return names


def _matrix_nodes(graph: Graph) -> dict[Term, list[Term]]:
    by_joint: dict[Term, list[Term]] = {}
    for subject, props in graph.props.items():
        for matrix in props.get("kr:orientation", []):
            by_joint.setdefault(subject, []).append(matrix)
        events = props.get("kr:eventOccursAt", [])
        for joint in props.get("kr:objectActedOn", []) if events else []:
            by_joint.setdefault(joint, []).extend(events)
    return by_joint


def _parent_links(graph: Graph, links: Mapping[Term, str]) -> dict[Term, list[str]]:
    parents: dict[Term, list[str]] = {}
    for node, name in links.items():
        for joint in graph.all(node, "comp:succeedingJoint"):
            parents.setdefault(joint, []).append(name)
    return parents


def _end(graph: Graph, node: Term, prop: str, links: Mapping[Term, str], what: str) -> str | None:
    target = graph.one(node, prop, what)
    if target is None:
        return None
    if target not in links:
        raise graph.error(node, f"{what}: {prop} {target} is not a known srdl2-comp:UrdfLink")
    return links[target]


@dataclass(frozen=True, slots=True)
class _Index:
    parents: dict[Term, list[str]]
    matrices: dict[Term, list[Term]]


def _joint(graph: Graph, node: Term, links: Mapping[Term, str], index: _Index) -> SrdlJoint:
    name = graph.text(node, "comp:urdfName", "joint")
    if not name:
        raise graph.error(node, "joint has no srdl2-comp:urdfName")
    what = f"joint {name!r}"
    child = _end(graph, node, "comp:succeedingLink", links, what)
    preceding = _end(graph, node, "comp:precedingLink", links, what)
    parents = set(index.parents.get(node, [])) | ({preceding} if preceding else set())
    if child is None or len(parents) != 1:
        found = f"parents {sorted(parents)}" if parents else "no parent link"
        raise graph.error(node, f"{what} needs one parent and one child link ({found})")
    matrices = index.matrices.get(node, [])
    if len(matrices) != 1:
        raise graph.error(node, f"{what} has {len(matrices)} pose matrices, expected one")
    matrix = read_matrix(graph, matrices[0], what)
    return SrdlJoint(
        node, name, frozenset(graph.types.get(node, ())), parents.pop(), child, matrices[0], matrix
    )


def srdl_joints(graph: Graph, links: Mapping[Term, str]) -> dict[str, SrdlJoint]:
    """Joint individuals (any ``*UrdfJoint`` class) by name, with parent, child and matrix."""
    index = _Index(_parent_links(graph, links), _matrix_nodes(graph))
    joints: dict[str, SrdlJoint] = {}
    classes = [f"comp:{c}" for c in ("UrdfJoint", *JOINT_CLASSES.values())]
    for node in graph.of_type(*classes):
        joint = _joint(graph, node, links, index)
        if joint.name in joints:
            raise graph.error(node, f"two joints are named {joint.name!r}")
        joints[joint.name] = joint
    return joints


def check_chain(graph: Graph, joints: Mapping[str, SrdlJoint]) -> None:
    """Each matrix's ``knowrob:relativeTo`` must name the parent joint's matrix, if it says one."""
    by_child = {j.child: j for j in joints.values()}
    for joint in joints.values():
        relative = graph.one(joint.matrix_node, "kr:relativeTo", f"joint {joint.name!r} matrix")
        parent = by_child.get(joint.parent)
        expected = parent.matrix_node if parent else None
        if relative is not None and relative != expected:
            raise graph.error(
                joint.node,
                f"joint {joint.name!r}: its matrix is relativeTo {relative}, but the parent "
                f"joint's matrix is {expected}",
            )


def chain_pose(
    joints: Mapping[str, SrdlJoint], root: str, link: str, *, repair: bool = False
) -> F64:
    """RoboEarth's rule: multiply the joint matrices from ``root`` down to ``link``; (4, 4)."""
    by_child = {j.child: j for j in joints.values()}
    chain: list[SrdlJoint] = []
    current = link
    while current != root:
        joint = by_child.get(current)
        if joint is None or len(chain) > len(joints):
            raise RobotModelError(f"link {link!r} does not hang below the root {root!r}")
        chain.append(joint)
        current = joint.parent
    pose = np.eye(4)
    for joint in reversed(chain):
        pose = pose @ (knowrob_to_urdf_rotation(joint.matrix) if repair else joint.matrix)
    return pose


def srdl_link_pose(
    text: str | bytes,
    link: str,
    source: str = "<string>",
    *,
    repair_knowrob_rotations: bool = False,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> F64:
    """Pose (4, 4) ``T_root_link`` of ``link`` from an SRDL document, the way RoboEarth inferred
    the laser pose: the product of the joints' matrices in chain order from the root link.

    Args:
        text: the SRDL document (RDF/XML).
        link: the link's ``urdfName``, e.g. ``"base_laser_link"``.
        source: name of the document in error messages.
        repair_knowrob_rotations: read matrices as KnowRob's Rx·Ry·Rz and rebuild URDF rotations.
        max_bytes: size limit of the document.

    Raises:
        RobotModelError: hostile or malformed input, an inconsistent tree, or an unknown link.
    """
    graph = read_graph(text, source, max_bytes=max_bytes)
    links = link_names(graph)
    joints = srdl_joints(graph, links)
    check_chain(graph, joints)
    root = tree_root(links.values(), joints, source)
    if link not in links.values():
        raise RobotModelError(f"{source}: {unknown_link(link, links.values())}")
    return chain_pose(joints, root, link, repair=repair_knowrob_rotations)
