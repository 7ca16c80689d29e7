"""Height band, footprint and floor: exact shape bounds checked by hand and against sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.transform import Rotation

from mapyard.errors import RobotModelError
from mapyard.robot import Box, Cylinder, Sphere, parse_urdf
from mapyard.robot.collision import shape_bounds, shape_outline
from tests.robot.helpers import box, cylinder, joint, link, robot, sphere

QUARTER = math.pi / 4


def test_band_of_rotated_box_cylinder_and_sphere_by_hand() -> None:
    urdf = robot(
        # A 1 x 2 x 3 box rolled 90 degrees: its 2 m edge now stands upright, z in [-1, 1].
        link("base_link", box((1, 2, 3), rpy=(math.pi / 2, 0, 0))),
        # Cylinder r 0.5, length 2, pitched 45 degrees at z = 3: half extent 0.7071 * (1 + 0.5).
        link("arm", cylinder(0.5, 2.0, xyz=(0, 0, 3), rpy=(0, QUARTER, 0))),
        link("head", sphere(0.3, xyz=(0, 0, 5))),
        joint("a", "fixed", "base_link", "arm"),
        joint("h", "fixed", "base_link", "head"),
    )
    model = parse_urdf(urdf)
    assert model.height_band() == pytest.approx((-1.0, 5.3))
    lo, hi = shape_bounds(Cylinder(0.5, 2.0), _pose((0, QUARTER, 0), (0, 0, 3)))  # type: ignore[misc]
    assert hi[2] - 3 == pytest.approx(math.sqrt(0.5) * 1.5)
    assert lo[2] - 3 == pytest.approx(-math.sqrt(0.5) * 1.5)
    assert model.floor_rule == "lowest point"
    assert model.floor_height == pytest.approx(-1.0)


def test_footprint_of_a_box() -> None:
    model = parse_urdf(robot(link("base_link", box((2, 1, 0.5), xyz=(0, 0, 0.25)))))
    polygon = model.footprint_polygon
    assert {tuple(p) for p in polygon.round(12)} == {(-1, -0.5), (-1, 0.5), (1, -0.5), (1, 0.5)}
    x, y = polygon.T
    signed_area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert signed_area == pytest.approx(2.0)  # counter-clockwise, 2 m x 1 m
    assert model.footprint_radius == pytest.approx(math.hypot(1, 0.5))


def test_footprint_of_an_upright_cylinder_is_conservative_and_tight() -> None:
    model = parse_urdf(robot(link("base_link", cylinder(0.3, 1.0, xyz=(0.1, 0, 0.5)))))
    assert 0.4 <= model.footprint_radius <= 0.1 + 0.3 / math.cos(math.pi / 64) + 1e-12
    polygon = model.footprint_polygon
    assert len(polygon) == 64
    centre_distances = np.hypot(polygon[:, 0] - 0.1, polygon[:, 1])
    assert np.all(centre_distances >= 0.3)


def test_floor_is_zero_for_a_footprint_root_and_can_be_given() -> None:
    urdf = robot(
        link("base_footprint"),
        link("base_laser", box((0.1, 0.1, 0.1)), kind="laser"),
        joint("j", "fixed", "base_footprint", "base_laser", xyz=(0.2, 0, 0.3)),
    )
    model = parse_urdf(urdf)
    assert (model.floor_rule, model.floor_height) == ("footprint frame", 0.0)
    assert model.laser_height_above_floor() == pytest.approx(0.3)
    lifted = parse_urdf(urdf, floor=-0.1)
    assert lifted.floor_rule == "given"
    assert lifted.laser_height_above_floor("base_laser") == pytest.approx(0.4)


def test_no_collision_geometry_is_an_error_not_an_empty_band() -> None:
    model = parse_urdf(robot(link("base_link")))
    with pytest.raises(RobotModelError, match="no collision geometry"):
        model.height_band()
    with pytest.raises(RobotModelError, match="no collision geometry"):
        _ = model.footprint_polygon


def _pose(rpy: tuple[float, float, float], xyz: tuple[float, float, float]) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    t[:3, 3] = xyz
    return t


def _surface_samples(shape: Box | Cylinder | Sphere, pose: np.ndarray, n: int = 400) -> np.ndarray:
    """Points on the shape's surface in its own frame (including the extreme points along the axes
    of the frame that ``pose`` maps into), written independently of mapyard."""
    rng = np.random.default_rng(1)
    if isinstance(shape, Box):
        half = shape.size / 2
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * half
        return np.vstack([corners, rng.uniform(-1, 1, (n, 3)) * half])
    theta = np.linspace(0, 2 * np.pi, n, endpoint=False)
    if isinstance(shape, Cylinder):
        ring = np.column_stack([np.cos(theta), np.sin(theta)]) * shape.radius
        return np.vstack(
            [np.column_stack([ring, np.full(n, z)]) for z in (-shape.length / 2, shape.length / 2)]
        )
    directions = rng.normal(size=(n, 3))
    poles = np.vstack([pose[:3, :3], -pose[:3, :3]])  # rows of R: target axes in the local frame
    directions = np.vstack([directions / np.linalg.norm(directions, axis=1, keepdims=True), poles])
    return shape.radius * directions


shapes = st.one_of(
    st.builds(lambda a, b, c: Box(np.array([a, b, c])), *[st.floats(0, 2)] * 3),
    st.builds(Cylinder, st.floats(0, 1), st.floats(0, 2)),
    st.builds(Sphere, st.floats(0, 1)),
)
solid_shapes = st.one_of(
    st.builds(lambda a, b, c: Box(np.array([a, b, c])), *[st.floats(0.01, 2)] * 3),
    st.builds(Cylinder, st.floats(0.01, 1), st.floats(0.01, 2)),
    st.builds(Sphere, st.floats(0.01, 1)),
)
rpys = st.tuples(*[st.floats(-math.pi, math.pi)] * 3)
xyzs = st.tuples(*[st.floats(-3, 3)] * 3)


@settings(database=None, max_examples=150)
@given(shapes, rpys, xyzs)
def test_exact_bounds_contain_surface_samples_and_are_tight(shape, rpy, xyz) -> None:  # type: ignore[no-untyped-def]
    pose = _pose(rpy, xyz)
    bounds = shape_bounds(shape, pose)
    assert bounds is not None
    lo, hi = bounds
    samples = _surface_samples(shape, pose) @ pose[:3, :3].T + pose[:3, 3]
    assert np.all(samples >= lo - 1e-9) and np.all(samples <= hi + 1e-9)
    size = np.max(np.abs(hi - lo)) + 1e-9
    # 400 samples of a circle reach its extremes within r * (1 - cos(pi / 400)) ~ 3e-5 r.
    np.testing.assert_allclose(samples.min(axis=0), lo, atol=1e-4 * size + 1e-9)
    np.testing.assert_allclose(samples.max(axis=0), hi, atol=1e-4 * size + 1e-9)


@settings(database=None, max_examples=100)
@given(solid_shapes, rpys, xyzs)
def test_outline_covers_the_shape_projection(shape, rpy, xyz) -> None:  # type: ignore[no-untyped-def]
    pose = _pose(rpy, xyz)
    outline = shape_outline(shape, pose)
    assert outline is not None
    samples = (_surface_samples(shape, pose) @ pose[:3, :3].T + pose[:3, 3])[:, :2]
    try:
        hull = ConvexHull(outline[:, :2])
    except QhullError:
        assume(False)  # seen edge-on, a thin shape has no area to cover
        return
    # Facet equations: normal . p + offset <= 0 inside.
    distances = samples @ hull.equations[:, :2].T + hull.equations[:, 2]
    assert np.all(distances <= 1e-9)
