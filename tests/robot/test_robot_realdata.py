"""Real robots (../shared/data/robots): PR2, Amigo, ARI URDFs and KnowRob's PR2 and Amigo SRDL."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from mapyard.geometry.transforms import invert_transform
from mapyard.robot import (
    Box,
    Cylinder,
    load_robot,
    parse_srdl,
    robot_summary,
    srdl_link_pose,
    write_srdl,
)
from mapyard.robot.srdl_read import link_names, read_graph
from tests.conftest import data_file

pytestmark = pytest.mark.realdata


def _urdf_origin(name: str, joint: str) -> list[float]:
    """A joint's <origin xyz> read straight from the file, independently of mapyard."""
    root = ET.parse(data_file(f"robots/{name}.urdf")).getroot()
    element = next(j for j in root.findall("joint") if j.get("name") == joint)
    return [float(v) for v in element.find("origin").get("xyz").split()]  # type: ignore[union-attr]


def _relative(model, parent: str, child: str) -> np.ndarray:  # type: ignore[no-untyped-def]
    return invert_transform(model.link_pose(parent)) @ model.link_pose(child)


def test_pr2_base_laser_pose_band_and_torso() -> None:
    model = load_robot(data_file("robots/pr2.urdf"))
    assert model.root == "base_footprint" and model.floor_height == 0.0
    assert model.base_laser() == "base_laser_link"
    assert {"base_laser_link", "laser_tilt_link"} <= {
        n for n in model.laser_links() if model.links[n].laser
    }
    np.testing.assert_allclose(
        _relative(model, "base_link", "base_laser_link")[:3, 3], [0.275, 0, 0.252]
    )
    offset = _urdf_origin("pr2", "base_footprint_joint")
    np.testing.assert_allclose(
        model.link_pose("base_laser_link")[:3, 3], np.add([0.275, 0, 0.252], offset)
    )
    low, high = model.height_band()
    assert 0.0 <= low < 0.05 and 1.3 <= high <= 1.6
    assert len(model.unresolved_meshes) == 37  # the README's count: mesh files are not included
    assert 0.3 < model.footprint_radius < 1.0

    raised = model.with_joints({"torso_lift_joint": 0.3})
    assert raised.height_band()[1] == pytest.approx(high + 0.3)  # the head rides on the torso
    lift = raised.link_pose("laser_tilt_link")[2, 3] - model.link_pose("laser_tilt_link")[2, 3]
    assert lift == pytest.approx(0.3)
    assert raised.base_laser() == "base_laser_link"  # still the lowest horizontal laser


def test_amigo_base_laser_beats_the_lasertop_cap() -> None:
    model = load_robot(data_file("robots/amigo.urdf"))
    assert model.base_laser() == "base_laser"
    assert "lasertop" in model.laser_links() and not model.links["lasertop"].laser
    np.testing.assert_allclose(_relative(model, "base", "base_laser")[:3, 3], [0.31, 0, 0.185])
    assert len(model.unresolved_meshes) == 12
    assert model.floor_rule == "lowest point"
    assert model.laser_height_above_floor() == pytest.approx(
        model.link_pose("base_laser")[2, 3] - model.floor_height
    )


def test_ari_primitive_collisions() -> None:
    model = load_robot(data_file("robots/ari.urdf"))
    shapes = [c.shape for link in model.links.values() for c in link.collisions]
    assert (
        sum(isinstance(s, Box) for s in shapes) == 23
        and sum(isinstance(s, Cylinder) for s in shapes) == 3
    )
    assert model.unresolved_meshes == []
    assert model.base_laser() == "base_laser"
    np.testing.assert_allclose(
        _relative(model, "top_plate", "base_laser")[:3, 3], [0.135, 0, 0.075]
    )
    summary = robot_summary(model)
    assert (
        summary["laser"]["link"] == "base_laser" and summary["height_band"]["above_floor"][0] == 0.0
    )


@pytest.mark.parametrize(
    ("name", "joints"),
    [
        ("pr2", {}),
        ("pr2", {"torso_lift_joint": 0.3, "head_tilt_joint": 0.4}),
        ("amigo", {}),
        ("ari", {}),
    ],
)
def test_urdf_and_our_srdl_agree(name: str, joints: dict[str, float]) -> None:
    model = load_robot(data_file(f"robots/{name}.urdf"), joints)
    text = write_srdl(model)
    rebuilt = parse_srdl(text, f"{name}.owl")
    laser = model.base_laser()
    assert rebuilt.base_laser() == laser
    np.testing.assert_allclose(
        srdl_link_pose(text, laser), model.link_pose(laser), rtol=0, atol=1e-9
    )
    for link in model.links:
        np.testing.assert_allclose(
            rebuilt.link_pose(link), model.link_pose(link), rtol=0, atol=1e-9
        )
    assert rebuilt.height_band() == model.height_band()
    assert rebuilt.unresolved_meshes == model.unresolved_meshes


@pytest.mark.parametrize(
    ("name", "laser"),
    [("pr2", "base_laser_link"), ("pr2", "laser_tilt_link"), ("amigo", "base_laser")],
)
def test_knowrob_srdl_laser_chain_matches_urdf(name: str, laser: str) -> None:
    text = data_file(f"robots/{name}.owl").read_bytes()
    urdf = load_robot(data_file(f"robots/{name}.urdf"))
    # The laser chains meet no joint with two rpy angles, so KnowRob's rotation order is harmless.
    np.testing.assert_allclose(
        srdl_link_pose(text, laser, f"{name}.owl"), urdf.link_pose(laser), atol=1e-12
    )


@pytest.mark.parametrize(
    ("name", "victim"), [("pr2", "r_forearm_cam_optical_frame"), ("amigo", "torso")]
)
def test_knowrob_rotation_order_and_its_repair(name: str, victim: str) -> None:
    text = data_file(f"robots/{name}.owl").read_bytes()
    urdf = load_robot(data_file(f"robots/{name}.urdf"))
    literal = load_robot(data_file(f"robots/{name}.owl"))
    assert literal.base_laser() == urdf.base_laser()
    assert np.abs(literal.link_pose(victim) - urdf.link_pose(victim)).max() > 0.2
    repaired = parse_srdl(text, f"{name}.owl", repair_knowrob_rotations=True)
    for link in urdf.links:
        np.testing.assert_allclose(
            repaired.link_pose(link), urdf.link_pose(link), rtol=0, atol=1e-9
        )


def test_roboearth_srdl_with_single_quoted_entities_reads() -> None:
    # RoboEarth's own Amigo description: ias.cs.tum.edu namespaces and a single-quoted <!ENTITY>,
    # which pyoxigraph alone refuses.
    graph = read_graph(
        data_file("semantic/roboearth_amigo.owl").read_bytes(), "roboearth_amigo.owl"
    )
    assert {"base", "base_laser", "base_link"} <= set(link_names(graph).values())
