"""Collision geometry of URDF links and its exact bounds in any frame.

Shapes follow the URDF ``<geometry>`` element: a :class:`Box` is centred on its frame, a
:class:`Cylinder` is centred with its axis along the frame's z axis, a :class:`Sphere` is centred,
and a :class:`Mesh` holds the convex-hull vertices of its mesh file (already multiplied by the URDF
``scale``). A :class:`Collision` places a shape in its link frame (``origin = T_link_geometry``).

Bounds are exact: a box's extent along a unit direction ``e`` is ``sum_i |e . R[:, i]| * size_i /
2``, a cylinder's is ``|e . a| * length / 2 + radius * sqrt(1 - (e . a)^2)`` for its axis ``a``, a
sphere's is its radius, and a mesh's comes from its transformed hull vertices.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from mapyard.errors import RobotModelError
from mapyard.geometry.transforms import F64, transform_points

OUTLINE_SIDES = 64
"""Sides of the circumscribed polygons that stand for circles in footprint outlines."""


def _frozen(array: ArrayLike, shape: tuple[int, ...], what: str) -> F64:
    out = np.array(array, dtype=np.float64)
    if out.shape != shape:
        raise RobotModelError(f"{what} must have shape {shape}, got {out.shape}")
    if not np.all(np.isfinite(out)):
        raise RobotModelError(f"{what} must be finite, got {out.tolist()}")
    out.flags.writeable = False
    return out


def frozen_transform(transform: ArrayLike, what: str) -> F64:
    """Check a rigid (4, 4) transform (finite, proper rotation, last row 0 0 0 1); copy it."""
    t = _frozen(transform, (4, 4), what)
    r = t[:3, :3]
    if not np.allclose(t[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise RobotModelError(f"{what}: last row must be 0 0 0 1, got {t[3].tolist()}")
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0.0:
        raise RobotModelError(f"{what}: the rotation part is not a proper rotation matrix")
    return t


def _nonnegative(value: float, what: str) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0.0:
        raise RobotModelError(f"{what} must be a finite number >= 0, got {value!r}")
    return v


@dataclass(frozen=True, slots=True)
class Box:
    """Axis-aligned box centred on its frame; ``size`` (3,) float64 edge lengths in metres."""

    size: F64

    def __post_init__(self) -> None:
        size = _frozen(self.size, (3,), "box size")
        if np.any(size < 0.0):
            raise RobotModelError(f"box size must be >= 0 in every axis, got {size.tolist()}")
        object.__setattr__(self, "size", size)


@dataclass(frozen=True, slots=True)
class Cylinder:
    """Cylinder centred on its frame, axis along z; ``radius`` and ``length`` in metres."""

    radius: float
    length: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _nonnegative(self.radius, "cylinder radius"))
        object.__setattr__(self, "length", _nonnegative(self.length, "cylinder length"))


@dataclass(frozen=True, slots=True)
class Sphere:
    """Sphere centred on its frame; ``radius`` in metres."""

    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _nonnegative(self.radius, "sphere radius"))


@dataclass(frozen=True, slots=True)
class Mesh:
    """A mesh file reference.

    Attributes:
        filename: the URDF ``filename`` (usually a ``package://`` URI).
        scale: (3,) float64 scale factors applied to the file's vertices.
        points: (K, 3) float64 convex-hull vertices of the scaled mesh in the geometry frame
        (metres), or
            ``None`` when the file was not found (the model lists it in ``unresolved_meshes``).
    """

    filename: str
    scale: F64 = field(default_factory=lambda: np.ones(3))
    points: F64 | None = None

    def __post_init__(self) -> None:
        if not self.filename:
            raise RobotModelError("mesh filename must not be empty")
        object.__setattr__(self, "scale", _frozen(self.scale, (3,), "mesh scale"))
        if self.points is not None:
            pts = np.array(self.points, dtype=np.float64)
            if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
                raise RobotModelError(f"mesh points must have shape (K>0, 3), got {pts.shape}")
            object.__setattr__(self, "points", _frozen(pts, pts.shape, "mesh points"))

    @property
    def resolved(self) -> bool:
        """Whether the mesh vertices are known."""
        return self.points is not None


Shape = Box | Cylinder | Sphere | Mesh


@dataclass(frozen=True, slots=True)
class Collision:
    """One ``<collision>`` element: ``shape`` placed at ``origin`` = (4, 4) ``T_link_geometry``."""

    shape: Shape
    origin: F64 = field(default_factory=lambda: np.eye(4))
    name: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", frozen_transform(self.origin, "collision origin"))


def shape_bounds(shape: Shape, transform: ArrayLike) -> tuple[F64, F64] | None:
    """Exact axis-aligned bounds of ``shape`` placed by ``transform`` (T_frame_geometry).

    Returns:
        ``(lower, upper)``, two (3,) float64 arrays in metres in the target frame, or ``None`` for
        an unresolved mesh.
    """
    t = np.asarray(transform, dtype=np.float64)
    r, c = t[:3, :3], t[:3, 3]
    if isinstance(shape, Box):
        half = np.abs(r) @ (shape.size / 2.0)
    elif isinstance(shape, Cylinder):
        a = r[:, 2]
        half = np.abs(a) * shape.length / 2.0 + shape.radius * np.sqrt(
            np.clip(1.0 - a * a, 0.0, 1.0)
        )
    elif isinstance(shape, Sphere):
        half = np.full(3, shape.radius)
    else:
        if shape.points is None:
            return None
        pts = transform_points(t, shape.points)
        return pts.min(axis=0), pts.max(axis=0)
    return c - half, c + half


def _circle(radius: float, sides: int) -> F64:
    """(sides, 2) vertices of the regular polygon circumscribing a circle of ``radius``."""
    angles = np.arange(sides) * (2.0 * np.pi / sides)
    rho = radius / np.cos(np.pi / sides)
    return np.column_stack([rho * np.cos(angles), rho * np.sin(angles)])


def shape_outline(shape: Shape, transform: ArrayLike, sides: int = OUTLINE_SIDES) -> F64 | None:
    """Points whose xy projection has a convex hull containing the xy projection of ``shape``.

    ``shape`` is placed by ``transform`` (T_frame_geometry); "xy" is the target frame's plane. Exact
    for boxes and meshes (their corners / hull vertices); circles of cylinders and spheres are
    replaced by circumscribed ``sides``-gons, so radii grow by at most ``1 / cos(pi / sides) - 1``
    (0.12 % for 64).

    Returns:
        (K, 3) float64 points in the target frame, or ``None`` for an unresolved mesh.
    """
    t = np.asarray(transform, dtype=np.float64)
    if isinstance(shape, Box):
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return transform_points(t, signs * (shape.size / 2.0))
    if isinstance(shape, Cylinder):
        ring = _circle(shape.radius, sides)
        half = shape.length / 2.0
        local = np.vstack([np.column_stack([ring, np.full(sides, z)]) for z in (-half, half)])
        return transform_points(t, local)
    if isinstance(shape, Sphere):
        # The projection of a sphere onto the target frame's xy plane is a disc about its centre.
        ring = _circle(shape.radius, sides)
        return t[:3, 3] + np.column_stack([ring, np.zeros(sides)])
    if shape.points is None:
        return None
    return transform_points(t, shape.points)
