"""Maps from logs with known poses: the corrected CARMEN logs and the Jarvis bag's ground truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage
from typer.testing import CliRunner

from mapyard.cli.app import app
from mapyard.formats.log import open_log
from mapyard.geometry import se2
from mapyard.grid import read_map
from mapyard.grid.mapping import GridMapper
from mapyard.scan.odometry import align
from tests.conftest import data_file

runner = CliRunner()

# From test_bag_jarvis_circular_path_fast_corrected_map.launch (the data's README): a pose in
# the map frame is inverse(correction) ⊕ raw ground truth.
JARVIS_CORRECTION = (-14.51151285146342, -3.732753388857713, 0.02680906954013)


@pytest.mark.realdata
def test_carmen_log_at_its_corrected_poses(tmp_path: Path) -> None:
    out = tmp_path / "intel.yaml"
    log = data_file("logs/carmen/intel-corrected.log.gz")
    result = runner.invoke(app, ["map-from-log", str(log), "--poses", "log", "-o", str(out)])
    assert result.exit_code == 0, result.output
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["scans_integrated"] == 910  # every scan of the log (data README)
    grid = read_map(out)
    assert np.count_nonzero(grid.data == 0) > 10 * np.count_nonzero(grid.data == 100) > 0


def _half_maps(name: str) -> tuple:  # type: ignore[type-arg]
    with open_log(data_file(f"logs/carmen/{name}-corrected.log.gz")) as log:
        reference = log.reference()
        assert reference is not None
        batch = log.read_all()
        mount = np.array(log.mount.pose)
    aligned = align(batch, reference)
    half = len(aligned) // 2
    maps = []
    for part in (slice(0, half), slice(half, None)):
        mapper = GridMapper(0.05)
        poses = se2.compose(aligned.poses[part], mount)
        mapper.integrate_ranges(batch.ranges[aligned.indices[part]], batch.geometry, poses)
        maps.append(mapper.to_occupancy_grid())
    return maps[0], maps[1]


@pytest.mark.realdata
@pytest.mark.parametrize("name", ["intel", "aces", "csail", "freiburg-079"])
def test_both_halves_of_a_corrected_log_draw_the_same_walls(name: str) -> None:
    first, second = _half_maps(name)
    cells = np.argwhere(second.data == 100)
    col_row = first.world_to_cell(second.cell_to_world(cells[:, ::-1]))
    inside = (
        (col_row[:, 0] >= 0) & (col_row[:, 0] < first.width)
        & (col_row[:, 1] >= 0) & (col_row[:, 1] < first.height)
    )  # fmt: skip
    col_row = col_row[inside]
    seen = first.data[col_row[:, 1], col_row[:, 0]] >= 0  # where the first half looked too
    assert seen.sum() > 1000
    dist = ndimage.distance_transform_edt(first.data != 100) * first.resolution
    d = dist[col_row[seen, 1], col_row[seen, 0]]
    # corrected poses: walls seen again lie on the walls seen before, to a few cells
    assert np.mean(d <= 0.2) > 0.9


@pytest.mark.realdata
def test_jarvis_scans_at_ground_truth_land_on_the_lab_map() -> None:
    lab = read_map(data_file("maps/i-108_10mm.yaml"))
    with open_log(data_file("logs/bags/jarvis_circular_path_fast.bag")) as log:
        reference = log.reference()
        assert reference is not None
        batch = log.read_all()
        mount = np.array(log.mount.pose)
    aligned = align(batch, reference)
    assert len(aligned) > 190  # of 204 scans
    base = se2.compose(se2.inverse(np.array(JARVIS_CORRECTION)), aligned.poses)
    np.testing.assert_allclose(base[0, :2], (14.903, 6.074), atol=1e-3)  # the README's figure
    dist = ndimage.distance_transform_edt(lab.data != 100) * lab.resolution
    angles = batch.geometry.angles
    medians = []
    for k, i in enumerate(aligned.indices):
        r = batch.ranges[i].astype(np.float64)
        ok = np.isfinite(r) & (r >= batch.geometry.range_min) & (r < batch.geometry.range_max)
        local = np.stack([r[ok] * np.cos(angles[ok]), r[ok] * np.sin(angles[ok])], axis=1)
        cells = lab.world_to_cell(se2.transform_points(se2.compose(base[k], mount), local))
        inside = (
            (cells[:, 0] >= 0) & (cells[:, 0] < lab.width)
            & (cells[:, 1] >= 0) & (cells[:, 1] < lab.height)
        )  # fmt: skip
        medians.append(np.median(dist[cells[inside, 1], cells[inside, 0]]))
    # the data's README measured scan end points 1-6 cm from the map's walls
    assert np.median(medians) < 0.06
    assert np.percentile(medians, 90) < 0.15
