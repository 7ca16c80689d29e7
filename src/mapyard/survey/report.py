"""The survey's report: areas, history, total occupied floor area and occupied share of zones.

Everything is JSON-able through ``to_dict`` (map frame, metres, m², seconds). A zone's occupied
share is the area of the areas' outlines inside the zone over the zone's area: each outline is
convex (rectangle, circle polygon, convex hull), so its intersection with a zone of any shape is
exact by Sutherland-Hodgman (``fitting.clip_convex``); areas are assumed not to overlap.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mapyard.survey.config import SurveyConfig, Zone, dwell_bound
from mapyard.survey.fitting import clip_convex, polygon_area
from mapyard.survey.measure import Measurement
from mapyard.survey.pipeline import Area, Survey

FRAME = "map"


@dataclass(frozen=True, slots=True)
class ZoneShare:
    """Occupied share of one zone.

    Attributes:
        name: the zone's name. area: the zone's area, m². occupied: m² of it covered by areas.
        share: ``occupied / area`` (0..1). areas: ids of the areas that overlap it.
    """

    name: str
    area: float
    occupied: float
    share: float
    areas: tuple[int, ...]


def zone_shares(areas: tuple[Area, ...], zones: tuple[Zone, ...]) -> tuple[ZoneShare, ...]:
    """Occupied share of each zone by the outlines of ``areas``."""
    out = []
    for zone in zones:
        polygon = np.asarray(zone.polygon, dtype=np.float64)
        size = abs(polygon_area(polygon))
        occupied, ids = 0.0, []
        for a in areas:
            outline = a.measurement.outline
            if polygon_area(outline) <= 0:
                continue
            part = abs(polygon_area(clip_convex(polygon, outline)))
            if part > 0:
                occupied += part
                ids.append(a.id)
        share = occupied / size if size > 0 else 0.0
        out.append(ZoneShare(zone.name, size, occupied, share, tuple(ids)))
    return tuple(out)


def measurement_dict(m: Measurement) -> dict[str, Any]:
    """A measurement as JSON-able values (metres, m², radians)."""
    return {
        "area_m2": round(m.area, 6),
        "fit_area_m2": round(m.fit_area, 6),
        "thesis_area_m2": round(m.thesis_area, 6),
        "cells_area_m2": round(m.cells_area, 6),
        "shape": m.shape,
        "centroid": m.centroid.round(4).tolist(),
        "box": {
            "center": m.box.center.round(4).tolist(),
            "size": m.box.size.round(4).tolist(),
            "yaw": round(m.box.yaw, 5),
        },
        "outline": m.outline.round(4).tolist(),
        "sides": [
            {
                "from": s.start.round(4).tolist(),
                "to": s.end.round(4).tolist(),
                "coverage": round(s.coverage, 3),
                "seen": s.seen,
            }
            for s in m.sides
        ],
        "sides_seen": m.sides_seen,
        "confidence": round(m.confidence, 3),
        "depth_known": m.depth_known,
        "assumption": m.assumption,
        "rms_m": round(m.rms, 5),
        "cells": m.n_cells,
        "points": m.n_points,
    }


def area_dict(a: Area) -> dict[str, Any]:
    """An area as JSON-able values."""
    return {
        "id": a.id,
        "status": a.status,
        "first_seen": round(a.first_seen, 3),
        "last_seen": round(a.last_seen, 3),
        "confirmed_at": round(a.confirmed_at, 3),
        "ended_at": None if a.ended_at is None else round(a.ended_at, 3),
        "end_reason": a.end_reason,
        "dwell_s": round(a.dwell, 3),
        **measurement_dict(a.measurement),
    }


def threshold_note(config: SurveyConfig, resolution: float, rate_hz: float | None) -> str:
    """How the confirmation threshold relates to people walking and standing."""
    walk = dwell_bound(0.25, 1.0, resolution, 0.012)
    hit, _, _, _, occ, _ = config.evidence.log_odds
    hits = max(1, int(np.ceil(occ / hit - 1e-9)))
    scans = "" if rate_hz is None else f", {config.tracking.min_dwell * rate_hz:.0f} scans at "
    scans += "" if rate_hz is None else f"{rate_hz:.0f} Hz"
    return (
        f"A cell is occupied after {hits} hits in a row; an area is confirmed once one of its "
        f"cells stayed occupied with hits no more than {config.evidence.dwell_gap:g} s apart for "
        f"{config.tracking.min_dwell:g} s{scans}. A person (radius 0.25 m) walking at 1 m/s "
        f"keeps a {resolution:g} m cell in its seen outline for at most {walk:.2f} s "
        "(survey.config.dwell_bound, 12 mm range noise), so it leaves nothing; one who stands "
        "still for longer than the threshold becomes an area, which ends when they leave and "
        "the laser sees through. The threshold was chosen on tuning seeds (not the evaluation "
        "seeds): the objects of the thesis scenarios dwelt at least 12.2 s, the pallets of "
        "warehouse.yaml 17.9 s, people standing for 8 s there 8.4 s (see "
        "TrackingConfig.min_dwell)."
    )


def _rate(survey: Survey) -> float | None:
    span = survey.span
    if span is None or span[1] <= span[0] or survey.grid.num_scans < 2:
        return None
    return (survey.grid.num_scans - 1) / (span[1] - span[0])


def _path_summary(path: np.ndarray) -> dict[str, Any] | None:
    """Start, end (x, y, yaw of the laser) and length of the surveyed path, metres."""
    if len(path) == 0:
        return None
    steps = np.hypot(*np.diff(path[:, 1:3], axis=0).T) if len(path) > 1 else np.zeros(0)
    return {
        "start": path[0, 1:4].round(4).tolist(),
        "end": path[-1, 1:4].round(4).tolist(),
        "length_m": round(float(steps.sum()), 3),
    }


def survey_report(survey: Survey, *, source: str = "", zones: tuple[Zone, ...] = ()) -> dict:
    """The report of a survey as a JSON-able dict (runs ``survey.flush()``)."""
    areas = survey.areas()
    history = survey.history()
    span = survey.span
    shares = zone_shares(areas, zones or survey.config.zones)
    res = survey.reference.resolution
    return {
        "frame_id": FRAME,
        "units": {"length": "m", "area": "m2", "time": "s"},
        "pose_source": source,
        "scans": survey.grid.num_scans,
        "time_span": None if span is None else [round(span[0], 3), round(span[1], 3)],
        "total_occupied_m2": round(sum(a.measurement.area for a in areas), 6),
        "path": _path_summary(survey.path),
        "estimator": survey.config.measure.estimator,
        "areas": [area_dict(a) for a in areas],
        "history": [area_dict(a) for a in history],
        "zones": [
            {
                "name": z.name,
                "area_m2": round(z.area, 6),
                "occupied_m2": round(z.occupied, 6),
                "share": round(z.share, 6),
                "areas": list(z.areas),
            }
            for z in shares
        ],
        "transients_filtered": survey.tracker.transients,
        "candidates": survey.grid.num_candidates,
        "evidence_cells": survey.grid.evidence_cells,
        "passes": survey.num_passes,
        "confirmation": threshold_note(survey.config, res, _rate(survey)),
        "timing_s": {k: round(v, 4) for k, v in survey.timing.items()},
        "base_map": {
            "resolution": res,
            "origin": list(survey.base_map.origin),
            "size_cells": [survey.base_map.width, survey.base_map.height],
            "reference_margin_cells": survey.reference.margin_cells,
        },
        "config": survey.config.model_dump(mode="json"),
    }
