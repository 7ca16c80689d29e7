"""SRDL writer: a :class:`~mapyard.robot.model.RobotModel` as OWL in RDF/XML.

The output has the form of the RoboEarth paper's Listings 1-2 plus mapyard's own terms; see
:mod:`mapyard.robot.vocabulary` for every term. Matrices hold the model's current joint state (the
paper's "dynamic robot state"), and the URDF origins and positions travel alongside, so
:func:`mapyard.robot.srdl_read.parse_srdl` rebuilds the same model.
"""

from __future__ import annotations

from collections.abc import Iterable
from urllib.parse import quote
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from mapyard.geometry.transforms import F64
from mapyard.robot.collision import Box, Collision, Cylinder, Sphere, shape_bounds
from mapyard.robot.kinematics import Joint
from mapyard.robot.model import Link, RobotModel
from mapyard.robot.vocabulary import (
    JOINT_CLASSES,
    KNOWROB,
    MATRIX_ENTRIES,
    MYR,
    OWL,
    RDF,
    RDFS,
    ROBOT_BASE,
    SRDL_COMP,
    XSD,
)

_PREFIXES = {
    "rdf": RDF,
    "rdfs": RDFS,
    "owl": OWL,
    "xsd": XSD,
    "srdl2-comp": SRDL_COMP,
    "knowrob": KNOWROB,
    "myr": MYR,
}


class _Names:
    """IRIs of the individuals written for one robot."""

    def __init__(self, robot: str) -> None:
        self.base = f"{ROBOT_BASE}{quote(robot, safe='')}.owl#"

    def __call__(self, kind: str, *parts: str | int) -> str:
        return self.base + "_".join([kind, *(quote(str(p), safe="") for p in parts)])


def _double(prop: str, value: float) -> str:
    return f'<{prop} rdf:datatype="{XSD}double">{float(value)!r}</{prop}>'


def _string(prop: str, value: str) -> str:
    return f"<{prop}>{escape(value)}</{prop}>"


def _typed(prop: str, value: str, datatype: str) -> str:
    return f'<{prop} rdf:datatype="{XSD}{datatype}">{value}</{prop}>'


def _ref(prop: str, iri: str) -> str:
    return f"<{prop} rdf:resource={quoteattr(iri)}/>"


def _individual(iri: str, types: Iterable[str], body: Iterable[str]) -> list[str]:
    lines = [f"  <owl:NamedIndividual rdf:about={quoteattr(iri)}>"]
    lines += [f"    {_ref('rdf:type', t)}" for t in types]
    lines += [f"    {line}" for line in body]
    return [*lines, "  </owl:NamedIndividual>", ""]


def _matrix(iri: str, matrix: F64, relative_to: str | None) -> list[str]:
    body = [_ref("knowrob:relativeTo", relative_to)] if relative_to else []
    body += [
        _double(f"knowrob:{e}", v) for e, v in zip(MATRIX_ENTRIES, matrix.ravel(), strict=True)
    ]
    return _individual(iri, [f"{KNOWROB}RotationMatrix3D"], body)


def _shape_body(collision: Collision) -> list[str]:
    shape = collision.shape
    if isinstance(shape, Box):
        return [_string("myr:shape", "box")] + [
            _double(f"myr:size{axis}", v) for axis, v in zip("XYZ", shape.size, strict=True)
        ]
    if isinstance(shape, Cylinder):
        return [
            _string("myr:shape", "cylinder"),
            _double("myr:radius", shape.radius),
            _double("myr:length", shape.length),
        ]
    if isinstance(shape, Sphere):
        return [_string("myr:shape", "sphere"), _double("myr:radius", shape.radius)]
    body = [_string("myr:shape", "mesh"), _string("myr:meshFilename", shape.filename)]
    body += [_double(f"myr:meshScale{a}", v) for a, v in zip("XYZ", shape.scale, strict=True)]
    if shape.points is not None:
        body.append(
            _string("myr:hullPoints", " ".join(repr(float(v)) for v in shape.points.ravel()))
        )
    return body


def _bbox_body(link: Link) -> list[str]:
    bounds = [shape_bounds(c.shape, c.origin) for c in link.collisions]
    known = [b for b in bounds if b is not None]
    if not known:
        return []
    lower = np.min([b[0] for b in known], axis=0)
    upper = np.max([b[1] for b in known], axis=0)
    body = [_double(f"myr:bboxMin{a}", v) for a, v in zip("XYZ", lower, strict=True)]
    body += [_double(f"myr:bboxMax{a}", v) for a, v in zip("XYZ", upper, strict=True)]
    return [*body, _typed("myr:bboxComplete", str(len(known) == len(bounds)).lower(), "boolean")]


def _link(model: RobotModel, link: Link, names: _Names) -> list[str]:
    body = [_string("srdl2-comp:urdfName", link.name)]
    body += [
        _ref("srdl2-comp:succeedingJoint", names("joint", j.name))
        for j in model.joints.values()
        if j.parent == link.name
    ]
    if link.laser:
        body.append(_typed("myr:laserSensor", "true", "boolean"))
    body += [
        _ref("myr:hasCollision", names("collision", link.name, i))
        for i in range(len(link.collisions))
    ]
    out = _individual(names("link", link.name), [f"{SRDL_COMP}UrdfLink"], body + _bbox_body(link))
    for i, collision in enumerate(link.collisions):
        origin = names("CollisionOrigin", link.name, i)
        extra = [
            _typed("myr:collisionIndex", str(i), "int"),
            _ref("myr:collisionOrigin", origin),
            *_shape_body(collision),
        ]
        out += _individual(names("collision", link.name, i), [f"{MYR}Collision"], extra)
        out += _matrix(origin, collision.origin, None)
    return out


def _joint_body(joint: Joint, position: float | None, names: _Names) -> list[str]:
    body = [
        _string("srdl2-comp:urdfName", joint.name),
        _ref("srdl2-comp:precedingLink", names("link", joint.parent)),
        _ref("srdl2-comp:succeedingLink", names("link", joint.child)),
        _ref("knowrob:orientation", names("RotationMatrix3D", joint.name)),
        _ref("myr:jointOrigin", names("JointOrigin", joint.name)),
    ]
    if position is not None:
        body.append(_double("myr:jointPosition", position))
    if joint.axis is not None:
        body += [_double(f"myr:axis{a}", v) for a, v in zip("XYZ", joint.axis, strict=True)]
    for prop, limit in (("myr:lowerLimit", joint.lower), ("myr:upperLimit", joint.upper)):
        if limit is not None:
            body.append(_double(prop, limit))
    if joint.mimic is not None:
        body += [
            _string("myr:mimicJoint", joint.mimic.joint),
            _double("myr:mimicMultiplier", joint.mimic.multiplier),
            _double("myr:mimicOffset", joint.mimic.offset),
        ]
    return body


def _joint(model: RobotModel, joint: Joint, names: _Names) -> list[str]:
    position = model.joint_state.get(joint.name)
    parent_joint = next((j for j in model.joints.values() if j.child == joint.parent), None)
    relative_to = names("RotationMatrix3D", parent_joint.name) if parent_joint else None
    types = [f"{SRDL_COMP}{JOINT_CLASSES[joint.type]}"]
    out = _individual(names("joint", joint.name), types, _joint_body(joint, position, names))
    state = joint.transform(position or 0.0)
    out += _matrix(names("RotationMatrix3D", joint.name), state, relative_to)
    out += _matrix(names("JointOrigin", joint.name), joint.origin, None)
    return out


def write_srdl(model: RobotModel) -> str:
    """The SRDL (OWL, RDF/XML) description of ``model`` at its joint state.

    Returns:
        The document as a string (UTF-8 when encoded), readable by
        :func:`mapyard.robot.srdl_read.parse_srdl` and by RDF/XML parsers in general.
    """
    names = _Names(model.name)
    ontology = names.base[:-1]
    header = [
        '<?xml version="1.0" encoding="utf-8"?>',
        "<rdf:RDF",
        *(f"    xmlns:{prefix}={quoteattr(iri)}" for prefix, iri in _PREFIXES.items()),
        f"    xml:base={quoteattr(ontology)}>",
        f"  <owl:Ontology rdf:about={quoteattr(ontology)}>",
        f"    {_ref('owl:imports', SRDL_COMP[:-1])}",
        "  </owl:Ontology>",
        "",
    ]
    robot = [_string("myr:robotName", model.name)]
    robot.append(_ref("srdl2-comp:succeedingLink", names("link", model.root)))
    if model.floor is not None:
        robot.append(_double("myr:floorHeight", model.floor))
    body = _individual(names("robot"), [f"{KNOWROB}Robot"], robot)
    for link in model.links.values():
        body += _link(model, link, names)
    for joint in model.joints.values():
        body += _joint(model, joint, names)
    return "\n".join([*header, *body, "</rdf:RDF>", ""])
