"""Accuracy of a survey against ground truth given as plain data (no simulator import).

``evaluate`` matches the confirmed areas present at a time with the objects present then, one to
one (Hungarian assignment on centroid distance, ``scipy.optimize.linear_sum_assignment``), a pair
allowed when the centroids lie within ``match_distance`` or the area's centroid lies inside the
object. Per object: detected or not, the signed relative area error of each estimator
(``area / true - 1``) and the centroid error; per run: precision (matched areas / areas) and
recall (matched objects / objects). ``summarize`` pools runs (seeds, paths): per object id the
median and 90th percentile of the absolute errors and the detection rate; overall precision and
recall over all areas and objects of all runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from mapyard.survey.pipeline import Area

F64 = NDArray[np.float64]
NO_MATCH = 1e9


@dataclass(frozen=True, slots=True)
class TruthObject:
    """One ground-truth object (map frame).

    Attributes:
        id, kind: identifiers. polygon: (K, 2) float64 outline, metres. area: m².
        centroid: (2,) float64 metres. present_from, present_until: seconds (None: to the end).
    """

    id: str
    kind: str
    polygon: F64
    area: float
    centroid: F64
    present_from: float = 0.0
    present_until: float | None = None

    def present(self, t: float) -> bool:
        return self.present_from <= t and (self.present_until is None or t < self.present_until)


@dataclass(frozen=True, slots=True)
class ObjectResult:
    """How one object was measured (errors relative: ``area / true - 1``; metres)."""

    truth_id: str
    kind: str
    true_area: float
    detected: bool
    area_id: int | None = None
    area: float = math.nan
    fit_error: float = math.nan
    thesis_error: float = math.nan
    cells_error: float = math.nan
    area_error: float = math.nan
    centroid_error: float = math.nan
    shape: str = ""
    sides_seen: int = 0
    confidence: float = 0.0


@dataclass(frozen=True, slots=True)
class RunResult:
    """One survey against its ground truth."""

    objects: tuple[ObjectResult, ...]
    false_positives: tuple[int, ...]
    n_areas: int
    total_true: float
    total_area: float
    total_thesis: float

    @property
    def true_positives(self) -> int:
        return sum(o.detected for o in self.objects)

    @property
    def precision(self) -> float:
        return self.true_positives / self.n_areas if self.n_areas else 1.0

    @property
    def recall(self) -> float:
        return self.true_positives / len(self.objects) if self.objects else 1.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "objects": [asdict(o) for o in self.objects],
            "false_positives": list(self.false_positives),
            "areas": self.n_areas,
            "precision": self.precision,
            "recall": self.recall,
            "total_true_m2": self.total_true,
            "total_area_m2": self.total_area,
            "total_thesis_m2": self.total_thesis,
        }


def _inside(point: F64, polygon: F64) -> bool:
    x, y = point
    p, q = polygon, np.roll(polygon, -1, axis=0)
    straddle = (p[:, 1] <= y) != (q[:, 1] <= y)
    dy = np.where(q[:, 1] == p[:, 1], 1.0, q[:, 1] - p[:, 1])
    cross = p[:, 0] + (y - p[:, 1]) * (q[:, 0] - p[:, 0]) / dy
    return bool(np.count_nonzero(straddle & (x < cross)) % 2)


def evaluate(
    areas: Sequence[Area],
    truth: Sequence[TruthObject],
    *,
    at_time: float | None = None,
    match_distance: float = 0.5,
) -> RunResult:
    """Compare the active ``areas`` with the objects of ``truth`` present at ``at_time`` (all
    objects when None)."""
    objects = [o for o in truth if at_time is None or o.present(at_time)]
    live = [a for a in areas if a.status == "active"]
    cost = np.full((len(objects), len(live)), NO_MATCH)
    for i, o in enumerate(objects):
        for j, a in enumerate(live):
            d = float(np.hypot(*(a.measurement.centroid - o.centroid)))
            if d <= match_distance or _inside(a.measurement.centroid, o.polygon):
                cost[i, j] = d
    rows, cols = linear_sum_assignment(cost) if cost.size else ([], [])
    match = {int(i): int(j) for i, j in zip(rows, cols, strict=True) if cost[i, j] < NO_MATCH}
    results = [
        _result(o, live[match[i]]) if i in match else ObjectResult(o.id, o.kind, o.area, False)
        for i, o in enumerate(objects)
    ]
    used = set(match.values())
    false_pos = tuple(a.id for j, a in enumerate(live) if j not in used)
    return RunResult(
        tuple(results),
        false_pos,
        len(live),
        float(sum(o.area for o in objects)),
        float(sum(a.measurement.area for a in live)),
        float(sum(a.measurement.thesis_area for a in live)),
    )


def _result(o: TruthObject, a: Area) -> ObjectResult:
    m = a.measurement
    return ObjectResult(
        truth_id=o.id,
        kind=o.kind,
        true_area=o.area,
        detected=True,
        area_id=a.id,
        area=m.area,
        fit_error=m.fit_area / o.area - 1,
        thesis_error=m.thesis_area / o.area - 1,
        cells_error=m.cells_area / o.area - 1,
        area_error=m.area / o.area - 1,
        centroid_error=float(np.hypot(*(m.centroid - o.centroid))),
        shape=m.shape,
        sides_seen=m.sides_seen,
        confidence=m.confidence,
    )


def _stats(values: list[float]) -> dict[str, float | None]:
    v = np.asarray([x for x in values if math.isfinite(x)])
    if len(v) == 0:
        return {"median": None, "p90": None, "n": 0}
    return {"median": float(np.median(v)), "p90": float(np.quantile(v, 0.9)), "n": len(v)}


def summarize(runs: Sequence[RunResult]) -> dict[str, Any]:
    """Pooled accuracy: per object id, and overall precision and recall."""
    by_id: dict[str, list[ObjectResult]] = {}
    for run in runs:
        for o in run.objects:
            by_id.setdefault(o.truth_id, []).append(o)
    objects = {}
    for key, rs in sorted(by_id.items()):
        found = [r for r in rs if r.detected]
        objects[key] = {
            "kind": rs[0].kind,
            "true_area_m2": rs[0].true_area,
            "runs": len(rs),
            "detection_rate": len(found) / len(rs),
            "abs_area_error": _stats([abs(r.area_error) for r in found]),
            "signed_area_error": _stats([r.area_error for r in found]),
            "abs_thesis_error": _stats([abs(r.thesis_error) for r in found]),
            "abs_cells_error": _stats([abs(r.cells_error) for r in found]),
            "centroid_error_m": _stats([r.centroid_error for r in found]),
            "sides_seen": _stats([float(r.sides_seen) for r in found]),
        }
    tp = sum(r.true_positives for r in runs)
    n_areas = sum(r.n_areas for r in runs)
    n_objects = sum(len(r.objects) for r in runs)
    totals = [r.total_area / r.total_true - 1 for r in runs if r.total_true > 0]
    thesis = [r.total_thesis / r.total_true - 1 for r in runs if r.total_true > 0]
    return {
        "runs": len(runs),
        "objects": objects,
        "precision": tp / n_areas if n_areas else 1.0,
        "recall": tp / n_objects if n_objects else 1.0,
        "false_positives": n_areas - tp,
        "abs_total_error": _stats([abs(x) for x in totals]),
        "abs_total_thesis_error": _stats([abs(x) for x in thesis]),
    }
