"""Evaluation against ground truth by hand, and the files a survey writes."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from PIL import Image

from mapyard.formats.survey_outputs import areas_csv, areas_geojson, render_png, write_survey
from mapyard.survey.evaluate import TruthObject, evaluate, summarize
from mapyard.survey.fitting import Rectangle, polygon_area
from mapyard.survey.measure import Measurement, Side
from mapyard.survey.pipeline import Area
from tests.survey.helpers import room


def _area(id_: int, centre, size, status="active") -> Area:
    rect = Rectangle(np.asarray(centre, float), np.asarray(size, float), 0.0)
    outline = rect.corners()
    a = float(size[0] * size[1])
    side = Side(outline[0], outline[1], 1.0, True)
    m = Measurement(
        a,
        a,
        0.5 * a,
        2 * a,
        "rectangle",
        np.asarray(centre, float),
        rect,
        outline,
        (side,),
        1,
        0.7,
        True,
        "test",
        0.01,
        10,
        100,
    )
    return Area(
        id_,
        status,
        m,
        1.0,
        5.0,
        3.0,
        None if status == "active" else 9.0,
        None if status == "active" else "cleared",
        4.0,
    )


def _truth(id_: str, centre, size, until=None) -> TruthObject:
    r = Rectangle(np.asarray(centre, float), np.asarray(size, float), 0.0)
    return TruthObject(
        id_, "box", r.corners(), size[0] * size[1], np.asarray(centre, float), 0.0, until
    )


def test_evaluate_by_hand() -> None:
    truth = [
        _truth("a", (1, 1), (1.0, 1.0)),
        _truth("b", (5, 5), (1.0, 0.5)),
        _truth("gone", (8, 8), (1, 1), until=10.0),
    ]
    areas = [
        _area(1, (1.1, 1.0), (1.1, 1.0)),
        _area(2, (3, 3), (0.2, 0.2)),
        _area(3, (5, 5), (1.0, 0.5), status="ended"),
    ]
    run = evaluate(areas, truth, at_time=20.0)
    a, b = run.objects
    assert a.detected and a.area_id == 1 and a.area_error == pytest.approx(0.1)
    assert a.thesis_error == pytest.approx(0.55 / 1.0 - 1) and a.cells_error == pytest.approx(1.2)
    assert a.centroid_error == pytest.approx(0.1)
    assert not b.detected  # the area over b ended: it is not there at the end
    assert run.false_positives == (2,) and run.n_areas == 2
    assert (run.precision, run.recall) == (0.5, 0.5)
    summary = summarize([run, run])
    assert summary["objects"]["a"]["abs_area_error"]["median"] == pytest.approx(0.1)
    assert summary["objects"]["b"]["detection_rate"] == 0.0
    assert summary["precision"] == 0.5 and summary["false_positives"] == 2


def test_csv_geojson_png(tmp_path) -> None:
    areas = [_area(1, (2.0, 3.0), (0.4, 0.2)), _area(2, (5.0, 2.0), (1.2, 0.8))]
    rows = list(csv.DictReader(io.StringIO(areas_csv(areas))))
    assert [r["id"] for r in rows] == ["1", "2"]
    assert float(rows[1]["area_m2"]) == pytest.approx(0.96)
    assert float(rows[0]["centroid_x"]) == 2.0 and float(rows[0]["box_width"]) == 0.2
    doc = areas_geojson(areas)
    assert doc["type"] == "FeatureCollection" and doc["frame_id"] == "map" and doc["units"] == "m"
    assert "not WGS 84" in doc["description"]
    ring = np.array(doc["features"][1]["geometry"]["coordinates"][0])
    assert (ring[0] == ring[-1]).all() and polygon_area(ring[:-1]) == pytest.approx(0.96)
    assert doc["features"][1]["properties"]["area_m2"] == pytest.approx(0.96)
    base = room()
    img = render_png(base, areas, np.array([[0, 1, 2, 0], [1, 6, 2, 0]], float), title="t")
    scale = max(1, min(8, 1600 // max(base.data.shape)))
    assert img.size == (base.width * scale, base.height * scale)
    files = write_survey(
        tmp_path / "out", {"areas": [], "config": {"a": 1}}, areas, [], base, np.zeros((0, 4))
    )
    assert json.loads(files["report"].read_text())["config"] == {"a": 1}
    with Image.open(files["png"]) as png:
        assert png.size == img.size
    assert files["config"].read_text().strip() == "a: 1"
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "areas.csv",
        "areas.geojson",
        "config.yaml",
        "report.json",
        "survey.png",
    ]
