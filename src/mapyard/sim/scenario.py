"""Scenarios: the YAML schema of ``sim.config`` turned into grids, a world and its ground truth.

``load_scenario`` takes YAML text or a mapping (never a path: the caller reads files). A map of
kind ``file`` is read by the caller too (``mapyard.grid.read_map``) and passed as ``base_map``.
The *structure* grid holds what the grid kernel casts against (a room's walls, or the file map's
occupied cells); the *base map* is the structure plus the objects flagged ``static_in_base_map``
(shelving), i.e. the map a survey starts from. All other objects are new to the survey.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pydantic
import yaml
from numpy.typing import NDArray

from mapyard.grid.occupancy import FREE, OCCUPIED, OccupancyGrid
from mapyard.sim.config import (
    CylinderObject,
    DriveConfig,
    DriveFile,
    MapConfig,
    ScenarioConfig,
    ScenarioError,
    StaticObject,
)
from mapyard.sim.shapes import circle_polygon, points_in_polygon, polygon_area, polygon_centroid
from mapyard.sim.world import World, object_polygon

F64 = NDArray[np.float64]
MAX_SCENARIO_BYTES = 1 << 24


@dataclass(frozen=True, slots=True)
class GroundTruthObject:
    """Where one object of a scenario is, in the map frame.

    Attributes:
        id, kind: the object's id and kind (box, pallet, cylinder, polygon).
        polygon: (K, 2) float64 counter-clockwise outline, metres (a 64-gon for a cylinder).
        area: exact area, m² (pi r² for a cylinder).
        centroid: (2,) float64, metres.
        present_from, present_until: the interval ``[from, until)`` it exists in, seconds
            (``until`` None: to the end).
        static_in_base_map: True if the object is part of the base map (shelving).
    """

    id: str
    kind: str
    polygon: F64
    area: float
    centroid: F64
    present_from: float
    present_until: float | None
    static_in_base_map: bool

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict."""
        return {
            "id": self.id,
            "kind": self.kind,
            "polygon": self.polygon.round(6).tolist(),
            "area_m2": self.area,
            "centroid": self.centroid.round(6).tolist(),
            "present_from": self.present_from,
            "present_until": self.present_until,
            "static_in_base_map": self.static_in_base_map,
        }


def ground_truth_object(obj: StaticObject) -> GroundTruthObject:
    """The ground truth of one configured object."""
    polygon = object_polygon(obj)
    if isinstance(obj, CylinderObject):
        polygon = circle_polygon(obj.center, obj.radius)
        area, centroid = math.pi * obj.radius**2, np.asarray(obj.center, dtype=np.float64)
    elif polygon is not None:
        area, centroid = polygon_area(polygon), polygon_centroid(polygon)
    else:  # unreachable: every other kind has an outline
        raise ScenarioError(f"{obj.id}: object of kind {obj.kind!r} has no outline")
    return GroundTruthObject(
        id=obj.id,
        kind=obj.kind,
        polygon=polygon,
        area=area,
        centroid=centroid,
        present_from=obj.present_from,
        present_until=obj.present_until,
        static_in_base_map=obj.static_in_base_map,
    )


def room_grid(config: MapConfig) -> OccupancyGrid:
    """The structure grid of a ``room`` or ``empty`` map.

    A room's inner area is ``[0, w] x [0, h]`` (map frame), surrounded by walls of
    ``wall_thickness``; the grid's origin is ``(-t, -t)``, so walls lie exactly on cell
    boundaries. ``openings`` are cleared from the walls. An ``empty`` map is the inner area alone.
    """
    res = config.resolution
    t = config.wall_thickness if config.kind == "room" else 0.0
    w_cells = round((config.size[0] + 2 * t) / res)
    h_cells = round((config.size[1] + 2 * t) / res)
    if w_cells * h_cells > 1 << 27:
        raise ScenarioError(f"map of {w_cells} x {h_cells} cells is too large")
    t_cells = round(t / res)
    data = np.full((h_cells, w_cells), OCCUPIED, np.int8)
    data[t_cells : h_cells - t_cells, t_cells : w_cells - t_cells] = FREE
    grid = OccupancyGrid(data, res, (-t, -t, 0.0))
    for rect in config.openings:
        data[_cells_in_rect(grid, rect.lo, rect.hi)] = FREE
    return grid


def _cells_in_rect(grid: OccupancyGrid, lo: tuple[float, float], hi: tuple[float, float]) -> Any:
    """Index of the cells whose centres lie in the rectangle."""
    res, (ox, oy, _) = grid.resolution, grid.origin
    c0 = max(0, math.ceil((lo[0] - ox) / res - 0.5))
    c1 = min(grid.width, math.floor((hi[0] - ox) / res - 0.5) + 1)
    r0 = max(0, math.ceil((lo[1] - oy) / res - 0.5))
    r1 = min(grid.height, math.floor((hi[1] - oy) / res - 0.5) + 1)
    return slice(r0, max(r0, r1)), slice(c0, max(c0, c1))


def paint_objects(grid: OccupancyGrid, objects: tuple[GroundTruthObject, ...]) -> OccupancyGrid:
    """A copy of ``grid`` with the cells whose centres lie inside each object marked occupied."""
    data = grid.data.copy()
    out = OccupancyGrid(data, grid.resolution, grid.origin)
    for obj in objects:
        lo, hi = obj.polygon.min(axis=0), obj.polygon.max(axis=0)
        rows, cols = _cells_in_rect(out, (lo[0], lo[1]), (hi[0], hi[1]))
        rr, cc = np.mgrid[rows, cols]
        if rr.size == 0:
            continue
        centres = out.cell_to_world(np.stack([cc.ravel(), rr.ravel()], axis=1))
        inside = points_in_polygon(centres, obj.polygon)
        data[rr.ravel()[inside], cc.ravel()[inside]] = OCCUPIED
    return out


@dataclass(frozen=True, slots=True)
class Scenario:
    """A validated scenario with its grids.

    Attributes:
        config: the validated configuration (with every default filled in).
        structure: the grid the laser's grid kernel sees (walls).
        base_map: ``structure`` plus the objects flagged ``static_in_base_map``.
    """

    config: ScenarioConfig
    structure: OccupancyGrid
    base_map: OccupancyGrid

    def ground_truth(self) -> tuple[GroundTruthObject, ...]:
        """Where every static object is (new ones and those in the base map)."""
        return tuple(ground_truth_object(o) for o in self.config.objects)

    def world(self) -> World:
        """The world the simulator casts against."""
        return World.build(self.structure, self.config.objects, self.config.agents)

    def ground_truth_dict(self) -> dict[str, Any]:
        """JSON-able ground truth: objects, agents' paths and the resolved scenario."""
        agents = [a.model_dump(mode="json") for a in self.config.agents]
        return {
            "scenario": self.config.name,
            "seed": self.config.seed,
            "frame_id": "map",
            "objects": [o.to_dict() for o in self.ground_truth()],
            "agents": agents,
            "config": self.config.model_dump(mode="json"),
        }


def _parse(source: str | bytes | Mapping[str, Any], what: str) -> dict[str, Any]:
    if isinstance(source, str | bytes):
        if len(source) > MAX_SCENARIO_BYTES:
            raise ScenarioError(f"{what} is larger than {MAX_SCENARIO_BYTES} bytes")
        try:
            doc = yaml.safe_load(source)
        except yaml.YAMLError as exc:
            raise ScenarioError(f"{what} is not valid YAML: {exc}") from exc
    else:
        doc = source
    if not isinstance(doc, Mapping):
        raise ScenarioError(f"{what} must be a mapping, got {type(doc).__name__}")
    return dict(doc)


def _validation_message(exc: pydantic.ValidationError, what: str) -> str:
    lines = [
        f"  {'.'.join(str(p) for p in err['loc']) or '(top)'}: {err['msg']}"
        for err in exc.errors()[:10]
    ]
    return f"invalid {what}:\n" + "\n".join(lines)


def parse_scenario(source: str | bytes | Mapping[str, Any]) -> ScenarioConfig:
    """The validated configuration of a scenario given as YAML text or a mapping.

    Raises:
        ScenarioError: invalid YAML or schema violations (each offending field named).
    """
    doc = _parse(source, "scenario")
    try:
        return ScenarioConfig.model_validate(doc)
    except pydantic.ValidationError as exc:
        raise ScenarioError(_validation_message(exc, "scenario")) from exc


def load_scenario(
    source: str | bytes | Mapping[str, Any] | ScenarioConfig,
    *,
    base_map: OccupancyGrid | None = None,
) -> Scenario:
    """Validate a scenario (YAML text, a mapping or a parsed config) and build its grids.

    Args:
        source: YAML text, an already parsed mapping, or a ``ScenarioConfig``.
        base_map: the map of a ``kind: file`` scenario, read by the caller; not allowed otherwise.

    Raises:
        ScenarioError: invalid YAML, schema violations (each field named), a missing file map.
    """
    config = source if isinstance(source, ScenarioConfig) else parse_scenario(source)
    if config.map.kind == "file":
        if base_map is None:
            raise ScenarioError(
                f"map.kind is 'file' ({config.map.file}): read it with mapyard.grid.read_map "
                "and pass it as base_map"
            )
        structure = base_map
    elif base_map is not None:
        raise ScenarioError(f"base_map given, but map.kind is {config.map.kind!r}, not 'file'")
    else:
        structure = room_grid(config.map)
    in_base = tuple(ground_truth_object(o) for o in config.objects if o.static_in_base_map)
    return Scenario(config, structure, paint_objects(structure, in_base))


def load_drive(source: str | bytes | Mapping[str, Any]) -> DriveConfig:
    """A drive file (YAML text or mapping ``{drive: {kind: waypoints | commands, ...}}``)."""
    doc = _parse(source, "drive file")
    try:
        return DriveFile.model_validate(doc).drive
    except pydantic.ValidationError as exc:
        raise ScenarioError(_validation_message(exc, "drive file")) from exc
