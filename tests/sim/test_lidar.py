"""The laser model: analytic casts vs brute force and hand geometry, presets, noise, REP 117."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapyard.scan.types import MAX_RANGE, RETURN, TOO_CLOSE, range_status
from mapyard.sim.config import LidarConfig
from mapyard.sim.lidar import BeamFan, Lidar, cast_circles, cast_segments
from mapyard.sim.scenario import load_scenario
from mapyard.sim.shapes import box_corners, polygon_edges
from mapyard.sim.world import Shapes
from tests.sim.helpers import room_scenario


def brute_segments(origin: np.ndarray, dirs: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Per beam, per edge: solve o + t d = p + u (q - p) by Cramer's rule; any face counts."""
    out = np.full(len(dirs), math.inf)
    for i, (dx, dy) in enumerate(dirs):
        for x0, y0, x1, y1 in segments:
            ex, ey = x1 - x0, y1 - y0
            det = -dx * ey + dy * ex
            if abs(det) < 1e-15:
                continue
            rx, ry = x0 - origin[0], y0 - origin[1]
            t = (-rx * ey + ry * ex) / det
            u = (dx * ry - dy * rx) / det
            if t > 0 and -1e-12 <= u <= 1 + 1e-12:
                out[i] = min(out[i], t)
    return out


def brute_circles(origin: np.ndarray, dirs: np.ndarray, circles: np.ndarray) -> np.ndarray:
    out = np.full(len(dirs), math.inf)
    for i, (dx, dy) in enumerate(dirs):
        for cx, cy, r in circles:
            fx, fy = cx - origin[0], cy - origin[1]
            b = dx * fx + dy * fy
            disc = b * b - (fx * fx + fy * fy - r * r)
            if disc >= 0 and b - math.sqrt(disc) > 0:
                out[i] = min(out[i], b - math.sqrt(disc))
    return out


def fan(first_deg: float, inc_deg: float, n: int) -> BeamFan:
    return BeamFan.of(math.radians(first_deg), math.radians(inc_deg), n)


@pytest.mark.parametrize("seed", range(8))
def test_segments_match_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    boxes = [
        box_corners(rng.uniform(-8, 8, 2), rng.uniform(0.2, 2.0, 2), rng.uniform(-np.pi, np.pi))
        for _ in range(12)
    ]
    origin = np.array([0.1, -0.2])
    boxes = [b for b in boxes if np.min(np.hypot(*(b - origin).T)) > 1.5]  # origin outside
    segments = np.concatenate([polygon_edges(b) for b in boxes])
    first = float(rng.uniform(-400, 400))  # any start angle: the 360-degree seam moves
    beams = fan(first, 0.25, 1440 if seed % 2 else 1081)
    got = cast_segments(origin, beams, segments)
    np.testing.assert_allclose(got, brute_segments(origin, beams.dirs, segments), atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_circles_match_brute_force(seed: int) -> None:
    rng = np.random.default_rng(10 + seed)
    circles = np.column_stack([rng.uniform(-6, 6, (15, 2)), rng.uniform(0.05, 0.8, 15)])
    origin = np.array([0.0, 0.0])
    circles = circles[np.hypot(circles[:, 0], circles[:, 1]) > circles[:, 2] + 0.1]
    beams = fan(float(rng.uniform(-180, 180)), 0.25, 1440)
    got = cast_circles(origin, beams, circles)
    np.testing.assert_allclose(got, brute_circles(origin, beams.dirs, circles), atol=1e-7)


def test_box_by_hand() -> None:
    """A 1 x 1 m box centred 3 m ahead: the near face x = 2.5 at 2.5 / cos(a) for |tan a| <= 0.2."""
    beams = fan(-20.0, 0.5, 81)
    got = cast_segments(np.zeros(2), beams, polygon_edges(box_corners((3.0, 0.0), (1.0, 1.0), 0.0)))
    angles = np.radians(-20.0 + 0.5 * np.arange(81))
    face = np.abs(np.tan(angles)) * 2.5 <= 0.5
    np.testing.assert_allclose(got[face], 2.5 / np.cos(angles[face]), atol=1e-12)
    # beyond the near face's corners the rays graze past the box (its side faces are hidden)
    corner = math.degrees(math.atan2(0.5, 2.5))
    assert np.all(np.isinf(got[np.abs(np.degrees(angles)) > corner + 1e-9]))
    assert got[40] == pytest.approx(2.5)


def test_circle_by_hand() -> None:
    """Radius 1 at 5 m: t = 5 cos a - sqrt(1 - 25 sin² a) within asin(1/5) of its bearing."""
    beams = fan(-15.0, 0.25, 121)
    got = cast_circles(np.zeros(2), beams, np.array([[5.0, 0.0, 1.0]]))
    a = np.radians(-15.0 + 0.25 * np.arange(121))
    inside = np.abs(np.sin(a)) * 5 <= 1.0
    want = 5 * np.cos(a[inside]) - np.sqrt(1 - 25 * np.sin(a[inside]) ** 2)
    np.testing.assert_allclose(got[inside], want, atol=1e-9)
    assert np.all(np.isinf(got[~inside])) and got[60] == pytest.approx(4.0)


def test_object_behind_the_seam() -> None:
    """A full 360-degree fan starting at 170 deg: a box straddling 180 deg is seen on both ends."""
    beams = fan(170.0, 1.0, 360)
    got = cast_segments(np.zeros(2), beams, polygon_edges(box_corners((-4.0, 0.0), (1.0, 2.0), 0)))
    assert got[10] == pytest.approx(3.5)  # beam 10 points at 180 deg
    assert got[9] == pytest.approx(3.5 / math.cos(math.radians(1)))
    assert got[11] == pytest.approx(3.5 / math.cos(math.radians(1)))
    assert np.isinf(got[200])


def test_origin_inside_a_box_sees_through_it() -> None:
    beams = fan(0.0, 90.0, 4)
    box = polygon_edges(box_corners((0.0, 0.0), (2.0, 2.0), 0.3))
    assert np.all(np.isinf(cast_segments(np.zeros(2), beams, box)))


def test_presets() -> None:
    lms = Lidar.from_config(LidarConfig.model_validate({}))
    g = lms.geometry
    assert g.num_beams == 1081 and lms.rate_hz == 50.0 and lms.noise_sigma == 0.012
    assert math.degrees(g.angle_min) == pytest.approx(-135.0)
    assert math.degrees(g.angles[-1]) == pytest.approx(135.0)
    assert (g.range_min, g.range_max) == (0.5, 20.0)
    urg = Lidar.from_config(LidarConfig.model_validate({"model": "urg04lx"}))
    gu = urg.geometry
    assert gu.num_beams == 682 and urg.rate_hz == 10.0
    assert (gu.range_min, gu.range_max) == (0.02, 5.6)
    span = math.degrees(gu.angles[-1] - gu.angles[0])
    assert span == pytest.approx(681 * 360 / 1024) and 239 < span < 240
    assert gu.angles[0] == pytest.approx(-gu.angles[-1])
    custom = LidarConfig.model_validate({"model": "lms100", "range_max": 8.0, "latency": 0.072})
    assert custom.range_max == 8.0 and custom.num_beams == 1081 and custom.latency == 0.072


def _room_lidar(**lidar: object) -> tuple[Lidar, object]:
    sc = load_scenario(room_scenario(lidar={"model": "lms100", **lidar}))
    return Lidar.from_config(sc.config.lidar), sc.world()


def test_noise_statistics_against_walls() -> None:
    """Robot at (2, 3) facing +x in the 8 x 6 room: residuals are N(0, 0.012²)."""
    lidar, world = _room_lidar()
    rng = np.random.default_rng(0)
    pose = np.array([2.0, 3.0, 0.0])
    true = lidar.true_ranges(world, world.shapes_at(0.0), pose)
    a = lidar.geometry.angles
    c, s = np.cos(a), np.sin(a)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, 6.0 / c, np.where(c < 0, -2.0 / c, np.inf))
        ty = np.where(s > 0, 3.0 / s, np.where(s < 0, -3.0 / s, np.inf))
    np.testing.assert_allclose(true, np.minimum(tx, ty), atol=1e-9)
    residuals = np.stack([lidar.measure(true, rng) - true for _ in range(40)]).ravel()
    n = residuals.size
    assert abs(residuals.mean()) < 4 * 0.012 / math.sqrt(n)
    assert residuals.std() == pytest.approx(0.012, rel=0.02)


def test_rep117_limits() -> None:
    """Walls beyond range_max give +inf; an object nearer than range_min gives -inf."""
    lidar, world = _room_lidar(range_max=4.0, noise_sigma=0.0)
    pose = np.array([2.0, 3.0, 0.0])
    near = polygon_edges(box_corners((2.3, 3.0), (0.1, 0.4), 0.0))
    shapes = Shapes(near, np.zeros((0, 3)))
    ranges = lidar.measure(lidar.true_ranges(world, shapes, pose), np.random.default_rng(1))
    status = range_status(ranges, lidar.geometry)
    forward = lidar.geometry.num_beams // 2
    assert ranges[forward] == -np.inf and status[forward] == TOO_CLOSE
    backward = 0  # -135 deg: the wall at x = 0 is 2 / cos(45 deg) = 2.83 m away
    assert ranges[backward] == pytest.approx(2.0 * math.sqrt(2), abs=1e-5)
    assert status[backward] == RETURN
    left = forward + 360  # +90 deg: wall 3 m away, seen
    assert ranges[left] == pytest.approx(3.0, abs=1e-5)
    # 45 deg, past the near box: the walls are 3 / sin 45 = 4.24 m and 8.49 m away, > range_max
    beam_45deg = forward + 180
    assert ranges[beam_45deg] == np.inf and status[beam_45deg] == MAX_RANGE


def test_objects_below_the_scan_plane_are_invisible() -> None:
    doc = room_scenario(
        objects=[
            {"id": "low", "kind": "box", "center": [4.0, 3.0], "size": [0.4, 0.4], "height": 0.2},
            {"id": "tall", "kind": "box", "center": [4.0, 4.0], "size": [0.4, 0.4]},
        ],
        lidar={"model": "lms100", "noise_sigma": 0.0, "mount": {"height": 0.3}},
    )
    sc = load_scenario(doc)
    world, lidar = sc.world(), Lidar.from_config(sc.config.lidar)
    scan = lidar.scan(world, 0.0, np.array([2.0, 3.0, 0.0]), np.random.default_rng(0))
    forward = lidar.geometry.num_beams // 2
    assert scan.ranges[forward] == pytest.approx(6.0, abs=1e-5)  # the far wall, not the low box
    toward_tall = forward + round(math.degrees(math.atan2(1.0, 2.0)) / 0.25)
    a = lidar.geometry.angles[toward_tall]
    assert scan.ranges[toward_tall] == pytest.approx(1.8 / math.cos(a), abs=1e-4)
