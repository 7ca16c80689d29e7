"""The Survey end to end on synthetic scans of known objects (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from mapyard.errors import ParameterError
from mapyard.scan.types import ScanBatch
from mapyard.survey.config import SurveyConfig, TrackingConfig, Zone
from mapyard.survey.pipeline import Survey
from mapyard.survey.report import survey_report, zone_shares
from tests.survey.helpers import LMS, box_edges, room, room_edges, scans, straight_drive

BOX = box_edges((4.0, 3.0), (0.314, 0.222))


def _feed(survey: Survey, batch: ScanBatch, poses: np.ndarray, step: int = 50) -> None:
    for i in range(0, len(batch), step):
        sub = ScanBatch(batch.stamps[i : i + step], batch.ranges[i : i + step], batch.geometry)
        survey.add_scans(sub, poses[i : i + step])


@pytest.fixture(scope="module")
def box_run():
    poses, t = straight_drive(1.0, 7.0, 2.0, 0.3)
    edges = np.concatenate([room_edges(), BOX])
    batch = scans(poses, t, LMS, lambda s: edges, noise=0.012, seed=4)
    survey = Survey(room())
    _feed(survey, batch, poses)
    return survey, batch, poses


def test_a_box_passed_on_one_side_is_one_area_of_its_size(box_run) -> None:
    survey, _, _ = box_run
    (area,) = survey.areas()
    m = area.measurement
    assert area.id == 1 and area.status == "active"
    assert m.shape == "rectangle" and m.sides_seen == 3
    assert m.area == pytest.approx(0.314 * 0.222, rel=0.05)
    np.testing.assert_allclose(m.centroid, (4.0, 3.0), atol=0.01)
    assert abs(np.cos(4 * m.box.yaw)) == pytest.approx(1.0, abs=0.01)  # axis-aligned
    assert 0.0 <= area.first_seen < area.confirmed_at <= area.last_seen <= 20.0


def test_update_one_scan_at_a_time_equals_batches(box_run) -> None:
    _, batch, poses = box_run
    one = Survey(room())
    for i in range(0, 400):
        one.update(batch.scan(i), poses[i])
    part = Survey(room())
    _feed(part, ScanBatch(batch.stamps[:400], batch.ranges[:400], LMS), poses[:400], 37)
    np.testing.assert_array_equal(one.grid.log_odds_grid(), part.grid.log_odds_grid())
    assert [a.measurement.area for a in one.areas()] == [a.measurement.area for a in part.areas()]


def test_a_box_taken_away_ends_with_a_time() -> None:
    poses, t = straight_drive(1.0, 7.0, 2.0, 0.3)
    back = poses[::-1].copy()
    back[:, 2] = np.pi
    poses = np.concatenate([poses, back])
    t = np.arange(len(poses)) / 50.0
    removed = 25.0
    edges = lambda s: np.concatenate([room_edges(), BOX]) if s < removed else room_edges()  # noqa: E731
    batch = scans(poses, t, LMS, edges, noise=0.012, seed=5)
    survey = Survey(room())
    _feed(survey, batch, poses)
    assert survey.areas() == ()
    (ended,) = survey.history()
    assert ended.status == "ended" and ended.end_reason == "cleared"
    assert ended.last_seen < removed < ended.ended_at < removed + 10.0
    assert ended.measurement.area == pytest.approx(0.0697, rel=0.1)
    report = survey_report(survey)
    assert report["total_occupied_m2"] == 0.0 and len(report["history"]) == 1


def test_a_person_walking_through_leaves_no_area() -> None:
    poses, t = straight_drive(1.0, 7.0, 2.0, 0.3)
    person = lambda s: np.array([[1.0 + 1.0 * s, 4.0, 0.25]])  # 1 m/s along the room  # noqa: E731
    batch = scans(poses, t, LMS, lambda s: room_edges(), person, noise=0.012, seed=6)
    survey = Survey(room())
    _feed(survey, batch, poses)
    assert survey.areas() == () and survey.history() == ()
    assert survey.tracker.transients >= 1  # it was seen, and filtered


def test_a_person_standing_long_becomes_an_area_that_ends() -> None:
    poses, t = straight_drive(1.0, 7.0, 2.0, 0.3)
    person = lambda s: np.array([[4.0, 4.0, 0.25]]) if s < 15 else np.zeros((0, 3))  # noqa: E731
    batch = scans(poses, t, LMS, lambda s: room_edges(), person, noise=0.012, seed=7)
    survey = Survey(room(), SurveyConfig(tracking=TrackingConfig(min_dwell=10.0)))
    _feed(survey, batch, poses)
    (area,) = survey.history()
    assert area.measurement.shape == "circle" and area.ended_at > 15.0


def test_zones_and_report(box_run) -> None:
    survey, _, _ = box_run
    areas = survey.areas()
    zone = Zone(name="west half", polygon=((0, 0), (4.0, 0), (4.0, 6), (0, 6)))
    (share,) = zone_shares(areas, (zone,))
    assert share.area == pytest.approx(24.0)
    assert share.occupied == pytest.approx(areas[0].measurement.area / 2, rel=0.05)
    report = survey_report(survey, source="test", zones=(zone,))
    assert report["frame_id"] == "map" and report["pose_source"] == "test"
    assert report["total_occupied_m2"] == pytest.approx(areas[0].measurement.area, abs=1e-6)
    assert report["zones"][0]["areas"] == [1]
    assert "10 s" in report["confirmation"]


def test_zone_share_by_hand() -> None:
    from mapyard.survey.measure import Measurement  # noqa: F401 - the type of the stub below
    from mapyard.survey.pipeline import Area

    class _M:
        outline = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)

    area = Area(1, "active", _M(), 0, 0, 0, None, None, 0)  # type: ignore[arg-type]
    zones = (
        Zone(name="a", polygon=((0, 0), (2, 0), (2, 2), (0, 2))),
        Zone(name="b", polygon=((0.5, 0), (3, 0), (3, 3), (0.5, 3))),
    )
    a, b = zone_shares((area,), zones)
    assert (a.occupied, a.share) == (pytest.approx(1.0), pytest.approx(0.25))
    assert (b.occupied, b.share) == (pytest.approx(0.5), pytest.approx(0.5 / 7.5))


def test_stamps_must_not_go_back() -> None:
    survey = Survey(room())
    poses = np.tile([1.0, 3.0, 0.0], (2, 1))
    survey.add_scans(
        ScanBatch(np.array([1.0, 2.0]), np.full((2, 1081), np.inf, np.float32), LMS), poses
    )
    with pytest.raises(ParameterError, match="back in time"):
        survey.add_scans(
            ScanBatch(np.array([1.5]), np.full((1, 1081), np.inf, np.float32), LMS), poses[:1]
        )
    with pytest.raises(ParameterError, match="laser_poses"):
        survey.add_scans(
            ScanBatch(np.array([3.0]), np.full((1, 1081), np.inf, np.float32), LMS), poses
        )
