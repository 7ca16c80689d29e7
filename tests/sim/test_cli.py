"""``mapyard sim``'s body: a scenario file in, a recording and ground_truth.json out."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from rich.console import Console

from mapyard.cli.sim import sim_command
from mapyard.formats.log import open_log
from mapyard.sim.scenario import load_scenario
from mapyard.sim.simulator import Simulator
from tests.sim.helpers import room_scenario

DOC = room_scenario(
    objects=[{"id": "box", "kind": "box", "center": [5.0, 3.0], "size": [0.314, 0.222]}],
    drive={"kind": "waypoints", "waypoints": [[3.0, 3.0]], "speed": 0.3},
)


def quiet() -> Console:
    return Console(file=io.StringIO(), width=120)


def scenario_file(tmp_path: Path, doc: dict | None = None) -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(doc or DOC), encoding="utf-8")
    return path


@pytest.mark.parametrize("suffix", [".mcap", ".bag"])
def test_run_is_written_and_reads_back(tmp_path: Path, suffix: str) -> None:
    run = tmp_path / f"run{suffix}"
    assert sim_command(scenario_file(tmp_path), None, run, 1.0, 9, console=quiet()) == 0
    expected = Simulator.from_scenario(load_scenario(DOC), rng=9).run(1.0)
    with open_log(run) as log:
        batch = log.read_all()
        odom = log.odometry()
    assert len(batch) == 50
    np.testing.assert_allclose(batch.stamps, expected.scans.stamps, atol=1e-9)
    np.testing.assert_array_equal(batch.ranges, expected.scans.ranges)
    np.testing.assert_allclose(odom.poses, expected.odometry.poses, atol=1e-6)
    truth = json.loads((tmp_path / "ground_truth.json").read_text(encoding="utf-8"))
    assert truth["seed"] == 9 and truth["scenario"] == "test-room"
    [box] = truth["objects"]
    assert box["id"] == "box" and box["area_m2"] == pytest.approx(0.314 * 0.222)
    assert box["static_in_base_map"] is False and box["present_until"] is None
    assert truth["config"]["robot"]["start"] == [2.0, 3.0, 0.0]


def test_drive_file(tmp_path: Path) -> None:
    drive = tmp_path / "drive.yaml"
    drive.write_text(
        "drive:\n  kind: commands\n  commands: [{at: 0, v: 0.0, w: 0.5}, {at: 1.0, v: 0, w: 0}]\n",
        encoding="utf-8",
    )
    run = tmp_path / "turn.mcap"
    assert sim_command(scenario_file(tmp_path), str(drive), run, 3.0, None, console=quiet()) == 0
    with open_log(run) as log:
        odom = log.odometry()
    # 0.5 rad/s for 1 s, ramps of 0.5 / 3.5 s at both ends: 0.5 rad turned in all
    assert odom.poses[-1, 2] == pytest.approx(0.5, abs=0.01)


def test_teleop_with_keys(tmp_path: Path) -> None:
    presses = iter(["i"] * 150 + ["q"])
    run = tmp_path / "teleop.mcap"
    code = sim_command(
        scenario_file(tmp_path), "teleop", run, 60.0, None, console=quiet(),
        keys=lambda timeout: next(presses, None),
    )  # fmt: skip
    assert code == 0
    truth = json.loads((tmp_path / "ground_truth.json").read_text(encoding="utf-8"))
    assert truth["drive"] == "teleop" and truth["duration"] < 60.0  # q ended the run
    with open_log(run) as log:
        odom = log.odometry()
    assert odom.poses[-1, 0] > 0.3  # "i" drives forward


def test_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nrobot: {wheels: 3}\n", encoding="utf-8")
    assert sim_command(bad, None, tmp_path / "r.mcap", 1.0, None, console=quiet()) == 1
    missing = tmp_path / "none.yaml"
    assert sim_command(missing, None, tmp_path / "r.mcap", 1.0, None, console=quiet()) == 1
    good = scenario_file(tmp_path)
    assert sim_command(good, None, tmp_path / "r.txt", 1.0, None, console=quiet()) == 2
    assert sim_command(good, "nowhere.yaml", tmp_path / "r.mcap", 1.0, None, console=quiet()) == 1
    run = tmp_path / "twice.mcap"
    assert sim_command(good, None, run, 0.2, None, console=quiet()) == 0
    assert sim_command(good, None, run, 0.2, None, console=quiet()) == 2  # exists
    assert sim_command(good, None, run, 0.2, None, console=quiet(), overwrite=True) == 0
