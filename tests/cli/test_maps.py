"""The map commands, run as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mapyard.cli.app import app
from mapyard.grid import read_map
from mapyard.octree import read_octree, write_octree
from tests.conftest import data_file
from tests.octree.helpers import random_tree

runner = CliRunner()


def _tree_file(tmp_path: Path) -> Path:
    return write_octree(random_tree(np.random.default_rng(0), 500, extent=32), tmp_path / "t.bt")


def test_info_json(tmp_path: Path) -> None:
    path = _tree_file(tmp_path)
    result = runner.invoke(app, ["info", str(path), "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.output)
    tree = read_octree(path)
    assert info["leaves"] == tree.num_leaves and info["resolution"] == 0.1
    assert info["occupied_leaves"] + info["free_leaves"] == tree.num_leaves


def test_extract_slice_and_band(tmp_path: Path) -> None:
    path = _tree_file(tmp_path)
    out = tmp_path / "o" / "slice.yaml"
    result = runner.invoke(app, ["extract", str(path), "--slice", "0.05", "-o", str(out)])
    assert result.exit_code == 0, result.output
    grid = read_map(out)
    assert grid.resolution == 0.1 and (out.with_suffix(".png")).exists()
    record = json.loads((out.parent / "slice.json").read_text())
    assert record["slice_z"] == 0.05
    band = tmp_path / "band.yaml"
    result = runner.invoke(
        app, ["extract", str(path), "--band", "-1", "1", "-o", str(band), "--scale"]
    )
    assert result.exit_code == 0, result.output
    assert read_map(band).data.shape == grid.data.shape
    assert (tmp_path / "band_scale.yaml").exists()


def test_extract_needs_exactly_one_mode(tmp_path: Path) -> None:
    path = _tree_file(tmp_path)
    result = runner.invoke(app, ["extract", str(path), "-o", str(tmp_path / "x.yaml")])
    assert result.exit_code != 0


def test_bad_file_gives_clear_error_and_exit_code(tmp_path: Path) -> None:
    bad = tmp_path / "bad.bt"
    bad.write_bytes(b"# Octomap OcTree binary file\nid OcTree\nsize 5\nres 0.1\ndata\n\x03")
    proc = subprocess.run(
        [sys.executable, "-m", "mapyard", "info", str(bad)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "bad.bt" in proc.stderr and "error" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.realdata
def test_extract_real_map(tmp_path: Path) -> None:
    path = data_file("octomap/geb079.bt")
    out = tmp_path / "nav.yaml"
    result = runner.invoke(app, ["extract", str(path), "--band", "0.05", "1.8", "-o", str(out)])
    assert result.exit_code == 0, result.output
    grid = read_map(out)
    assert grid.data.shape == (187, 487)  # (7.44 + 7.52) / 0.08 by (30.96 + 8.00) / 0.08
    assert grid.origin[:2] == pytest.approx((-8.0, -7.52))


def test_demo_makes_both_maps(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "mapyard", "demo", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    loc = read_map(tmp_path / "yardbot" / "localization.yaml")
    nav = read_map(tmp_path / "yardbot" / "navigation.yaml")
    # the table top (0.70..0.75 m) is above the laser (0.25 m) and below the robot's top:
    # its cells are free in the localization map and occupied in the navigation map
    table = loc.world_to_cell([[3.0 - 0.4, 1.5 + 0.2]])[0]
    assert loc.data[table[1], table[0]] == 0
    assert nav.data[table[1], table[0]] == 100
    # a table leg is an obstacle in both
    leg = loc.world_to_cell([[3.75, 1.9]])[0]
    assert loc.data[leg[1], leg[0]] == 100 and nav.data[leg[1], leg[0]] == 100
    params = json.loads((tmp_path / "yardbot" / "maps.json").read_text())["parameters"]
    assert params["laser"] == "base_laser_link"
    assert params["laser_height"] == pytest.approx(0.25)
