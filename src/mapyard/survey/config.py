"""Survey settings as one validated model per stage (a CLI run writes the resolved model beside its
outputs).

Defaults were chosen on the *tuning* seeds 1000-1009 of the shipped scenarios (never on the seeds
an evaluation reports, 1-20 by default); ``mapyard eval-survey`` re-measures them.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from mapyard.errors import ParameterError

Probability = Annotated[float, Field(gt=0.0, lt=1.0)]
Metres = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
Point = tuple[
    Annotated[float, Field(allow_inf_nan=False)], Annotated[float, Field(allow_inf_nan=False)]
]


def logit(p: float) -> float:
    """Log-odds ``ln(p / (1 - p))`` of a probability."""
    return math.log(p / (1.0 - p))


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class ReferenceConfig(_Model):
    """Stage 1: what the base map already explains.

    Attributes:
        margin: dilation of the base map's occupied cells, metres; None: twice the map's resolution
            (the thesis's choice). End points within it, or in cells the base map never saw
            (unknown, -1) or outside the map, are not candidates.
        occupied_threshold: map value (0..100) from which a base map cell is occupied (map_server's
            ``occupied_thresh`` 0.65).
    """

    margin: float | None = Field(default=None, ge=0.0, allow_inf_nan=False)
    occupied_threshold: int = Field(default=65, ge=1, le=100)


class EvidenceConfig(_Model):
    """Stage 2: the probabilistic change grid.

    A cell holds evidence from its first candidate hit on (log-odds 0 before it): each scan moves
    it once, ``+logit(prob_hit)`` if a candidate ends in it, else ``+logit(prob_miss)`` if a beam
    passes through it, clamped to ``[logit(clamp_min), logit(clamp_max)]``; below
    ``logit(forget_below)`` it is forgotten (back to the prior, its end points dropped).

    With the defaults a fresh cell is occupied after 2 hits in a row (0.85 + 0.85 >= 1.39), a
    saturated one (3.51) is clear after 6 misses (0.12 s of an LMS100 at 50 Hz) and forgotten after
    9. What stays is separated from what passes by time, not by count: an area is confirmed once
    one of its cells has stayed occupied with hits for ``TrackingConfig.min_dwell`` seconds.

    Attributes:
        prob_hit, prob_miss: inverse sensor model (OctoMap's 0.7 and 0.4).
        clamp_min, clamp_max: probability bounds (OctoMap's 0.1192 and 0.971).
        occupied: probability at or above which a cell is occupied.
        forget_below: probability below which a cell is forgotten.
        points_per_cell: raw end points kept per cell (the most recent ones), for shape fitting;
            their mean is the cell's *evidence point*.
        miss_radius: half-length of a cell's surface element, or radius of its evidence point
            without a consistent direction, metres.
        miss_behind: a miss must reach this far beyond the evidence, metres (about 2.5 times the
            range noise, so noise does not clear a surface).
        miss_min_angle: a beam must cross a surface element at more than this, degrees (beams
            running alongside a face never clear it). Chosen on the tuning seeds: 5 degrees keeps
            the thesis objects' faces as well as 10 or 15 do, and unlike them lets the beams of a
            robot that has driven on clear the trace of a person who stood and left.
        tangent_baseline: a candidate's surface direction comes from the end points of the beams
            this far either side of it, metres (at least 3 beams).
        tangent_consistency: resultant length (0..1) of a cell's mean axial surface direction
            from which the cell counts as a surface element.
        tangent_rate: weight of each new direction sample in that running mean.
        clear_max_range: let max-range beams (no return) clear up to the laser's ``range_max``.
        dwell_gap: a cell's dwell restarts after a gap between hits longer than this, seconds.
    """

    prob_hit: float = Field(default=0.7, gt=0.5, lt=1.0)
    prob_miss: float = Field(default=0.4, gt=0.0, lt=0.5)
    clamp_min: Probability = 0.1192
    clamp_max: Probability = 0.971
    occupied: Probability = 0.8
    forget_below: Probability = 0.5
    points_per_cell: int = Field(default=32, ge=1, le=1024)
    miss_radius: Metres = 0.02
    miss_behind: float = Field(default=0.03, ge=0.0, allow_inf_nan=False)
    miss_min_angle: float = Field(default=5.0, ge=0.0, lt=90.0)
    tangent_baseline: Metres = 0.04
    tangent_consistency: float = Field(default=0.5, ge=0.0, le=1.0)
    tangent_rate: float = Field(default=0.0625, gt=0.0, le=1.0)
    clear_max_range: bool = True
    dwell_gap: float = Field(default=2.0, gt=0.0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _ordered(self) -> EvidenceConfig:
        if not self.clamp_min <= self.forget_below < self.occupied <= self.clamp_max:
            raise ValueError(
                "need clamp_min <= forget_below < occupied <= clamp_max, got "
                f"{self.clamp_min}, {self.forget_below}, {self.occupied}, {self.clamp_max}"
            )
        return self

    @property
    def miss_test(self) -> tuple[float, float, float, float, float, float]:
        """``(radius, behind, sin(min angle), consistency, rate, dwell_gap)`` for the kernel."""
        return (
            self.miss_radius,
            self.miss_behind,
            math.sin(math.radians(self.miss_min_angle)),
            self.tangent_consistency,
            self.tangent_rate,
            self.dwell_gap,
        )

    @property
    def log_odds(self) -> tuple[float, float, float, float, float, float]:
        """``(hit, miss, clamp_min, clamp_max, occupied, forget)`` as log-odds."""
        return (
            logit(self.prob_hit),
            logit(self.prob_miss),
            logit(self.clamp_min),
            logit(self.clamp_max),
            logit(self.occupied),
            logit(self.forget_below),
        )


class CleanupConfig(_Model):
    """Stage 3: isolated cells out, then clusters (PCL semantics, distances between cell centres).

    The default radii avoid the lattice distances of 0.05 m cells (0.1, 0.112, 0.15 m), so the
    result does not hinge on ``<`` versus ``<=``.

    Attributes:
        outlier_radius: ``RadiusOutlierRemoval::setRadiusSearch``, metres.
        outlier_min_neighbours: ``setMinNeighborsInRadius``: a cell stays if at least this many
            *other* occupied cells lie within ``outlier_radius`` (0 disables the filter).
        cluster_tolerance: ``EuclideanClusterExtraction::setClusterTolerance``, metres.
        min_cluster_size, max_cluster_size: cells; clusters outside are dropped (as in PCL).
    """

    outlier_radius: Metres = 0.12
    outlier_min_neighbours: int = Field(default=2, ge=0)
    cluster_tolerance: Metres = 0.18
    min_cluster_size: int = Field(default=4, ge=1)
    max_cluster_size: int = Field(default=1_000_000, ge=1)

    @model_validator(mode="after")
    def _sizes(self) -> CleanupConfig:
        if self.min_cluster_size > self.max_cluster_size:
            raise ValueError("min_cluster_size must not exceed max_cluster_size")
        return self


class Footprint(_Model):
    """A known object class for the one-side prior: a rectangle ``size`` or a circle ``radius``."""

    name: str = Field(min_length=1, max_length=64)
    size: tuple[Metres, Metres] | None = None
    radius: Metres | None = None

    @model_validator(mode="after")
    def _one_shape(self) -> Footprint:
        if (self.size is None) == (self.radius is None):
            raise ValueError(f"footprint {self.name!r}: give exactly one of size and radius")
        return self


DEFAULT_CATALOGUE = (
    Footprint(name="EUR pallet", size=(1.2, 0.8)),
    Footprint(name="ISO pallet", size=(1.2, 1.0)),
    Footprint(name="half pallet", size=(0.8, 0.6)),
)


class MeasureConfig(_Model):
    """Stage 4: how each area is measured.

    Attributes:
        estimator: the area reported as ``area_m2``: ``fit`` (shapes fitted to the raw end points,
            the default, chosen by measurement), ``thesis`` (filled outline, cells weighted by
            ``1 / max(7 - CONV, 1)``) or ``cells`` (occupied cells times the cell area).
        shapes: shapes ``fit`` may choose from, by the smallest RMS distance of the points.
        hull_rms: above this RMS (metres) for every fitted shape, the convex hull is used.
        side_tolerance: a point supports a side within this distance of it, metres.
        side_coverage: a side counts as seen when this share of its length has support.
        catalogue: known object classes; with one side seen, a side length within
            ``catalogue_tolerance`` (relative) of a class's side takes that class's depth.
        catalogue_tolerance: relative tolerance of that match.
        max_fit_points: most end points a fit uses (evenly thinned; each keeps its weight).
    """

    estimator: Literal["fit", "thesis", "cells"] = "fit"
    shapes: tuple[Literal["rectangle", "circle"], ...] = ("rectangle", "circle")
    hull_rms: Metres = 0.035
    side_tolerance: Metres = 0.04
    side_coverage: float = Field(default=0.3, gt=0.0, le=1.0)
    catalogue: tuple[Footprint, ...] = DEFAULT_CATALOGUE
    catalogue_tolerance: float = Field(default=0.06, ge=0.0, lt=0.5)
    max_fit_points: int = Field(default=1500, ge=16)


class TrackingConfig(_Model):
    """Stage 5: when clusters are made, confirmed and measured.

    Attributes:
        cluster_interval: scan time between clustering passes, seconds.
        measure_interval: scan time between re-measuring confirmed areas, seconds; an area is
            also re-measured when it has grown by 10 % (at most every 5 s), and always
            afresh for ``areas()`` and ``report()``.
        min_dwell: an area is confirmed once one of its cells has stayed occupied, with hits no
            more than ``EvidenceConfig.dwell_gap`` apart, for this long, seconds. Chosen on the
            tuning seeds (1000-1009 of the thesis scenarios, 1000-1003 of ``warehouse.yaml``):
            the objects' shortest dwell was 12.2 s (``thesis_both``, passed at 0.3 m/s), the
            pallets' 17.9 s; people who stand for 8 s reached 8.4 s, a person walking at 1 m/s
            at most ``dwell_bound(0.25, 1.0, 0.05, 0.012)`` = 0.68 s. 10 s lies between; a
            person standing in view for longer (the one waiting 66 s at the doorway) becomes an
            area that ends when they walk away.
    """

    cluster_interval: float = Field(default=1.0, gt=0.0, le=3600.0)
    measure_interval: float = Field(default=30.0, gt=0.0)
    min_dwell: float = Field(default=10.0, ge=0.0)


class Zone(_Model):
    """A named floor zone (map frame polygon, metres) whose occupied share the report gives."""

    name: str = Field(min_length=1, max_length=128)
    polygon: tuple[Point, ...] = Field(min_length=3, max_length=1024)


class SurveyConfig(_Model):
    """Everything a survey needs besides the base map and the scans."""

    reference: ReferenceConfig = ReferenceConfig()
    evidence: EvidenceConfig = EvidenceConfig()
    cleanup: CleanupConfig = CleanupConfig()
    measure: MeasureConfig = MeasureConfig()
    tracking: TrackingConfig = TrackingConfig()
    zones: tuple[Zone, ...] = ()


def dwell_bound(radius: float, speed: float, cell: float, noise: float = 0.0) -> float:
    """Longest time, seconds, a circle (a person) moving at ``speed`` keeps one cell in its seen
    outline: ``(2 sqrt(2 R c') + c') / v`` with ``c' = cell sqrt(2) + 6 noise``.

    The worst case is a cell on the line the circle's nearest point slides along (a walk across
    the beams): the outline stays within ``c'`` of that line over a chord of ``2 sqrt(2 R c')``,
    plus the cell's own width.
    """
    if not (radius > 0 and speed > 0 and cell > 0 and noise >= 0):
        raise ParameterError("radius, speed and cell must be > 0 and noise >= 0")
    band = cell * math.sqrt(2.0) + 6.0 * noise
    return (2.0 * math.sqrt(2.0 * radius * band) + band) / speed
