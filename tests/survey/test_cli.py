"""``mapyard survey`` and ``mapyard eval-survey`` on the shipped thesis scenario."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from mapyard.cli.app import app
from mapyard.cli.sim import read_scenario
from mapyard.cli.survey import eval_survey_command, parse_seeds, survey_command
from mapyard.errors import ParameterError
from mapyard.formats.survey_runs import shifted

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_survey_a_scenario_writes_everything(tmp_path: Path) -> None:
    out = tmp_path / "box"
    code = survey_command(
        out_dir=out,
        scenario_path=SCENARIOS / "thesis_box.yaml",
        seed=101,
        console=Console(quiet=True),
    )
    assert code == 0
    report = json.loads((out / "report.json").read_text())
    (area,) = report["areas"]
    assert area["area_m2"] == pytest.approx(0.314 * 0.222, rel=0.1)
    assert report["evaluation"]["recall"] == 1.0 and report["evaluation"]["precision"] == 1.0
    assert report["pose_source"] == "simulator ground truth" and report["scans"] == 1200
    for name in ("areas.csv", "areas.geojson", "survey.png", "config.yaml"):
        assert (out / name).stat().st_size > 0


def test_cli_app_and_errors(tmp_path: Path) -> None:
    runner = CliRunner()
    result = runner.invoke(app, ["survey", "-o", str(tmp_path / "x")])
    assert result.exit_code == 1  # neither --scenario nor --map/--log
    bad = tmp_path / "bad.yaml"
    bad.write_text("evidence: {prob_hit: 2.0}\n")
    result = runner.invoke(
        app,
        [
            "survey",
            "--scenario",
            str(SCENARIOS / "thesis_box.yaml"),
            "--config",
            str(bad),
            "-o",
            str(tmp_path / "y"),
        ],
    )
    assert result.exit_code == 1 and "prob_hit" in result.output


def test_eval_survey_over_two_seeds(tmp_path: Path) -> None:
    out = tmp_path / "eval.json"
    code = eval_survey_command(
        [SCENARIOS / "thesis_cylinder.yaml"],
        seeds="201-202",
        offsets=["0,0"],
        out_path=out,
        console=Console(quiet=True),
    )
    assert code == 0
    doc = json.loads(out.read_text())
    s = doc["scenarios"]["thesis_cylinder"]
    assert s["runs"] == 2 and s["recall"] == 1.0
    assert s["objects"]["cylinder"]["abs_area_error"]["median"] < 0.1


def test_helpers() -> None:
    assert parse_seeds("1-3,7") == [1, 2, 3, 7]
    with pytest.raises(ParameterError):
        parse_seeds("a-b")
    scenario = read_scenario(SCENARIOS / "thesis_box.yaml")
    moved = shifted(scenario, (0.0, -0.2))
    assert moved.config.robot.start[1] == pytest.approx(1.8)
    assert moved.config.drive.waypoints[0][1] == pytest.approx(1.8)  # type: ignore[union-attr]
