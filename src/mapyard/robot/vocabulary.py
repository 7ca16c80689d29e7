"""Namespaces and terms of the SRDL that mapyard reads and writes.

SRDL (Semantic Robot Description Language, KnowRob/RoboEarth) describes a robot in OWL. The
kinematic part has the form of the RoboEarth paper's Listings 1-2:

- a link is an ``srdl2-comp:UrdfLink`` with ``srdl2-comp:urdfName`` and one
  ``srdl2-comp:succeedingJoint`` per child joint;
- a joint is an ``srdl2-comp:FixedUrdfJoint`` (``RevoluteUrdfJoint``, ``ContinuousUrdfJoint``,
  ``PrismaticUrdfJoint``, ``FloatingUrdfJoint``, ``PlanarUrdfJoint``) with ``srdl2-comp:urdfName``,
  ``srdl2-comp:precedingLink`` (parent) and ``srdl2-comp:succeedingLink`` (child);
- each joint has a ``knowrob:RotationMatrix3D`` (``knowrob:m00`` ... ``knowrob:m33``, row-major, the
  translation in ``m03 m13 m23``), linked by ``knowrob:orientation`` and chained by
  ``knowrob:relativeTo`` to the parent joint's matrix. The matrix is ``T_parent_child`` at the
  described joint state, so the pose of a link relative to the root link is the product of the
  matrices from the root down to it.

KnowRob's later files link the matrix through a ``knowrob:Proprioception`` event instead
(``knowrob:objectActedOn`` the joint, ``knowrob:eventOccursAt`` the matrix) and use the namespaces
``http://knowrob.org/kb/...`` instead of ``http://ias.cs.tum.edu/kb/...``; both are read.

What map generation needs beyond that is written in mapyard's own namespace
``https://mapyard.dev/ns/robot#`` (prefix ``myr``):

Robot individual (``knowrob:Robot``, ``srdl2-comp:succeedingLink`` its root link):
    ``myr:robotName`` (string), ``myr:floorHeight`` (double, m, optional: the user's floor z in the
    root frame).
Links:
    ``myr:laserSensor`` (boolean, a declared laser scanner); ``myr:hasCollision`` (a
    ``myr:Collision``, one per URDF ``<collision>``); ``myr:bboxMinX``/``Y``/``Z`` and
    ``myr:bboxMaxX``/``Y``/``Z`` (double, m): the axis-aligned bounding box of the link's collision
    geometry in the link frame; ``myr:bboxComplete`` (boolean): false when a mesh was not found and
    is missing from the box.
Collisions (``myr:Collision``):
    ``myr:collisionIndex`` (int, document order); ``myr:shape`` ("box", "cylinder", "sphere",
    "mesh"); ``myr:collisionOrigin`` (a ``knowrob:RotationMatrix3D``, ``T_link_geometry``, not
    chained); ``myr:sizeX``/``Y``/``Z`` (box edges, m); ``myr:radius``, ``myr:length`` (m);
    ``myr:meshFilename`` (string), ``myr:meshScaleX``/``Y``/``Z``; ``myr:hullPoints`` (string of
    ``x y z`` triples, m, geometry frame: the convex-hull vertices of the scaled mesh, when found).
Joints:
    ``myr:jointOrigin`` (a ``knowrob:RotationMatrix3D``: the URDF ``<origin>``, not chained);
    ``myr:jointPosition`` (double, rad or m, the state the ``knowrob:orientation`` matrix shows);
    ``myr:axisX``/``Y``/``Z``; ``myr:lowerLimit``, ``myr:upperLimit`` (double);
    ``myr:mimicJoint`` (string, the leader's ``urdfName``), ``myr:mimicMultiplier``,
    ``myr:mimicOffset`` (double).

Numbers are written with ``repr`` so that reading them back gives the same float64 bits.
"""

from __future__ import annotations

RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
RDFS = "http://www.w3.org/2000/01/rdf-schema#"
OWL = "http://www.w3.org/2002/07/owl#"
XSD = "http://www.w3.org/2001/XMLSchema#"

SRDL_COMP = "http://ias.cs.tum.edu/kb/srdl2-comp.owl#"
"""srdl2-comp namespace of the RoboEarth paper (written)."""
KNOWROB = "http://ias.cs.tum.edu/kb/knowrob.owl#"
"""knowrob namespace of the RoboEarth paper (written)."""
SRDL_COMP_NAMESPACES = (SRDL_COMP, "http://knowrob.org/kb/srdl2-comp.owl#")
KNOWROB_NAMESPACES = (KNOWROB, "http://knowrob.org/kb/knowrob.owl#")

MYR = "https://mapyard.dev/ns/robot#"
"""mapyard's robot vocabulary (see the module docstring)."""
ROBOT_BASE = "https://mapyard.dev/robots/"
"""Written SRDL names individuals ``<ROBOT_BASE><robot name>.owl#...``."""

JOINT_CLASSES = {
    "fixed": "FixedUrdfJoint",
    "revolute": "RevoluteUrdfJoint",
    "continuous": "ContinuousUrdfJoint",
    "prismatic": "PrismaticUrdfJoint",
    "floating": "FloatingUrdfJoint",
    "planar": "PlanarUrdfJoint",
}
"""URDF joint type -> srdl2-comp class name."""

MATRIX_ENTRIES = tuple(f"m{row}{col}" for row in range(4) for col in range(4))
"""Row-major local names of the ``knowrob:RotationMatrix3D`` entries."""

KNOWROB_LASER_PROPERTIES = frozenset(
    {"laserCount", "rayCount", "rangeCount", "minAngle", "min_angle", "maxAngle", "max_angle"}
)
"""srdl2-comp properties that KnowRob's converter copies from Gazebo ray sensors onto links."""
