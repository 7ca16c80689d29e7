"""Shape fits on points whose answer is known from geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapyard.errors import ParameterError
from mapyard.survey import fitting as fit


def _face(a, b, n=60):
    t = np.linspace(0, 1, n)[:, None]
    return np.asarray(a) + t * (np.asarray(b) - np.asarray(a))


def _box(center, size, yaw):
    r = fit.Rectangle(np.asarray(center, float), np.asarray(size, float), yaw)
    return r.corners()


@pytest.mark.parametrize("yaw", [0.0, 0.3, 1.2])
def test_rectangle_from_three_seen_faces(yaw: float) -> None:
    c = _box((2.0, 1.0), (0.6, 0.4), yaw)  # faces 0 (c0-c1), 1 (c1-c2), 3 (c3-c0) seen
    faces = [(c[0], c[1]), (c[1], c[2]), (c[3], c[0])]
    pts = np.concatenate([_face(a, b) for a, b in faces])
    # each face seen from 1 m outside its middle
    outside = [
        (a + b) / 2 + 1.0 * np.array([b[1] - a[1], a[0] - b[0]]) / np.hypot(*(b - a))
        for a, b in faces
    ]
    viewers = np.concatenate([np.tile(v, (60, 1)) for v in outside])
    rect = fit.fit_rectangle(pts, None, viewers)
    # seen faces exact; the unseen one at the 99 % quantile of the faces meeting it (TRIM)
    assert rect.size[0] * rect.size[1] == pytest.approx(0.24, rel=0.012)
    assert sorted(rect.size)[1] == pytest.approx(0.6, abs=1e-9)
    np.testing.assert_allclose(rect.center, (2.0, 1.0), atol=1e-3)
    assert math.cos(4 * (rect.yaw - yaw)) == pytest.approx(1.0, abs=1e-5)  # same 90-deg family


def test_rectangle_with_noise_is_within_a_few_millimetres() -> None:
    rng = np.random.default_rng(0)
    c = _box((0.0, 0.0), (1.2, 0.8), 0.25)
    pts = np.concatenate([_face(c[0], c[1], 300), _face(c[1], c[2], 200)])
    pts += rng.normal(0, 0.01, pts.shape)
    rect = fit.fit_rectangle(pts)
    assert sorted(rect.size) == pytest.approx([0.8, 1.2], abs=0.02)
    assert math.cos(4 * (rect.yaw - 0.25)) == pytest.approx(1.0, abs=1e-3)


def test_circle_from_an_arc() -> None:
    a = np.linspace(-1.0, 1.5, 80)
    pts = np.stack([3 + 0.128 * np.cos(a), 2 + 0.128 * np.sin(a)], axis=1)
    centre, radius = fit.fit_circle(pts)
    np.testing.assert_allclose(centre, (3, 2), atol=1e-9)
    assert radius == pytest.approx(0.128, abs=1e-9)
    w = np.r_[np.ones(40), np.full(40, 5.0)]
    centre, radius = fit.fit_circle(pts, w)
    assert radius == pytest.approx(0.128, abs=1e-9)
    with pytest.raises(ParameterError, match="collinear"):
        fit.fit_circle(_face((0, 0), (1, 1)))


def test_hull_and_min_area_rectangle() -> None:
    rng = np.random.default_rng(1)
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    pts = np.concatenate([square, rng.uniform(0.1, 0.9, (50, 2))])
    hull = fit.convex_hull(pts)
    assert fit.polygon_area(hull) == pytest.approx(1.0)
    assert len(hull) == 4
    rotated = _box((5, 5), (2.0, 0.5), 0.7)
    rect = fit.min_area_rectangle(np.concatenate([rotated, rotated.mean(axis=0, keepdims=True)]))
    assert rect.area == pytest.approx(1.0)
    assert sorted(rect.size) == pytest.approx([0.5, 2.0])


def test_polygons_by_hand() -> None:
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    assert fit.polygon_area(sq) == 4.0 and fit.polygon_area(sq[::-1]) == -4.0
    np.testing.assert_allclose(fit.polygon_centroid(sq), (1, 1))
    shifted = sq + 1.0  # overlap [1, 2] x [1, 2]
    assert abs(fit.polygon_area(fit.clip_convex(sq, shifted))) == pytest.approx(1.0)
    l_shape = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 3], [0, 3]], float)  # concave, 5 m²
    window = np.array([[0.5, 0.5], [2.5, 0.5], [2.5, 2.5], [0.5, 2.5]], float)
    assert abs(fit.polygon_area(fit.clip_convex(l_shape, window))) == pytest.approx(1.75)


def test_weighted_quantile_by_hand() -> None:
    assert fit.weighted_quantile([1, 2, 3], [1, 1, 1], 0.5) == 2.0
    assert fit.weighted_quantile([1, 2, 3], [1, 1, 10], 0.5) == 3.0
    assert fit.weighted_quantile([1, 2, 3], [10, 1, 1], 0.5) == 1.0


def test_closeness_prefers_the_true_orientation() -> None:
    c = _box((0, 0), (1.0, 0.6), 0.4)
    pts = np.concatenate([_face(c[0], c[1]), _face(c[1], c[2])])
    # closeness is flat while every point stays within d0 = 1 cm of the sides: atan(0.01 / 1 m)
    assert fit.best_orientation(pts) == pytest.approx(0.4, abs=math.atan(0.01 / 1.0) + 1e-3)
    assert fit.fit_rectangle(pts).yaw % (math.pi / 2) == pytest.approx(0.4, abs=1e-6)
