"""SRDL: the paper's form, exact round trips, KnowRob's form and its rotation order."""

from __future__ import annotations

import math

import numpy as np
import pyoxigraph
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mapyard.errors import RobotModelError
from mapyard.robot import parse_srdl, parse_urdf, srdl_link_pose, write_srdl
from mapyard.robot.srdl_read import knowrob_to_urdf_rotation
from tests.robot.helpers import box, cylinder, joint, link, mesh, random_robot_strategy, robot

COMP = "http://ias.cs.tum.edu/kb/srdl2-comp.owl#"
KR = "http://ias.cs.tum.edu/kb/knowrob.owl#"
RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"
OWL_INDIVIDUAL = "http://www.w3.org/2002/07/owl#NamedIndividual"

TORSO_BOT = robot(
    link("base_footprint"),
    link("base_link", box((0.6, 0.5, 0.2), xyz=(0, 0, 0.1))),
    link("torso", cylinder(0.1, 0.6, xyz=(0, 0, 0.3))),
    link("laser", box((0.05, 0.05, 0.07)), kind="laser"),
    link("cap", mesh("package://missing/cap.stl")),
    joint("base_joint", "fixed", "base_footprint", "base_link", xyz=(0, 0, 0.05)),
    joint(
        "torso_joint",
        "prismatic",
        "base_link",
        "torso",
        xyz=(-0.1, 0, 0.8),
        axis=(0, 0, 1),
        limits=(0.0, 0.3),
    ),
    joint("laser_joint", "fixed", "base_link", "laser", xyz=(0.25, 0, 0.2)),
    joint("cap_joint", "continuous", "torso", "cap", xyz=(0, 0, 0.6), axis=(0, 0, 1)),
    name="torsobot",
)


def _triples(text: str) -> list[tuple[str, str, object]]:
    quads = pyoxigraph.parse(text, format=pyoxigraph.RdfFormat.RDF_XML)
    return [(str(q.subject.value), q.predicate.value, q.object) for q in quads]


def test_written_srdl_has_the_papers_form() -> None:
    text = write_srdl(parse_urdf(TORSO_BOT, joints={"torso_joint": 0.2}))
    triples = _triples(text)

    def objects(subject: str, predicate: str) -> list[object]:
        return [o for s, p, o in triples if s == subject and p == predicate]

    def by_name(name: str) -> str:
        return next(s for s, p, o in triples if p == COMP + "urdfName" and o.value == name)  # type: ignore[attr-defined]

    torso_joint, base_joint = by_name("torso_joint"), by_name("base_joint")

    def classes(subject: str) -> set[str]:
        return {o.value for o in objects(subject, RDF_TYPE)} - {OWL_INDIVIDUAL}  # type: ignore[attr-defined]

    assert classes(torso_joint) == {COMP + "PrismaticUrdfJoint"}
    assert classes(base_joint) == {COMP + "FixedUrdfJoint"}
    assert classes(by_name("base_link")) == {COMP + "UrdfLink"}
    assert objects(torso_joint, COMP + "precedingLink")[0].value == by_name("base_link")  # type: ignore[attr-defined]
    assert objects(torso_joint, COMP + "succeedingLink")[0].value == by_name("torso")  # type: ignore[attr-defined]
    successors = {o.value for o in objects(by_name("base_link"), COMP + "succeedingJoint")}  # type: ignore[attr-defined]
    assert successors == {torso_joint, by_name("laser_joint")}
    (matrix,) = objects(torso_joint, KR + "orientation")
    (parent_matrix,) = objects(base_joint, KR + "orientation")
    assert KR + "RotationMatrix3D" in {o.value for o in objects(matrix.value, RDF_TYPE)}  # type: ignore[attr-defined]
    assert objects(matrix.value, KR + "relativeTo") == [parent_matrix]  # type: ignore[attr-defined]
    assert objects(parent_matrix.value, KR + "relativeTo") == []  # type: ignore[attr-defined]
    entry = {k: float(objects(matrix.value, KR + k)[0].value) for k in ("m03", "m13", "m23", "m33")}  # type: ignore[attr-defined]
    assert entry == {"m03": -0.1, "m13": 0.0, "m23": 0.8 + 0.2, "m33": 1.0}  # origin plus the lift


def test_round_trip_rebuilds_the_same_model() -> None:
    model = parse_urdf(TORSO_BOT, joints={"torso_joint": 0.25, "cap_joint": 1.0}, floor=-0.01)
    again = parse_srdl(write_srdl(model), "torsobot.owl")
    assert again.name == "torsobot" and again.root == "base_footprint"
    assert dict(again.joint_state) == dict(model.joint_state)
    for name in model.links:
        assert np.array_equal(again.link_pose(name), model.link_pose(name))
    assert again.height_band() == model.height_band()
    assert np.array_equal(again.footprint_polygon, model.footprint_polygon)
    assert again.floor_height == -0.01
    assert again.laser_links() == ["laser"]
    assert again.unresolved_meshes == [("cap", "package://missing/cap.stl")]
    lowered = again.with_joints({"torso_joint": 0.0})
    assert lowered.link_pose("torso")[2, 3] == pytest.approx(0.05 + 0.8)


@settings(database=None, max_examples=40, deadline=None)
@given(random_robot_strategy())
def test_urdf_and_its_srdl_give_the_same_poses(case: tuple) -> None:  # type: ignore[type-arg]
    text, _, state = case
    model = parse_urdf(text, joints=state)
    srdl = write_srdl(model)
    rebuilt = parse_srdl(srdl)
    for name in model.links:
        expected = model.link_pose(name)
        np.testing.assert_allclose(rebuilt.link_pose(name), expected, rtol=0, atol=1e-9)
        np.testing.assert_allclose(srdl_link_pose(srdl, name), expected, rtol=0, atol=1e-9)
    assert rebuilt.height_band() == pytest.approx(model.height_band(), abs=1e-9)


def _knowrob_matrix(
    name: str,
    xyz: tuple[float, float, float],
    rpy: tuple[float, float, float],
    relative_to: str | None,
) -> str:
    # KnowRob's converter: R = Rx(roll) Ry(pitch) Rz(yaw), i.e. scipy's intrinsic "XYZ".
    t = np.eye(4)
    t[:3, :3] = Rotation.from_euler("XYZ", rpy).as_matrix()
    t[:3, 3] = xyz
    entries = "".join(
        f'<knowrob:m{i}{j} rdf:datatype="&xsd;double">{float(t[i, j])!r}</knowrob:m{i}{j}>'
        for i in range(4)
        for j in range(4)
    )
    rel = f'<knowrob:relativeTo rdf:resource="&bot;{relative_to}"/>' if relative_to else ""
    return (
        f'<owl:NamedIndividual rdf:about="&bot;{name}"><rdf:type rdf:resource="&knowrob;'
        f'RotationMatrix3D"/>{rel}{entries}</owl:NamedIndividual>'
    )


def _knowrob_srdl(rpy: tuple[float, float, float]) -> str:
    """A KnowRob-style SRDL: knowrob.org namespaces, Proprioception events, entities in the DTD."""

    def ind(name: str, cls: str, body: str) -> str:
        return (
            f'<owl:NamedIndividual rdf:about="&bot;{name}"><rdf:type rdf:resource='
            f'"&srdl2-comp;{cls}"/>{body}</owl:NamedIndividual>'
        )

    def event(name: str, joint_name: str, matrix: str) -> str:
        return (
            f'<owl:NamedIndividual rdf:about="&bot;{name}"><rdf:type rdf:resource='
            f'"&knowrob;Proprioception"/><knowrob:eventOccursAt rdf:resource="&bot;{matrix}"/>'
            f'<knowrob:objectActedOn rdf:resource="&bot;{joint_name}"/></owl:NamedIndividual>'
        )

    name = "<srdl2-comp:urdfName>{}</srdl2-comp:urdfName>".format
    succ_j = '<srdl2-comp:succeedingJoint rdf:resource="&bot;{}"/>'.format
    succ_l = '<srdl2-comp:succeedingLink rdf:resource="&bot;{}"/>'.format
    body = [
        ind("bot_base", "UrdfLink", name("base_link") + succ_j("bot_mast_joint")),
        ind("bot_mast", "UrdfLink", name("mast") + succ_j("bot_laser_joint")),
        ind(
            "bot_laser",
            "UrdfLink",
            name("top_laser")
            + '<srdl2-comp:rayCount rdf:datatype="&xsd;int">683</srdl2-comp:rayCount>',
        ),
        ind("bot_mast_joint", "FixedUrdfJoint", name("mast_joint") + succ_l("bot_mast")),
        ind("bot_laser_joint", "RevoluteUrdfJoint", name("laser_joint") + succ_l("bot_laser")),
        event("Proprioception_1", "bot_mast_joint", "M1"),
        event("Proprioception_2", "bot_laser_joint", "M2"),
        _knowrob_matrix("M1", (0.1, 0.0, 1.0), rpy, None),
        _knowrob_matrix("M2", (0.2, 0.3, 0.4), (0.0, 0.0, 0.0), "M1"),
    ]
    return f"""<?xml version="1.0"?>
<!DOCTYPE rdf:RDF [
  <!ENTITY xsd "http://www.w3.org/2001/XMLSchema#" >
  <!ENTITY knowrob "http://knowrob.org/kb/knowrob.owl#" >
  <!ENTITY srdl2-comp "http://knowrob.org/kb/srdl2-comp.owl#" >
  <!ENTITY bot 'http://knowrob.org/kb/bot.owl#' >
]>
<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#"
  xmlns:owl="http://www.w3.org/2002/07/owl#" xmlns:knowrob="http://knowrob.org/kb/knowrob.owl#"
  xmlns:srdl2-comp="http://knowrob.org/kb/srdl2-comp.owl#" xml:base="http://knowrob.org/kb/bot.owl">
{"".join(body)}
</rdf:RDF>
"""


def test_knowrob_form_chain_and_rotation_order() -> None:
    rpy = (0.3, -0.4, 0.5)
    text = _knowrob_srdl(rpy)
    urdf = robot(
        link("base_link"),
        link("mast"),
        link("top_laser"),
        joint("mast_joint", "fixed", "base_link", "mast", xyz=(0.1, 0, 1.0), rpy=rpy),
        joint(
            "laser_joint",
            "revolute",
            "mast",
            "top_laser",
            xyz=(0.2, 0.3, 0.4),
            axis=(0, 0, 1),
            limits=(-1, 1),
        ),
    )
    truth = parse_urdf(urdf).link_pose("top_laser")
    literal = srdl_link_pose(text, "top_laser")
    # Taken literally, KnowRob's rotation order moves the laser: the chain passes a rotated joint.
    assert np.linalg.norm(literal[:3, 3] - truth[:3, 3]) > 0.01
    repaired = srdl_link_pose(text, "top_laser", repair_knowrob_rotations=True)
    np.testing.assert_allclose(repaired, truth, atol=1e-12)
    model = parse_srdl(text, repair_knowrob_rotations=True)
    assert (model.name, model.root, model.laser_links()) == ("robot", "base_link", ["top_laser"])
    assert model.links["top_laser"].laser  # from KnowRob's copied Gazebo rayCount
    with pytest.raises(RobotModelError, match="horizontal"):
        model.base_laser()  # the mast is tilted, so is the laser's scan plane
    np.testing.assert_allclose(model.link_pose("top_laser"), truth, atol=1e-12)
    with pytest.raises(RobotModelError, match="axis unknown"):
        model.with_joints({"laser_joint": 0.1})


def test_papers_form_with_ias_namespaces_and_orientation_links() -> None:
    text = write_srdl(parse_urdf(TORSO_BOT))
    assert "http://ias.cs.tum.edu/kb/knowrob.owl#" in text and "knowrob:orientation" in text
    np.testing.assert_allclose(srdl_link_pose(text, "laser")[:3, 3], [0.25, 0, 0.25], atol=1e-15)


angles = st.floats(-math.pi, math.pi, allow_nan=False)


@settings(database=None, max_examples=200)
@given(angles, st.floats(-1.5, 1.5, allow_nan=False), angles)
def test_knowrob_rotation_repair_recovers_urdf_rotation(
    roll: float, pitch: float, yaw: float
) -> None:
    knowrob = np.eye(4)
    knowrob[:3, :3] = Rotation.from_euler("XYZ", [roll, pitch, yaw]).as_matrix()  # Rx Ry Rz
    urdf = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()  # Rz Ry Rx
    np.testing.assert_allclose(knowrob_to_urdf_rotation(knowrob)[:3, :3], urdf, atol=1e-9)


@settings(database=None, max_examples=100)
@given(angles, st.floats(1.6, 3.1, allow_nan=False), angles)
def test_knowrob_repair_is_unique_beyond_ninety_degrees_pitch(
    roll: float, pitch: float, yaw: float
) -> None:
    # |pitch| > 90 degrees decomposes into the other Rx·Ry·Rz solution; the rebuilt URDF rotation
    # must still be the same.
    knowrob = np.eye(4)
    knowrob[:3, :3] = Rotation.from_euler("XYZ", [roll, pitch, yaw]).as_matrix()
    urdf = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()
    np.testing.assert_allclose(knowrob_to_urdf_rotation(knowrob)[:3, :3], urdf, atol=1e-8)


def test_pure_paper_form_without_mapyard_terms() -> None:
    # Drop every myr: statement: what is left is Listings 1-2 of the RoboEarth paper.
    text = write_srdl(parse_urdf(TORSO_BOT, joints={"torso_joint": 0.2}))
    paper = "\n".join(line for line in text.splitlines() if "<myr:" not in line)
    assert "myr:" not in paper.replace("xmlns:myr", "").replace("#Collision", "")
    expected = parse_urdf(TORSO_BOT, joints={"torso_joint": 0.2})
    model = parse_srdl(paper, "paper.owl")
    for name in expected.links:
        np.testing.assert_allclose(
            srdl_link_pose(paper, name), expected.link_pose(name), atol=1e-15
        )
        np.testing.assert_allclose(model.link_pose(name), expected.link_pose(name), atol=1e-15)
    assert model.laser_links() == ["laser"]  # now only by its name


def test_odd_names_survive_the_round_trip() -> None:
    urdf = robot(
        link("base &amp; body"),
        link("arm/1 &lt;left&gt;", box((1, 1, 1))),
        joint("j #1", "fixed", "base &amp; body", "arm/1 &lt;left&gt;", xyz=(0, 0, 1)),
        name="my bot",
    )
    model = parse_urdf(urdf)
    again = parse_srdl(write_srdl(model))
    assert again.name == "my bot"
    assert list(again.links) == ["base & body", "arm/1 <left>"] and list(again.joints) == ["j #1"]
    np.testing.assert_array_equal(again.link_pose("arm/1 <left>"), model.link_pose("arm/1 <left>"))
