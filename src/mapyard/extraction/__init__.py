"""3D-to-2D map extraction: slices and projections (``project``), robot maps (``robot_maps``)."""

from mapyard.extraction.config import ExtractionConfig
from mapyard.extraction.project import height_to_key, project_map, scale_map, slice_map
from mapyard.extraction.robot_maps import (
    DEFAULT_CLEARANCE,
    MapParameters,
    RobotMaps,
    map_parameters,
    maps_for,
    robot_maps,
)

__all__ = [
    "DEFAULT_CLEARANCE",
    "ExtractionConfig",
    "MapParameters",
    "RobotMaps",
    "height_to_key",
    "map_parameters",
    "maps_for",
    "project_map",
    "robot_maps",
    "scale_map",
    "slice_map",
]
