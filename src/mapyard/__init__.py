"""mapyard: robot-specific 2D maps from shared 3D OctoMaps, and warehouse floor surveys.

The names here are the library's front door::

    tree = mapyard.read_octree("geb079.bt")
    robot = mapyard.load_robot("pr2.urdf", joints={"torso_lift_joint": 0.3})
    localization, navigation = mapyard.robot_maps(tree, robot, "base_laser_link")
    navigation.save("navigation.yaml")
"""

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

__version__ = "0.1.0"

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
