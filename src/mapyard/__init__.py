"""mapyard: robot-specific 2D maps from shared 3D OctoMaps, and warehouse floor surveys.

The names here are the library's front door::

    tree = mapyard.read_octree("geb079.bt")
    robot = mapyard.load_robot("pr2.urdf", joints={"torso_lift_joint": 0.3})
    localization, navigation = mapyard.robot_maps(tree, robot, "base_laser_link")
    navigation.save("navigation.yaml")

They are imported on first use (PEP 562), so that a command touching one domain does not pay for
loading all the others.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS = {
    "ExtractionError": "mapyard.errors",
    "MapFormatError": "mapyard.errors",
    "MapyardError": "mapyard.errors",
    "ParameterError": "mapyard.errors",
    "RobotModelError": "mapyard.errors",
    "MapParameters": "mapyard.extraction",
    "RobotMaps": "mapyard.extraction",
    "map_parameters": "mapyard.extraction",
    "project_map": "mapyard.extraction",
    "robot_maps": "mapyard.extraction",
    "scale_map": "mapyard.extraction",
    "slice_map": "mapyard.extraction",
    "OccupancyGrid": "mapyard.grid",
    "read_map": "mapyard.grid",
    "save_map": "mapyard.grid",
    "OcTree": "mapyard.octree",
    "read_octree": "mapyard.octree",
    "write_octree": "mapyard.octree",
    "OcTreeBuilder": "mapyard.octree.insert",
    "insert_scans": "mapyard.octree.insert",
    "RobotModel": "mapyard.robot",
    "load_robot": "mapyard.robot",
}

__all__ = [
    "ExtractionError",
    "MapFormatError",
    "MapParameters",
    "MapyardError",
    "OcTree",
    "OcTreeBuilder",
    "OccupancyGrid",
    "ParameterError",
    "RobotMaps",
    "RobotModel",
    "RobotModelError",
    "__version__",
    "insert_scans",
    "load_robot",
    "map_parameters",
    "project_map",
    "read_map",
    "read_octree",
    "robot_maps",
    "save_map",
    "scale_map",
    "slice_map",
    "write_octree",
]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'mapyard' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


if TYPE_CHECKING:
    from mapyard.errors import (
        ExtractionError,
        MapFormatError,
        MapyardError,
        ParameterError,
        RobotModelError,
    )
    from mapyard.extraction import (
        MapParameters,
        RobotMaps,
        map_parameters,
        project_map,
        robot_maps,
        scale_map,
        slice_map,
    )
    from mapyard.grid import OccupancyGrid, read_map, save_map
    from mapyard.octree import OcTree, read_octree, write_octree
    from mapyard.octree.insert import OcTreeBuilder, insert_scans
    from mapyard.robot import RobotModel, load_robot
