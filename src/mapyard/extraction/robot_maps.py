"""Robot-specific 2D maps, as the RoboEarth map service defines them.

* The **localization map** is the slice of the 3D map at the height of the robot's base laser: what
  that laser can see.
* The **navigation map** is the projection of the 3D map over the robot's height band, from its
  lowest to its highest collision point, so that a table top above the laser becomes an obstacle.
  The band starts no lower than ``clearance`` above the floor, so the floor's own voxels (and
  anything lower than a door sill) never become obstacles.

Heights are relative to the floor of the environment (``floor``, metres in the map frame).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple, Protocol

from mapyard.errors import ExtractionError
from mapyard.extraction.project import project_map, slice_map
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.octree.tree import TREE_DEPTH, OcTree

DEFAULT_CLEARANCE = 0.05


class RobotGeometry(Protocol):
    """What extraction needs of a robot model (``mapyard.robot.RobotModel`` provides it)."""

    def base_laser(self) -> str: ...
    def laser_height_above_floor(self, link: str) -> float: ...
    def height_band(self) -> tuple[float, float]: ...

    @property
    def floor_height(self) -> float: ...


@dataclass(frozen=True, slots=True)
class MapParameters:
    """Everything that determines a robot's two maps (metres, map frame unless noted).

    Attributes:
        laser: the laser link.
        laser_height: laser height above the floor.
        band_low, band_high: robot's height band above the floor (its collision geometry).
        slice_z: height of the localization slice in the map frame.
        z_min, z_max: navigation band in the map frame.
        floor: the environment's floor height.
        clearance: lowest height above the floor that counts as an obstacle.
        threshold: occupancy probability threshold (None: the tree's).
        max_depth: octree depth of the cells.
    """

    laser: str
    laser_height: float
    band_low: float
    band_high: float
    slice_z: float
    z_min: float
    z_max: float
    floor: float
    clearance: float
    threshold: float | None
    max_depth: int

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class RobotMaps(NamedTuple):
    """The two maps made for one robot."""

    localization: OccupancyGrid
    navigation: OccupancyGrid


def map_parameters(
    robot: RobotGeometry,
    laser: str | None = None,
    *,
    floor: float = 0.0,
    clearance: float = DEFAULT_CLEARANCE,
    threshold: float | None = None,
    max_depth: int = TREE_DEPTH,
) -> MapParameters:
    """Slice height and navigation band for ``robot`` in an environment whose floor is ``floor``."""
    for name, value in (("floor", floor), ("clearance", clearance)):
        if not math.isfinite(value):
            raise ExtractionError(f"{name} must be finite metres, got {value!r}")
    if clearance < 0:
        raise ExtractionError(f"clearance must be >= 0 m, got {clearance!r}")
    link = robot.base_laser() if laser is None else laser
    laser_height = float(robot.laser_height_above_floor(link))
    low, high = (float(v) - robot.floor_height for v in robot.height_band())
    z_min = floor + max(low, clearance)
    z_max = floor + high
    if not z_max > z_min:
        raise ExtractionError(
            f"the robot's height band {low:.3f}..{high:.3f} m lies below the clearance "
            f"{clearance} m: nothing to project"
        )
    if laser_height < 0:
        raise ExtractionError(f"laser {link!r} is {laser_height:.3f} m below the floor")
    return MapParameters(
        laser=link,
        laser_height=laser_height,
        band_low=low,
        band_high=high,
        slice_z=floor + laser_height,
        z_min=z_min,
        z_max=z_max,
        floor=floor,
        clearance=clearance,
        threshold=threshold,
        max_depth=max_depth,
    )


def maps_for(tree: OcTree, params: MapParameters) -> RobotMaps:
    """Both maps for already resolved parameters."""
    kw: dict[str, Any] = {"threshold": params.threshold, "max_depth": params.max_depth}
    return RobotMaps(
        localization=slice_map(tree, params.slice_z, **kw),
        navigation=project_map(tree, params.z_min, params.z_max, **kw),
    )


def robot_maps(
    tree: OcTree,
    robot: RobotGeometry,
    laser: str | None = None,
    *,
    floor: float = 0.0,
    clearance: float = DEFAULT_CLEARANCE,
    threshold: float | None = None,
    max_depth: int = TREE_DEPTH,
) -> RobotMaps:
    """The localization and navigation maps of ``tree`` made for ``robot``.

    Args:
        tree: the environment's 3D map.
        robot: a robot model at its joint state.
        laser: the base laser link (default: the model's base laser).
        floor: the environment's floor height in the map frame, metres.
        clearance: obstacles start this high above the floor, metres.
        threshold: occupancy probability threshold (default: the tree's).
        max_depth: octree depth of the cells (coarser maps for lower values).
    """
    params = map_parameters(
        robot, laser, floor=floor, clearance=clearance, threshold=threshold, max_depth=max_depth
    )
    return maps_for(tree, params)
