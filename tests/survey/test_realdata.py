"""The survey on a real log: Jarvis's NAV350 bag against its 10 mm map, with the reference poses
from ``/pose_ground_truth`` placed in the map as ``../shared/data/README.md`` says."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console

from mapyard.cli.survey import survey_command
from mapyard.geometry import se2
from tests.conftest import data_file

pytestmark = pytest.mark.realdata
CORRECTION = (-14.5115, -3.7328, 0.02681)  # the launch file's; map pose = inverse(it) ⊕ raw


def test_jarvis_bag_is_surveyed_with_its_reference_poses(tmp_path: Path) -> None:
    bag = data_file("logs/bags/jarvis_circular_path_fast.bag")
    base = data_file("maps/i-108_10mm.yaml")
    config = tmp_path / "survey.yaml"
    config.write_text("reference:\n  margin: 0.08\n")  # README: end points lie 1-6 cm off walls
    frame = tuple(float(v) for v in se2.inverse(CORRECTION))
    code = survey_command(
        out_dir=tmp_path / "out",
        map_path=base,
        log_path=bag,
        poses="reference",
        topics={
            "scan_topic": "/driver_laser_navigation/laser_scan",
            "pose_topic": "/pose_ground_truth",
        },
        frame_to_map=frame,
        config_path=config,
        console=Console(quiet=True),  # type: ignore[arg-type]
    )
    assert code == 0
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["scans"] == 204 and report["log"]["scans_without_pose"] == 0
    span = report["time_span"]
    assert span[1] - span[0] == pytest.approx(25.4, abs=0.1)
    rows = (tmp_path / "out" / "areas.csv").read_text().splitlines()
    assert len(rows) == 1 + len(report["areas"]) + len(report["history"])
    # README: the first reference pose lands at (14.903, 6.074, 179.0 deg); the laser sits
    # 0.194 m ahead of base_footprint, i.e. at (14.903 - 0.194 cos 1 deg, 6.074 + 0.194 sin 1 deg)
    start = report["path"]["start"]
    assert start[0] == pytest.approx(14.903 - 0.194 * math.cos(math.radians(1.0)), abs=2e-3)
    assert start[1] == pytest.approx(6.074 + 0.194 * math.sin(math.radians(1.0)), abs=2e-3)
    assert report["path"]["length_m"] > 5.0  # a loop of about 2.5 m across
    width, height = 2051, 765  # the map's cells, 10 mm each (the PNG is drawn 1:1)
    assert report["base_map"]["size_cells"] == [width, height]
    for area in report["areas"]:
        x, y = area["centroid"]
        assert 0 <= x <= width * 0.01 and 0 <= y <= height * 0.01


def test_reference_placement_matches_the_readme() -> None:
    raw_first = np.array([0.2229917, 2.73879452, -3.13234241])  # first /pose_ground_truth
    pose = se2.compose(se2.inverse(CORRECTION), raw_first)
    assert pose[:2] == pytest.approx((14.903, 6.074), abs=1e-3)
    assert math.degrees(pose[2]) % 360 == pytest.approx(179.0, abs=0.1)
