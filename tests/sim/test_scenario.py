"""Scenario schema: validation messages, defaults, and the scenarios shipped in ``scenarios/``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mapyard.grid.io import read_map
from mapyard.scan.types import RETURN
from mapyard.sim.config import ScenarioError
from mapyard.sim.scenario import load_drive, load_scenario, parse_scenario
from mapyard.sim.simulator import Simulator
from tests.conftest import data_file
from tests.sim.helpers import room_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"colour": "red"}, ["colour", "Extra inputs"]),
        ({"map": {"kind": "room", "size": [8, 6], "wall_thickness": 0.12}}, ["wall_thickness"]),
        ({"map": {"kind": "file"}}, ["map.file is required"]),
        ({"robot": {"start": [9.0, 1.0, 0.0]}}, ["outside the map"]),
        ({"robot": {"max_v": -1}}, ["robot.max_v"]),
        ({"lidar": {"model": "custom", "rate_hz": 10}}, ["lidar.angle_min", "Field required"]),
        ({"lidar": {"model": "lms100", "range_min": 30}}, ["range_min"]),
        ({"lidar": {"model": "lms100", "rate_hz": 33}}, ["no tick"]),
        ({"tick": 0.003}, ["lidar.rate_hz", "not a multiple of tick"]),
        ({"objects": [{"id": "a", "kind": "box", "center": [1, 1]}]}, ["objects.0.box.size"]),
        ({"objects": [{"id": "a", "kind": "sphere", "center": [1, 1]}]}, ["sphere"]),
        (
            {"objects": [{"id": "a", "kind": "cylinder", "center": [1, 1], "radius": 0.1}] * 2},
            ["unique", "'a'"],
        ),
        (
            {
                "objects": [
                    {"id": "a", "kind": "polygon", "points": [[0, 0], [2, 2], [2, 0], [0, 1]]}
                ]
            },
            ["cross"],
        ),
        (
            {
                "objects": [
                    {
                        "id": "d",
                        "kind": "box",
                        "center": [1, 1],
                        "size": [1, 1],
                        "present_from": 5,
                        "present_until": 5,
                    }
                ]
            },
            ["present_until"],
        ),
        (
            {"agents": [{"id": "p", "kind": "person", "path": [[1, 1], [2, 2]], "pauses": [1]}]},
            ["one value per waypoint"],
        ),
        (
            {
                "agents": [
                    {
                        "id": "p",
                        "kind": "person",
                        "path": [[1, 1], [2, 2]],
                        "speed": [1, 2],
                        "mode": "once",
                    }
                ]
            },
            ["2 speeds for 1 path segments"],
        ),
        ({"agents": [{"id": "p", "kind": "person", "path": [[1, 1], [1, 1]]}]}, ["coincide"]),
        (
            {"drive": {"kind": "commands", "commands": [{"at": 2, "v": 0}, {"at": 1, "v": 0}]}},
            ["strictly increasing"],
        ),
    ],
)
def test_invalid_scenarios_name_the_field(change: dict, words: list[str]) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario(room_scenario(**change))
    for word in words:
        assert word in str(info.value)
    assert isinstance(info.value, ValueError)


def test_bad_text() -> None:
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario("name: [unclosed")
    with pytest.raises(ScenarioError, match="must be a mapping"):
        load_scenario("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="pass it as base_map"):
        load_scenario(room_scenario(map={"kind": "file", "file": "m.yaml"}))
    with pytest.raises(ScenarioError, match="not 'file'"):
        load_scenario(room_scenario(), base_map=load_scenario(room_scenario()).structure)


def test_defaults_and_ticks() -> None:
    cfg = parse_scenario(
        {"name": "defaults", "map": {"size": [4, 4]}, "robot": {"start": [1, 1, 0]}}
    )
    assert cfg.lidar.model == "lms100" and cfg.lidar.num_beams == 1081
    assert cfg.robot.wheel_base == 0.23 and cfg.robot.max_v == 0.7
    assert cfg.physics_tick() == 0.01  # 50 Hz laser and odometry
    utm = parse_scenario({"name": "u", "map": {"size": [4, 4]}, "lidar": {"model": "utm30lx"}})
    assert utm.physics_tick() == 0.005  # 40 Hz and 50 Hz
    assert parse_scenario({"name": "t", "tick": 0.002}).physics_tick() == 0.002


def test_drive_file() -> None:
    drive = load_drive("drive:\n  kind: waypoints\n  waypoints: [[1, 2], [3, 4]]\n  speed: 0.4\n")
    assert drive.kind == "waypoints" and drive.speed == 0.4
    with pytest.raises(ScenarioError, match="drive"):
        load_drive("drive: {kind: teleport}")


def _shipped(name: str):  # type: ignore[no-untyped-def]
    return load_scenario((SCENARIOS / name).read_text(encoding="utf-8"))


def test_thesis_scenarios_hold_the_thesis_objects() -> None:
    box = _shipped("thesis_box.yaml").config
    cylinder = _shipped("thesis_cylinder.yaml").config
    both = _shipped("thesis_both.yaml").config
    for cfg in (box, cylinder, both):
        assert cfg.map.kind == "room" and cfg.map.resolution == 0.05
        assert not any(o.static_in_base_map for o in cfg.objects)
    assert [(o.kind, o.size) for o in box.objects] == [("box", (0.314, 0.222))]
    assert [(o.kind, o.radius) for o in cylinder.objects] == [("cylinder", 0.128)]
    assert sorted(o.kind for o in both.objects) == ["box", "cylinder"]


@pytest.mark.parametrize("name", ["thesis_box.yaml", "thesis_cylinder.yaml", "thesis_both.yaml"])
def test_thesis_robot_passes_one_metre_from_the_objects(name: str) -> None:
    scenario = _shipped(name)
    record = Simulator.from_scenario(scenario).run(scenario.config.duration)
    xy = record.ground_truth.poses[:, :2]
    for obj in scenario.ground_truth():
        dist = np.hypot(*(xy - obj.centroid).T)
        assert dist.min() == pytest.approx(1.0, abs=0.05)
        # it passes along one side: from well before the object to well after it
        assert xy[0, 0] < obj.centroid[0] - 1.5 and xy[-1, 0] > obj.centroid[0] + 1.5
        assert np.all(xy[:, 1] < obj.polygon[:, 1].min())
    # the object shows in the scans: at the closest pose, the beam at +90 deg meets its near face
    k = int(
        np.argmin(np.hypot(*(record.scan_poses[:, :2] - scenario.ground_truth()[0].centroid).T))
    )
    truth = scenario.ground_truth()[0]
    left = record.scans.geometry.num_beams // 2 + 360
    expected = truth.polygon[:, 1].min() - record.scan_poses[k, 1]
    assert record.scans.ranges[k, left] == pytest.approx(expected, abs=0.05)


def test_warehouse_scenario() -> None:
    sc = _shipped("warehouse.yaml")
    cfg = sc.config
    assert cfg.map.size == (20.0, 15.0) and cfg.map.resolution == 0.05
    people = [a for a in cfg.agents if a.kind == "person"]
    assert len(people) == 5 and any(a.kind == "moving_box" for a in cfg.agents)
    pallets = [o for o in cfg.objects if o.kind == "pallet"]
    assert len(pallets) >= 20 and all(p.size == (1.2, 0.8) for p in pallets)
    assert not any(p.static_in_base_map for p in pallets)
    door = next(o for o in cfg.objects if o.id == "door")
    assert door.present_until is not None and not door.static_in_base_map
    racks = [o for o in cfg.objects if o.static_in_base_map]
    assert racks and all(o.kind == "polygon" for o in racks)
    truth = {o.id: o for o in sc.ground_truth()}
    assert truth["pallet-a1"].area == pytest.approx(0.96)
    # the racks are in the base map, the pallets are not
    rack = truth["rack-n1"].centroid
    col, row = sc.base_map.world_to_cell(rack)[0]
    assert sc.base_map.data[row, col] == 100 and sc.structure.data[row, col] == 0
    col, row = sc.base_map.world_to_cell(truth["pallet-b3"].centroid)[0]
    assert sc.base_map.data[row, col] == 0


@pytest.mark.realdata
def test_file_map_scenario_on_willow() -> None:
    """A scenario on a real map_server map: returns land on occupied cells of the map."""
    grid = read_map(data_file("maps/willow-2010-02-18-0.10.yaml"))
    free = np.argwhere(grid.data == 0)
    row, col = free[len(free) // 2]
    x, y = grid.cell_to_world([[col, row]])[0]
    doc = {
        "name": "willow",
        "map": {"kind": "file", "file": "willow-2010-02-18-0.10.yaml"},
        "robot": {"start": [float(x), float(y), 0.3]},
        "lidar": {"model": "lms100", "noise_sigma": 0.0},
    }
    record = Simulator.from_scenario(load_scenario(doc, base_map=grid)).run(0.2)
    scan = record.scans.scan(0)
    ok = scan.status() == RETURN
    a = scan.geometry.angles[ok] + 0.3
    ranges = scan.ranges[ok].astype(np.float64)
    assert ok.sum() > 100
    ends = np.stack([x + ranges * np.cos(a), y + ranges * np.sin(a)], axis=1)
    # each end point touches an occupied cell (within the float32 rounding of its range) ...
    cells = grid.world_to_cell(ends)
    for (cx, cy), (px, py) in zip(cells, ends, strict=True):
        near = [
            math.hypot(
                max(c * 0.1 - px, px - (c + 1) * 0.1, 0), max(r * 0.1 - py, py - (r + 1) * 0.1, 0)
            )
            for r in range(cy - 1, cy + 2)
            for c in range(cx - 1, cx + 2)
            if grid.data[r, c] >= 65
        ]
        assert near and min(near) < 1e-4
    # ... and the beam crosses none before it (sampled every 2 cm)
    for along in np.arange(0.0, 1.0, 0.002):
        probe = np.stack(
            [x + along * (ranges - 1e-3) * np.cos(a), y + along * (ranges - 1e-3) * np.sin(a)], 1
        )
        c = grid.world_to_cell(probe)
        assert np.all(grid.data[c[:, 1], c[:, 0]] < 65)
