"""Estimators on hand-computed cell sets and on end points of objects of known size."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapyard.survey.config import MeasureConfig
from mapyard.survey.measure import measure, thesis_area

RES = 0.05
W = 100


def _cells(rows_cols) -> np.ndarray:
    return np.array([r * W + c for r, c in rows_cols], np.int64)


def test_thesis_estimator_by_hand() -> None:
    block = _cells([(r, c) for r in range(10, 13) for c in range(10, 13)])
    # centre CONV 8 -> 1, four edges CONV 5 -> 1/2, four corners CONV 3 -> 1/4: 4 cells
    assert thesis_area(block, W, RES) == pytest.approx(4 * RES * RES)
    ring = _cells([(r, c) for r in range(5) for c in range(5) if r in (0, 4) or c in (0, 4)])
    # the closed outline is filled: a 5 x 5 block, (5 - 1)^2 cells
    assert thesis_area(ring, W, RES) == pytest.approx(16 * RES * RES)
    line = _cells([(0, c) for c in range(5)])  # open: no interior; ends 1/6, middle 1/5
    assert thesis_area(line, W, RES) == pytest.approx((2 / 6 + 3 / 5) * RES * RES)
    assert thesis_area(np.zeros(0, np.int64), W, RES) == 0.0


def _seen(a, b, viewer, n=150):
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = np.asarray(a, float) + t * (np.asarray(b, float) - np.asarray(a, float))
    return pts, np.tile(np.asarray(viewer, float), (n, 1))


def _measure(parts, config: MeasureConfig | None = None):
    config = config or MeasureConfig()
    pts = np.concatenate([p for p, _ in parts])
    org = np.concatenate([o for _, o in parts])
    cells = np.unique(np.floor(pts / RES).astype(np.int64) @ np.array([1, W]))
    return measure(cells, pts, org, np.ones(len(pts)), width=W, resolution=RES, config=config)


def test_box_seen_on_three_sides_is_a_rectangle() -> None:
    # the thesis box 0.314 x 0.222 at (1, 1), seen from below-left, below and below-right
    x0, x1, y0, y1 = 1 - 0.157, 1 + 0.157, 1 - 0.111, 1 + 0.111
    m = _measure(
        [
            _seen((x0, y0), (x1, y0), (1.0, 0.0)),
            _seen((x1, y0), (x1, y1), (2.0, 0.5)),
            _seen((x0, y1), (x0, y0), (0.0, 0.5)),
        ]
    )
    assert m.shape == "rectangle"
    # the unseen side sits at the 99 % quantile of the faces that meet it: ~1 % short here
    assert m.area == pytest.approx(0.314 * 0.222, rel=0.012)
    np.testing.assert_allclose(m.centroid, (1, 1), atol=0.003)
    assert m.sides_seen == 3 and m.depth_known
    assert m.confidence > 0.8


def test_one_side_of_a_pallet_takes_the_catalogue_depth() -> None:
    m = _measure([_seen((2.0, 1.0), (3.2, 1.0), (2.6, 0.0))])  # the 1.2 m side, seen from below
    assert m.shape == "rectangle" and m.sides_seen == 1
    assert m.area == pytest.approx(1.2 * 0.8, rel=1e-9)
    assert m.centroid[1] == pytest.approx(1.4, abs=0.01)  # depth away from the viewer
    assert "EUR pallet" in m.assumption and m.confidence == 0.5


def test_one_side_of_an_unknown_object_says_depth_unknown() -> None:
    m = _measure([_seen((2.0, 1.0), (2.5, 1.0), (2.25, 0.0))])
    assert m.shape == "segment" and not m.depth_known
    assert m.area < 0.5 * 0.05  # a band, a lower bound
    assert "depth unknown" in m.assumption


def test_drum_seen_on_its_near_half_is_a_circle() -> None:
    a = np.linspace(-math.pi * 0.9, -math.pi * 0.1, 200)
    pts = np.stack([4 + 0.3 * np.cos(a), 3 + 0.3 * np.sin(a)], axis=1)
    m = _measure([(pts, np.tile((4.0, 1.0), (200, 1)))])
    assert m.shape == "circle"
    assert m.area == pytest.approx(math.pi * 0.09, rel=1e-3)
    np.testing.assert_allclose(m.centroid, (4, 3), atol=1e-3)


def test_estimator_choice_sets_area() -> None:
    parts = [_seen((0.5, 0.5), (1.0, 0.5), (0.75, 0.0)), _seen((1.0, 0.5), (1.0, 1.0), (2, 0.75))]
    fit_m = _measure(parts)
    cells_m = _measure(parts, MeasureConfig(estimator="cells"))
    thesis_m = _measure(parts, MeasureConfig(estimator="thesis"))
    assert fit_m.area == fit_m.fit_area == pytest.approx(0.25, rel=0.025)  # 2 unseen sides
    assert cells_m.area == cells_m.cells_area == fit_m.cells_area
    assert thesis_m.area == thesis_m.thesis_area == fit_m.thesis_area
