"""Robot-specific maps: slice at the base laser, projection over the robot's height band."""

from __future__ import annotations

import numpy as np
import pytest

import mapyard
from mapyard.errors import ExtractionError
from mapyard.extraction import map_parameters, project_map, robot_maps, slice_map
from mapyard.robot import parse_urdf
from mapyard.sim.sample import sample_environment, sample_robot_urdf
from tests.conftest import data_file


@pytest.fixture(scope="module")
def room():  # type: ignore[no-untyped-def]
    return sample_environment(0.05)


@pytest.fixture(scope="module")
def yardbot():  # type: ignore[no-untyped-def]
    return parse_urdf(sample_robot_urdf(), "yardbot.urdf")


def test_localization_is_the_slice_at_laser_height(room, yardbot) -> None:  # type: ignore[no-untyped-def]
    loc, nav = robot_maps(room, yardbot)
    # yardbot: base_link 0.05 m above base_footprint, laser 0.20 m above base_link
    np.testing.assert_array_equal(loc.data, slice_map(room, 0.25).data)
    # band: floor clearance 0.05 m up to the head sphere's top: 0.05 + 0.2 + 0.85 + 0.1 m
    np.testing.assert_array_equal(nav.data, project_map(room, 0.05, 1.2).data)


def test_table_top_above_laser_is_an_obstacle_only_for_navigation(room, yardbot) -> None:  # type: ignore[no-untyped-def]
    loc, nav = robot_maps(room, yardbot)
    # the sample table stands at (3.0, 1.5), top 1.6 x 0.9 m at 0.70..0.75 m, legs 6 cm square
    col, row = loc.world_to_cell([[3.3, 1.3]])[0]
    assert loc.data[row, col] == 0 and nav.data[row, col] == 100
    occupied_loc = np.count_nonzero(loc.data == 100)
    occupied_nav = np.count_nonzero(nav.data == 100)
    assert occupied_nav > occupied_loc


def test_raised_mast_raises_the_band(yardbot) -> None:  # type: ignore[no-untyped-def]
    low = map_parameters(yardbot)
    high = map_parameters(yardbot.with_joints({"mast_joint": 0.3}))
    assert high.z_max == pytest.approx(low.z_max + 0.3)
    assert high.slice_z == low.slice_z


def test_floor_offset_moves_both_heights(yardbot) -> None:  # type: ignore[no-untyped-def]
    at0 = map_parameters(yardbot)
    at1 = map_parameters(yardbot, floor=1.0)
    assert at1.slice_z == pytest.approx(at0.slice_z + 1.0)
    assert (at1.z_min, at1.z_max) == pytest.approx((at0.z_min + 1.0, at0.z_max + 1.0))


def test_impossible_parameters_are_refused(yardbot) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ExtractionError, match="clearance"):
        map_parameters(yardbot, clearance=-0.1)
    with pytest.raises(ExtractionError, match="below the clearance"):
        map_parameters(yardbot, clearance=5.0)
    with pytest.raises(ExtractionError, match="finite"):
        map_parameters(yardbot, floor=float("nan"))


@pytest.mark.realdata
def test_pr2_on_geb079() -> None:
    tree = mapyard.read_octree(data_file("octomap/geb079.bt"))
    pr2 = mapyard.load_robot(data_file("robots/pr2.urdf"))
    loc, nav = mapyard.robot_maps(tree, pr2, "base_laser_link")
    # base_laser_link: 0.252 m above base_link, which is 0.051 m above base_footprint
    np.testing.assert_array_equal(loc.data, mapyard.slice_map(tree, 0.303).data)
    raised = mapyard.load_robot(data_file("robots/pr2.urdf"), joints={"torso_lift_joint": 0.3})
    _, nav_raised = mapyard.robot_maps(tree, raised, "base_laser_link")
    # a taller robot sees at least every obstacle of the lower one
    assert np.all(nav_raised.data[nav.data == 100] == 100)
    assert np.count_nonzero(nav_raised.data == 100) >= np.count_nonzero(nav.data == 100)
