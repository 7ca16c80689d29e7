"""Bad and hostile robot descriptions: each raises RobotModelError naming the file and element."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from mapyard.errors import RobotModelError
from mapyard.robot import load_robot, parse_srdl, parse_urdf, srdl_link_pose, write_srdl
from tests.robot.helpers import box, joint, link, robot

LAUGHS = "".join(
    f'<!ENTITY lol{i} "{f"&lol{i - 1};" * 10}">' for i in range(1, 10)
)  # 10**9 "lol"s when expanded
BILLION_LAUGHS = (
    f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY lol0 "lol">{LAUGHS}]><robot name="&lol9;"/>'
)
XXE = '<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]><robot name="&x;"/>'
QUADRATIC = (
    '<!DOCTYPE robot [<!ENTITY a "' + "a" * 50_000 + '">]><robot name="' + "&a;" * 1000 + '"/>'
)

TWO = [link("a"), link("b")]

URDF_CASES = {
    "billion laughs": (BILLION_LAUGHS, "nested entities are refused"),
    "external entity": (XXE, "external entity <!ENTITY x SYSTEM 'file:///etc/passwd'> refused"),
    "external DTD": ('<!DOCTYPE robot SYSTEM "http://example.com/r.dtd"><robot/>', "external DTD"),
    "parameter entity": ('<!DOCTYPE robot [<!ENTITY % p "x">]><robot/>', "parameter entity"),
    "quadratic blowup": (QUADRATIC, "entity expansion"),
    "unparsed entity": (
        '<!DOCTYPE robot [<!NOTATION n SYSTEM "x"><!ENTITY u SYSTEM "y" NDATA n>]><robot/>',
        "unparsed entity",
    ),
    "truncated": (robot(*TWO)[:-20], "malformed XML"),
    "not a robot": ("<world/>", "must be <robot>"),
    "cycle": (
        robot(link("r"), *TWO, joint("ab", "fixed", "a", "b"), joint("ba", "fixed", "b", "a")),
        r"cycle through links \['a', 'b'\]",
    ),
    "pure cycle": (
        robot(*TWO, joint("ab", "fixed", "a", "b"), joint("ba", "fixed", "b", "a")),
        "cycle",
    ),
    "two roots": (robot(*TWO), "more than one root link: 'a', 'b'"),
    "two parents": (
        robot(
            link("r"),
            *TWO,
            joint("ra", "fixed", "r", "a"),
            joint("rb", "fixed", "r", "b"),
            joint("ab", "fixed", "a", "b"),
        ),
        "'b' is the child of two joints, 'rb' and 'ab'",
    ),
    "unknown link": (
        robot(link("a"), joint("j", "fixed", "a", "ghost")),
        "joint 'j': unknown link 'ghost'",
    ),
    "NaN origin": (
        robot(*TWO).replace(
            "</robot>", joint("j", "fixed", "a", "b", xyz=(float("nan"), 0, 0)) + "</robot>"
        ),
        "joint 'j': origin xyz=.* non-finite",
    ),
    "inf rpy": (
        robot(
            *TWO,
            '<joint name="j" type="fixed"><origin rpy="0 inf 0"/>'
            '<parent link="a"/><child link="b"/></joint>',
        ),
        "joint 'j': origin rpy='0 inf 0' holds a non-finite number",
    ),
    "unknown joint type": (
        robot(*TWO, joint("j", "hinge", "a", "b")),
        "joint 'j': unknown joint type 'hinge'",
    ),
    "negative box": (
        robot(link("a", box((1, -2, 3)))),
        r"link 'a' <collision> 0: box size must be >= 0",
    ),
    "negative radius": (
        robot(
            '<link name="a"><collision><geometry><sphere radius="-1"/>'
            "</geometry></collision></link>"
        ),
        "link 'a' <collision> 0: sphere radius must be a finite number >= 0",
    ),
    "unknown geometry": (
        robot(
            '<link name="a"><collision><geometry><capsule radius="1"/>'
            "</geometry></collision></link>"
        ),
        "unknown geometry <capsule>",
    ),
    "words for numbers": (
        robot(
            '<link name="a"><collision><geometry><box size="1 two 3"/>'
            "</geometry></collision></link>"
        ),
        "box size='1 two 3' is not 3 numbers",
    ),
    "duplicate link": (robot(link("a"), link("a")), "two links are named 'a'"),
    "revolute without limit": (
        robot(*TWO, joint("j", "revolute", "a", "b", axis=(0, 0, 1))),
        "needs a <limit>",
    ),
    "zero axis": (
        robot(*TWO, joint("j", "continuous", "a", "b", axis=(0, 0, 0))),
        "joint 'j': axis must be a finite non-zero",
    ),
    "limits upside down": (
        robot(*TWO, joint("j", "prismatic", "a", "b", axis=(1, 0, 0), limits=(1.0, -1.0))),
        "lower limit 1.0 > upper limit -1.0",
    ),
    "mimic cycle": (
        robot(
            link("r"),
            *TWO,
            joint("ja", "revolute", "r", "a", axis=(0, 0, 1), limits=(-1, 1), mimic=("jb", 1, 0)),
            joint("jb", "revolute", "r", "b", axis=(0, 0, 1), limits=(-1, 1), mimic=("ja", 1, 0)),
        ),
        "mimic joints form a cycle",
    ),
    "mimic of nothing": (
        robot(
            *TWO,
            joint("j", "revolute", "a", "b", axis=(0, 0, 1), limits=(-1, 1), mimic=("x", 1, 0)),
        ),
        "mimics 'x', not a movable joint",
    ),
    "joint without child": (
        robot(*TWO, '<joint name="j" type="fixed"><parent link="a"/></joint>'),
        "joint 'j': joint has no <child>",
    ),
}


@pytest.mark.parametrize(("text", "message"), URDF_CASES.values(), ids=URDF_CASES.keys())
def test_bad_urdf_raises_naming_file_and_element(text: str, message: str) -> None:
    started = time.perf_counter()
    with pytest.raises(RobotModelError, match=message) as info:
        parse_urdf(text, source="bad.urdf")
    assert str(info.value).startswith("bad.urdf: ")
    assert "root:" not in str(info.value)  # nothing of /etc/passwd leaks into messages
    assert time.perf_counter() - started < 10  # refused up front, not after expanding


def test_size_limit_and_files(tmp_path: Path) -> None:
    with pytest.raises(RobotModelError, match="more than the limit of 100 bytes"):
        parse_urdf(robot(link("a", box((1, 1, 1)))), source="big.urdf", max_bytes=100)
    path = tmp_path / "r.urdf"
    path.write_text(robot(link("a")))
    with pytest.raises(RobotModelError, match="limit"):
        load_robot(path, max_bytes=10)
    with pytest.raises(RobotModelError, match="cannot read"):
        load_robot(tmp_path / "missing.urdf")
    (tmp_path / "x.xml").write_text("<scene/>")
    with pytest.raises(RobotModelError, match="neither a URDF <robot> nor an SRDL"):
        load_robot(tmp_path / "x.xml")


GOOD = robot(
    link("base"),
    link("arm", box((0.1, 0.1, 0.5))),
    link("hand"),
    joint("j1", "revolute", "base", "arm", xyz=(0, 0, 0.3), axis=(0, 1, 0), limits=(-1, 1)),
    joint("j2", "fixed", "arm", "hand", xyz=(0, 0, 0.5)),
    name="good",
)


def _matrix_block(text: str, name: str) -> tuple[int, int]:
    start = text.index(f'rdf:about="https://mapyard.dev/robots/good.owl#{name}"')
    return start, text.index("</owl:NamedIndividual>", start)


def _edit_block(text: str, name: str, old: str, new: str) -> str:
    start, end = _matrix_block(text, name)
    block = text[start:end]
    assert old in block
    return text[:start] + block.replace(old, new, 1) + text[end:]


def _srdl_cases() -> dict[str, tuple[str, str]]:
    good = write_srdl(parse_urdf(GOOD, joints={"j1": 0.5}))
    m22 = re.search(
        r"<knowrob:m22 [^>]*>[^<]*</knowrob:m22>",
        good[_matrix_block(good, "RotationMatrix3D_j2")[0] :],
    )
    assert m22 is not None
    entities = '<!DOCTYPE rdf:RDF [<!ENTITY lol0 "lol">' + LAUGHS + "]>"
    return {
        "billion laughs": (good.replace("<rdf:RDF", entities + "<rdf:RDF", 1), "nested entities"),
        "external entity": (
            good.replace(
                "<rdf:RDF",
                '<!DOCTYPE rdf:RDF [<!ENTITY x SYSTEM "file:///etc/passwd">]><rdf:RDF',
                1,
            ),
            "external entity",
        ),
        "not RDF": ("<robot/>", "must be <rdf:RDF>"),
        "bad RDF/XML": (
            good.replace('rdf:about="https://mapyard.dev', 'rdf:about="ht tp://bad', 1),
            "not valid RDF/XML",
        ),
        "matrix entry missing": (
            _edit_block(good, "RotationMatrix3D_j2", m22.group(0), ""),
            "lacks knowrob:m22",
        ),
        "matrix not rigid": (
            _edit_block(
                good, "RotationMatrix3D_j2", m22.group(0), m22.group(0).replace(">1.0<", ">2.0<")
            ),
            "not a proper rotation",
        ),
        "two matrices": (
            _edit_block(
                good,
                "joint_j2",
                "<myr:jointOrigin",
                '<knowrob:orientation rdf:resource="https://mapyard.dev/robots/good.owl#JointOrigin_j1"/><myr:jointOrigin',
            ),
            "has 2 pose matrices",
        ),
        "relativeTo elsewhere": (
            _edit_block(good, "RotationMatrix3D_j2", "RotationMatrix3D_j1", "JointOrigin_j1"),
            "relativeTo",
        ),
        "no joint class": (
            _edit_block(good, "joint_j1", "RevoluteUrdfJoint", "UrdfJoint"),
            "needs one joint class",
        ),
        "tampered matrix": (
            _edit_block(
                good,
                "RotationMatrix3D_j2",
                'double">0.0</knowrob:m03>',
                'double">0.7</knowrob:m03>',
            ),
            "knowrob:orientation disagrees",
        ),
        "non-numeric entry": (
            _edit_block(
                good,
                "RotationMatrix3D_j2",
                'double">0.0</knowrob:m03>',
                'double">zero</knowrob:m03>',
            ),
            "knowrob:m03 .zero. is not a number",
        ),
        "moved joint": (
            _edit_block(good, "joint_j1", ">0.5<", ">0.25<"),
            "disagrees with myr:jointOrigin",
        ),
        "child not a link": (
            _edit_block(good, "joint_j2", "#link_hand", "#joint_j1"),
            "not a known srdl2-comp:UrdfLink",
        ),
    }


@pytest.mark.parametrize("case", list(_srdl_cases()))
def test_bad_srdl_raises_naming_file(case: str) -> None:
    text, message = _srdl_cases()[case]
    started = time.perf_counter()
    with pytest.raises(RobotModelError, match=message) as info:
        parse_srdl(text, source="bad.owl")
    assert str(info.value).startswith("bad.owl: ")
    assert "root:" not in str(info.value)
    assert time.perf_counter() - started < 10


def test_srdl_link_pose_refuses_unknown_links() -> None:
    text = write_srdl(parse_urdf(GOOD))
    with pytest.raises(RobotModelError, match="unknown link 'hnad'; did you mean 'hand'"):
        srdl_link_pose(text, "hnad", source="good.owl")
