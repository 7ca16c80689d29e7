"""The change grid on scans whose outcome is known by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapyard.scan.types import ScanBatch, ScanGeometry
from mapyard.survey.config import EvidenceConfig, ReferenceConfig, dwell_bound
from mapyard.survey.evidence import ChangeGrid
from mapyard.survey.reference import Reference
from tests.survey.helpers import LMS, box_edges, room, room_edges, scans, straight_drive

ONE = ScanGeometry(0.0, 0.01, 1, 0.1, 10.0)
F32 = np.float32


def _grid(**cfg) -> ChangeGrid:
    return ChangeGrid(Reference.from_config(ReferenceConfig(), room()), EvidenceConfig(**cfg))


def test_one_beam_hits_saturate_then_misses_clear_and_forget() -> None:
    grid = _grid()
    hit, _, _, hi, _, _ = (F32(v) for v in EvidenceConfig().log_odds)
    pose = np.array([[1.0, 3.0, 0.0]])
    for k in range(1, 7):
        grid.integrate([[2.0]], ONE, pose, [0.1 * k])  # end point (3.0, 3.0)
        occ = grid.occupied()
        expected = F32(min(F32(k * hit), hi)) if k < 5 else hi
        assert grid.log_odds_grid().max() == pytest.approx(expected, rel=1e-6)
        assert len(occ) == (1 if k >= 2 else 0)  # two hits make it occupied
    occ = grid.occupied()
    assert occ.first_hit[0] == pytest.approx(0.1) and occ.dwell[0] == pytest.approx(0.6 - 0.2)
    np.testing.assert_allclose(occ.centres[0], (3.025, 3.025))
    old = occ.cells[0]
    for k in range(1, 10):  # the beam now goes on to 4.0 m: through the evidence, 1 m behind
        grid.integrate([[3.0]], ONE, pose, [1.0 + 0.1 * k])
        still = old in grid.occupied().cells
        assert still == (k < 6)  # cleared after 6 misses
        assert (grid.log_odds_grid().reshape(-1)[old] != 0) == (k < 9)  # forgotten after 9
    assert grid.evidence_cells == 1  # the new end point only


def test_reference_points_are_no_candidates() -> None:
    grid = _grid()
    n = grid.integrate([[6.95]], ONE, np.array([[1.0, 3.0, 0.0]]), [0.0])  # on the east wall
    assert n == 0 and grid.evidence_cells == 0


def test_person_walking_across_leaves_nothing() -> None:
    # a person (r 0.25 m) crossing 2 m ahead of a resting laser at 1 m/s, LMS100 at 50 Hz
    t = np.arange(0, 6.0, 0.02)
    person = lambda s: np.array([[3.0, 0.5 + 1.0 * s, 0.25]])  # noqa: E731
    batch = scans(
        np.tile([1.0, 3.0, 0.0], (len(t), 1)),
        t,
        LMS,
        lambda s: room_edges(),
        person,
        noise=0.012,
        seed=1,
    )
    grid = _grid()
    worst = 0.0
    for i in range(0, len(t), 10):
        grid.integrate(
            batch.ranges[i : i + 10],
            LMS,
            np.tile([1.0, 3.0, 0.0], (10, 1)),
            batch.stamps[i : i + 10],
        )
        occ = grid.occupied()
        if len(occ):
            worst = max(worst, float(np.nanmax(occ.dwell)))
    assert 0.0 < worst <= dwell_bound(0.25, 1.0, 0.05, 0.012)
    assert len(grid.occupied()) == 0  # the person has gone: the beams saw through


def test_box_seen_while_passing_stays_with_its_faces() -> None:
    edges = np.concatenate([room_edges(), box_edges((4.0, 3.0), (0.314, 0.222))])
    poses, t = straight_drive(1.0, 5.0, 2.0, 0.3)
    batch = scans(poses, t, LMS, lambda s: edges, noise=0.012, seed=2)
    grid = _grid()
    grid.integrate(batch.ranges, LMS, poses, t)
    occ = grid.occupied()
    # the three faces facing the path, 5 cm cells: x in [3.80, 4.20), y in [2.85, 3.15)
    assert occ.centres[:, 0].min() == pytest.approx(3.825)
    assert occ.centres[:, 0].max() == pytest.approx(4.175)
    assert occ.centres[:, 1].min() == pytest.approx(2.875)
    assert np.nanmax(occ.dwell) > 10.0  # seen for most of the 13 s drive
    pts, origins, weights, owner = grid.points(occ.slots)
    assert len(pts) == len(origins) == len(weights) == len(owner) > 100
    assert np.all(origins[:, 1] == pytest.approx(2.0))
    # every kept end point lies on the box's outline, up to the 12 mm noise
    d = np.minimum.reduce(
        [np.abs(pts[:, 0] - 3.843), np.abs(pts[:, 0] - 4.157), np.abs(pts[:, 1] - 2.889)]
    )
    assert np.quantile(d, 0.99) < 0.05


def test_reversed_beams_give_the_same_grid() -> None:
    edges = np.concatenate([room_edges(), box_edges((4.0, 3.0), (0.5, 0.5))])
    poses, t = straight_drive(1.0, 2.0, 2.0, 0.5)
    batch = scans(poses, t, LMS, lambda s: edges, noise=0.01, seed=3)
    flipped = ScanGeometry(
        LMS.angle_min + (LMS.num_beams - 1) * LMS.angle_increment,
        -LMS.angle_increment,
        LMS.num_beams,
        LMS.range_min,
        LMS.range_max,
    )
    a, b = _grid(), _grid()
    a.integrate(batch.ranges, LMS, poses, t)
    b.integrate(batch.ranges[:, ::-1], flipped, poses, t)
    np.testing.assert_array_equal(a.log_odds_grid(), b.log_odds_grid())


def test_bad_input_raises() -> None:
    grid = _grid()
    with pytest.raises(ValueError, match="ranges"):
        grid.integrate(np.zeros((2, 3)), ONE, np.zeros((2, 3)), [0, 1])
    with pytest.raises(ValueError, match="laser_poses"):
        grid.integrate(np.zeros((1, 1)), ONE, [[0, 0, math.nan]], [0])
    assert grid.integrate(np.zeros((0, 1)), ONE, np.zeros((0, 3)), []) == 0
    assert isinstance(ScanBatch, type)
