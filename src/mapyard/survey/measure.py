"""Stage 4, measurement: the area, centroid, oriented box, outline and seen sides of one cluster.

Three estimators are computed for every area, one of them reported as ``area_m2``
(``MeasureConfig.estimator``):

* ``cells``: occupied cells times the cell area. A 2D LiDAR sees only an object's outline, so
  this measures a band of cells along the seen faces, not the floor the object covers.
* ``thesis``: the thesis's estimator. The cluster's cells with their interior filled
  (``scipy.ndimage.binary_fill_holes``: only a closed outline has an interior), each weighted by
  ``X = 1 / max(7 - CONV, 1)``, CONV the number of occupied cells among its 8 neighbours (the
  3 x 3 convolution without the centre): an inner cell counts 1, a cell on a straight edge
  (CONV 5) 1/2, a convex corner (CONV 3) 1/4, i.e. a cell's share of the area inside a boundary
  through the cell centres.
* ``fit`` (default): shapes fitted to the raw end points (``fitting``), the one with the smallest
  RMS distance chosen among a rectangle (boxes, pallets), a circle (drums; preferred only below
  0.85 times the rectangle's RMS and with a radius up to ``MAX_RADIUS``), else the convex hull.

What ``fit`` assumes, stated per area in ``assumption``: an object's footprint is the shape whose
outline passes through the seen end points, and a side no beam reached ends where the seen faces
end. With two sides or more seen, both dimensions are measured. With one side seen (a segment),
the depth is unknown: if the side's length matches a side of a ``catalogue`` class within
``catalogue_tolerance``, the object is taken to be of that class: its footprint, centred on the
seen side and extending away from the laser (confidence 0.5); else the area is the band the
points occupy, a lower bound (confidence 0.15, ``depth_known`` false).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from mapyard.survey import fitting as fit
from mapyard.survey.config import Footprint, MeasureConfig

F64 = NDArray[np.float64]
MAX_RADIUS = 1.0  # m: larger "circles" are straight faces
CIRCLE_ADVANTAGE = 0.85  # a circle must beat the rectangle's RMS by this factor
NEIGHBOURS = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]])


@dataclass(frozen=True, slots=True)
class Side:
    """One side of a measured outline (a rectangle side, a circle quadrant).

    Attributes:
        start, end: (2,) float64 metres, counter-clockwise around the outline.
        coverage: share of its length with end points seen from outside it (0..1).
        seen: coverage at or above ``MeasureConfig.side_coverage``.
    """

    start: F64
    end: F64
    coverage: float
    seen: bool


@dataclass(frozen=True, slots=True)
class Measurement:
    """What was measured of one occupied area (map frame, metres, m²).

    Attributes:
        area: the configured estimator's area. fit_area, thesis_area, cells_area: all three.
        shape: ``rectangle``, ``circle``, ``hull`` or ``segment`` (one side, depth unknown).
        centroid: (2,) float64 of the outline.
        box: the oriented bounding box of the outline.
        outline: (K, 2) float64 counter-clockwise polygon.
        sides: the outline's sides with their coverage; sides_seen: how many were seen.
        confidence: 0..1, grows with the sides seen (see the module docstring).
        depth_known: False when one side was seen and no catalogue class matched.
        assumption: what the estimate assumes, in words.
        rms: RMS distance of the end points to the outline, metres.
        n_cells, n_points: evidence used.
    """

    area: float
    fit_area: float
    thesis_area: float
    cells_area: float
    shape: str
    centroid: F64
    box: fit.Rectangle
    outline: F64
    sides: tuple[Side, ...]
    sides_seen: int
    confidence: float
    depth_known: bool
    assumption: str
    rms: float
    n_cells: int
    n_points: int


def thesis_area(cells: NDArray[np.int64], width: int, resolution: float) -> float:
    """The thesis's weighted-cell area of flat cells ``row * width + col``, m²."""
    if len(cells) == 0:
        return 0.0
    col, row = cells % width, cells // width
    mask = np.zeros((row.max() - row.min() + 3, col.max() - col.min() + 3), bool)
    mask[row - row.min() + 1, col - col.min() + 1] = True
    filled = ndimage.binary_fill_holes(mask)
    conv = ndimage.convolve(filled.astype(np.int64), NEIGHBOURS, mode="constant", cval=0)
    weights = 1.0 / np.maximum(7 - conv[filled], 1)
    return float(weights.sum() * resolution * resolution)


def _support(
    points: F64, origins: F64, a: F64, b: F64, config: MeasureConfig, bin_size: float
) -> float:
    """Share of the segment a -> b (outward normal on its right) covered by end points within
    ``side_tolerance`` of it that were seen from outside it."""
    length = float(np.hypot(*(b - a)))
    if length < 1e-9 or len(points) == 0:
        return 0.0
    t = (b - a) / length
    normal = np.array([t[1], -t[0]])
    d = points - a
    along, off = d @ t, d @ normal
    outside = (points - origins) @ normal < 0.0
    near = (np.abs(off) <= config.side_tolerance) & (along >= 0) & (along <= length) & outside
    bins = max(1, math.ceil(length / bin_size))
    hit = np.unique(np.minimum((along[near] / length * bins).astype(np.int64), bins - 1))
    return len(hit) / bins


def _sides(
    outline: F64, points: F64, origins: F64, config: MeasureConfig, bin_size: float
) -> tuple[Side, ...]:
    out = []
    for a, b in zip(outline, np.roll(outline, -1, axis=0), strict=True):
        c = _support(points, origins, a, b, config, bin_size)
        out.append(Side(a.copy(), b.copy(), c, c >= config.side_coverage))
    return tuple(out)


def _circle_sides(
    centre: F64, radius: float, points: F64, origins: F64, config: MeasureConfig
) -> tuple[Side, ...]:
    """Four quadrant arcs (map-frame quadrants) with the share of 5-degree sectors seen."""
    d = points - centre
    ang = np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * math.pi)
    near = np.abs(np.hypot(d[:, 0], d[:, 1]) - radius) <= config.side_tolerance
    near &= np.einsum("ij,ij->i", points - origins, d) < 0.0
    sectors = np.unique((ang[near] / math.radians(5.0)).astype(np.int64) % 72)
    out = []
    for q in range(4):
        cov = float(np.count_nonzero((sectors >= 18 * q) & (sectors < 18 * (q + 1))) / 18)
        a0, a1 = q * math.pi / 2, (q + 1) * math.pi / 2
        start = centre + radius * np.array([math.cos(a0), math.sin(a0)])
        end = centre + radius * np.array([math.cos(a1), math.sin(a1)])
        out.append(Side(start, end, cov, cov >= config.side_coverage))
    return tuple(out)


def _catalogue_depth(length: float, config: MeasureConfig) -> tuple[Footprint, float, float] | None:
    """The catalogue class whose side matches ``length`` best (within tolerance): the class,
    that side and its other side, metres."""
    best: tuple[float, Footprint, float, float] | None = None
    for item in config.catalogue:
        if item.size is None:
            continue
        for side, other in ((item.size[0], item.size[1]), (item.size[1], item.size[0])):
            rel = abs(length - side) / side
            if rel <= config.catalogue_tolerance and (best is None or rel < best[0]):
                best = (rel, item, side, other)
    return None if best is None else (best[1], best[2], best[3])


def _rms(d: F64, w: F64) -> float:
    return float(np.sqrt(np.average(d * d, weights=w))) if len(d) else math.inf


def _rectangle(
    rect: fit.Rectangle, points: F64, origins: F64, config: MeasureConfig, bin_size: float
) -> tuple[fit.Rectangle, str, tuple[Side, ...], float, bool, str]:
    """The rectangle (with the one-side prior applied), shape, sides, confidence, depth_known,
    assumption."""
    sides = _sides(rect.corners(), points, origins, config, bin_size)
    seen = [i for i, s in enumerate(sides) if s.seen]
    if len(seen) >= 2:
        quality = float(np.mean([sides[i].coverage for i in seen]))
        confidence = min(1.0, 0.6 + 0.1 * len(seen)) * quality
        text = f"{len(seen)} sides seen; unseen sides end where the seen faces end"
        return rect, "rectangle", sides, confidence, True, text
    side = seen[0] if seen else int(np.argmax([s.coverage for s in sides]))
    a, b = sides[side].start, sides[side].end
    length = float(np.hypot(*(b - a)))
    match = _catalogue_depth(length, config)
    if match is None:
        text = (
            f"one side seen ({length:.3f} m), depth unknown: the area is the band of the points, "
            "a lower bound"
        )
        return rect, "segment", sides, 0.15, False, text
    item, seen_side, depth = match
    t = (b - a) / max(length, 1e-12)
    outward = np.array([t[1], -t[0]])
    centre = 0.5 * (a + b) - 0.5 * depth * outward
    size = np.array([seen_side, depth] if side % 2 == 0 else [depth, seen_side])
    prior = fit.Rectangle(np.asarray(centre), size, rect.yaw)
    sides = _sides(prior.corners(), points, origins, config, bin_size)
    text = (
        f"one side seen ({length:.3f} m): the footprint of catalogue class {item.name!r} "
        f"({seen_side:g} x {depth:g} m), centred on the seen side"
    )
    return prior, "rectangle", sides, 0.5, True, text


def _circle_ok(centre: F64, radius: float, points: F64, origins: F64) -> bool:
    """A plausible circle: not a straight face in disguise, its centre behind the points."""
    if not (math.isfinite(radius) and 0.0 < radius <= MAX_RADIUS):
        return False
    behind = np.einsum("ij,ij->i", centre - points, points - origins)
    return bool(np.mean(behind > 0.0) > 0.5)


def measure(
    cells: NDArray[np.int64],
    points: F64,
    origins: F64,
    weights: F64,
    *,
    width: int,
    resolution: float,
    config: MeasureConfig,
) -> Measurement:
    """Measure one cluster.

    Args:
        cells: (n,) flat cell indices ``row * width + col`` of the cluster.
        points: (P, 2) raw end points of those cells, map frame, metres.
        origins: (P, 2) laser positions each point was seen from.
        weights: (P,) hits each point stands for (``ChangeGrid.points``).
        width: cells per row of the grid. resolution: cell edge, metres.
        config: estimator settings.
    """
    cells_area = len(cells) * resolution * resolution
    thesis = thesis_area(cells, width, resolution)
    bin_size = max(0.5 * resolution, 0.02)
    n_points = len(points)
    if n_points > config.max_fit_points:  # evenly thinned: the weights keep their meaning
        keep = np.linspace(0, n_points - 1, config.max_fit_points).astype(np.int64)
        points, origins, weights = points[keep], origins[keep], weights[keep]
    f = _fitted(points, origins, weights, config, bin_size)
    if f.shape == "circle":
        fit_area = math.pi * 0.25 * f.box.size[0] ** 2  # the circle, not its 64-gon
    else:
        fit_area = fit.polygon_area(f.outline) if f.shape != "segment" else f.box.area
    area = {"fit": fit_area, "thesis": thesis, "cells": cells_area}[config.estimator]
    return Measurement(
        area=float(area),
        fit_area=float(fit_area),
        thesis_area=thesis,
        cells_area=cells_area,
        shape=f.shape,
        centroid=fit.polygon_centroid(f.outline),
        box=f.box,
        outline=f.outline,
        sides=f.sides,
        sides_seen=sum(s.seen for s in f.sides),
        confidence=float(f.confidence),
        depth_known=f.depth_known,
        assumption=f.assumption,
        rms=f.rms,
        n_cells=len(cells),
        n_points=n_points,
    )


@dataclass(frozen=True, slots=True)
class _Fit:
    shape: str
    outline: F64
    box: fit.Rectangle
    sides: tuple[Side, ...]
    confidence: float
    depth_known: bool
    assumption: str
    rms: float


def _fitted(points: F64, origins: F64, w: F64, config: MeasureConfig, bin_size: float) -> _Fit:
    """The best of the configured shapes (module docstring), else the convex hull."""
    if len(points) < 3 or np.ptp(points, axis=0).max() < 1e-6:
        lo, hi = (points.min(axis=0), points.max(axis=0)) if len(points) else (np.zeros(2),) * 2
        box = fit.Rectangle(0.5 * (lo + hi), hi - lo, 0.0)
        return _Fit("segment", box.corners(), box, (), 0.0, False, "fewer than 3 points", math.inf)
    rect = fit.fit_rectangle(points, w, origins)
    rms_rect = _rms(fit.rectangle_distances(rect, points), w)
    if "rectangle" not in config.shapes:
        rms_rect = math.inf
    if "circle" in config.shapes:
        circle = _circle(points, origins, w, config, CIRCLE_ADVANTAGE * rms_rect)
        if circle is not None:
            return circle
    if rms_rect <= config.hull_rms:
        rect, shape, sides, conf, known, text = _rectangle(rect, points, origins, config, bin_size)
        return _Fit(shape, rect.corners(), rect, sides, conf, known, text, rms_rect)
    hull = fit.convex_hull(points)
    box = fit.min_area_rectangle(hull)
    sides = _sides(box.corners(), points, origins, config, bin_size)
    text = "no rectangle or circle fits: the convex hull of the seen points, a lower bound"
    return _Fit(
        "hull", hull, box, sides, 0.3, False, text, _rms(fit.rectangle_distances(box, points), w)
    )


def _circle(points: F64, origins: F64, w: F64, config: MeasureConfig, beat: float) -> _Fit | None:
    """The circle fit if it is plausible, fits within ``hull_rms`` and below ``beat`` RMS."""
    try:
        centre, radius = fit.fit_circle(points, w)
    except ValueError:
        return None
    rms = _rms(np.hypot(*(points - centre).T) - radius, w)
    if not (_circle_ok(centre, radius, points, origins) and rms < beat and rms <= config.hull_rms):
        return None
    sides = _circle_sides(centre, radius, points, origins, config)
    arc = float(np.mean([s.coverage for s in sides]))
    box = fit.Rectangle(centre, np.array([2 * radius, 2 * radius]), 0.0)
    text = f"a circle through the seen arc ({360 * arc:.0f} degrees)"
    conf = min(1.0, 0.3 + 1.4 * arc)
    return _Fit("circle", fit.circle_polygon(centre, radius), box, sides, conf, True, text, rms)
