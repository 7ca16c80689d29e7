"""xacro files through the xacro package, load_robot's content sniffing, and the CLI bodies."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console

from mapyard.cli.robot import robot_command, srdl_command
from mapyard.errors import RobotModelError
from mapyard.robot import load_robot, parse_srdl, write_srdl
from tests.robot.helpers import box, joint, link, robot

WHEEL = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="wheel" params="side y">
    <link name="${side}_wheel">
      <collision><geometry><cylinder radius="${wheel_r}" length="0.05"/></geometry></collision>
    </link>
    <joint name="${side}_wheel_joint" type="continuous">
      <parent link="base_link"/><child link="${side}_wheel"/>
      <origin xyz="0 ${y} ${wheel_r}" rpy="${pi / 2} 0 0"/><axis xyz="0 0 1"/>
    </joint>
  </xacro:macro>
</robot>
"""

MAIN = """<?xml version="1.0"?>
<robot name="xbot" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="laser_z" default="0.3"/>
  <xacro:property name="wheel_r" value="0.1"/>
  <xacro:property name="base_h" value="0.2"/>
  <xacro:include filename="$(find mybot)/urdf/wheel.xacro"/>
  <link name="base_footprint"/>
  <link name="base_link">
    <collision><origin xyz="0 0 ${base_h / 2 + wheel_r}"/>
      <geometry><box size="0.5 0.4 ${base_h}"/></geometry></collision>
  </link>
  <joint name="base_joint" type="fixed">
    <parent link="base_footprint"/><child link="base_link"/></joint>
  <link name="base_laser"/>
  <joint name="laser_joint" type="fixed">
    <parent link="base_link"/><child link="base_laser"/><origin xyz="0.2 0 $(arg laser_z)"/>
  </joint>
  <xacro:wheel side="left" y="0.25"/>
  <xacro:wheel side="right" y="-0.25"/>
</robot>
"""


def _xacro_tree(tmp_path: Path, main: str = MAIN) -> tuple[Path, Path]:
    packages = tmp_path / "pkgs"
    (packages / "mybot" / "urdf").mkdir(parents=True)
    (packages / "mybot" / "urdf" / "wheel.xacro").write_text(WHEEL)
    path = tmp_path / "xbot.urdf.xacro"
    path.write_text(main)
    return path, packages


def test_xacro_with_find_include_macro_and_args(tmp_path: Path) -> None:
    path, packages = _xacro_tree(tmp_path)
    model = load_robot(path, package_paths=[packages], xacro_args={"laser_z": "0.45"})
    assert model.name == "xbot" and set(model.links) >= {"left_wheel", "right_wheel"}
    np.testing.assert_allclose(model.link_pose("base_laser")[:3, 3], [0.2, 0, 0.45])
    # Wheels of radius 0.1 rolled upright touch z = 0; the base box tops out at 0.1 + 0.2.
    assert model.height_band() == pytest.approx((0.0, 0.3))
    assert model.base_laser() == "base_laser"


def test_xacro_failures_are_robot_model_errors(tmp_path: Path) -> None:
    path, _ = _xacro_tree(tmp_path)
    with pytest.raises(RobotModelError, match=r"xacro failed.*\$\(find mybot\)"):
        load_robot(path, package_paths=[tmp_path / "elsewhere"])
    sneaky = MAIN.replace("${base_h / 2 + wheel_r}", "${''.__class__.__mro__}")
    path, packages = _xacro_tree(tmp_path / "sneaky", sneaky)
    with pytest.raises(RobotModelError, match="invalid name"):
        load_robot(path, package_paths=[packages])
    bomb = MAIN.replace("<robot", '<!DOCTYPE robot [<!ENTITY a "x"><!ENTITY b "&a;&a;">]><robot', 1)
    path, packages = _xacro_tree(tmp_path / "bomb", bomb)
    with pytest.raises(RobotModelError, match="nested entities"):
        load_robot(path, package_paths=[packages])


def test_load_robot_sniffs_content_not_suffix(tmp_path: Path) -> None:
    urdf = robot(
        link("base_link", box((1, 1, 1))),
        link("scan_link"),
        joint("j", "fixed", "base_link", "scan_link", xyz=(0, 0, 0.4)),
    )
    disguised = tmp_path / "robot.owl"
    disguised.write_text(urdf)
    model = load_robot(disguised)
    srdl = tmp_path / "robot.txt"
    srdl.write_text(write_srdl(model))
    again = load_robot(srdl)
    assert again.base_laser() == model.base_laser() == "scan_link"
    np.testing.assert_array_equal(again.link_pose("scan_link"), model.link_pose("scan_link"))


@pytest.fixture
def small_robot(tmp_path: Path) -> Path:
    path = tmp_path / "small.urdf"
    path.write_text(
        robot(
            link("base_footprint"),
            link("base_link", box((0.4, 0.3, 0.2), xyz=(0, 0, 0.1))),
            link("laser_link", kind="laser"),
            link("mast", box((0.1, 0.1, 0.5), xyz=(0, 0, 0.25))),
            joint("base_joint", "fixed", "base_footprint", "base_link", xyz=(0, 0, 0.02)),
            joint("laser_joint", "fixed", "base_link", "laser_link", xyz=(0.15, 0, 0.2)),
            joint(
                "mast_joint",
                "prismatic",
                "base_link",
                "mast",
                xyz=(0, 0, 0.2),
                axis=(0, 0, 1),
                limits=(0, 0.5),
            ),
            name="small",
        )
    )
    return path


def test_robot_command_json(small_robot: Path) -> None:
    buffer = io.StringIO()
    code = robot_command(
        small_robot, None, {"mast_joint": 0.5}, [], True, console=Console(file=buffer)
    )
    assert code == 0
    summary = json.loads(buffer.getvalue())
    assert summary["laser"]["link"] == "laser_link"
    assert summary["laser"]["xyz"] == pytest.approx([0.15, 0, 0.22])
    assert summary["laser"]["height_above_floor"] == pytest.approx(0.22)
    assert summary["height_band"]["z_min"] == pytest.approx(0.02)
    assert summary["height_band"]["z_max"] == pytest.approx(0.02 + 0.2 + 0.5 + 0.5)
    assert summary["floor_rule"] == "footprint frame"
    assert summary["joint_state"]["mast_joint"] == 0.5


def test_robot_command_table_and_errors(
    small_robot: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    buffer = io.StringIO()
    assert (
        robot_command(
            small_robot, "laser_link", {}, [], False, console=Console(file=buffer, width=120)
        )
        == 0
    )
    text = buffer.getvalue()
    assert "laser_link" in text and "0.2200 m" in text and "footprint frame" in text
    assert (
        robot_command(small_robot, "nope", {}, [], False, console=Console(file=io.StringIO())) == 1
    )
    assert "unknown link 'nope'" in capsys.readouterr().err
    assert robot_command(small_robot, None, {"mast_joint": 9.0}, [], True) == 1
    assert "outside its limits" in capsys.readouterr().err


def test_srdl_command_writes_a_readable_file(
    small_robot: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    output = tmp_path / "out" / "small.owl"
    output.parent.mkdir()
    assert srdl_command(small_robot, output) == 0
    assert "wrote" in capsys.readouterr().err
    model = parse_srdl(output.read_bytes(), str(output))
    assert model.name == "small" and model.base_laser() == "laser_link"
    assert list(output.parent.iterdir()) == [output]  # no temporary file left behind
    assert srdl_command(small_robot, None) == 0
    assert capsys.readouterr().out.startswith('<?xml version="1.0"')
    assert srdl_command(tmp_path / "missing.urdf", output) == 1
    assert srdl_command(small_robot, tmp_path / "no" / "such" / "dir.owl") == 2
