"""A plain, JSON-able summary of a robot model for front ends (``mapyard robot ROBOT``)."""

from __future__ import annotations

from typing import Any

from mapyard.errors import RobotModelError
from mapyard.geometry.transforms import matrix_to_rpy
from mapyard.robot.model import RobotModel


def _laser(model: RobotModel, laser: str | None, floor: float | None) -> dict[str, Any] | None:
    try:
        link = model.base_laser(laser)
    except RobotModelError:
        if laser is not None:
            raise
        return None
    pose = model.link_pose(link)
    return {
        "link": link,
        "xyz": [float(v) for v in pose[:3, 3]],
        "rpy": [float(v) for v in matrix_to_rpy(pose[:3, :3])],
        "horizontal": model.is_horizontal(link),
        "height_above_floor": None if floor is None else float(pose[2, 3] - floor),
    }


def _geometry(model: RobotModel, floor: float | None) -> dict[str, Any]:
    try:
        z_min, z_max = model.height_band()
    except RobotModelError:
        return {"height_band": None, "footprint": None}
    band: dict[str, Any] = {"z_min": z_min, "z_max": z_max, "above_floor": None}
    if floor is not None:
        band["above_floor"] = [z_min - floor, z_max - floor]
    footprint = {
        "radius": model.footprint_radius,
        "polygon": [[float(x), float(y)] for x, y in model.footprint_polygon],
    }
    return {"height_band": band, "footprint": footprint}


def robot_summary(model: RobotModel, laser: str | None = None) -> dict[str, Any]:
    """The numbers map generation needs, as plain Python values (metres, radians, root frame).

    Args:
        model: the robot at its joint state.
        laser: the laser link; default :meth:`RobotModel.base_laser`'s choice.

    Returns:
        A dict with ``robot``, ``source``, ``root_link``, ``joint_state``, ``laser`` (link, pose
        ``xyz``/``rpy``, ``horizontal``, ``height_above_floor``; ``None`` when no laser is found),
        ``laser_candidates``, ``floor_height`` and ``floor_rule``, ``height_band`` (``z_min``,
        ``z_max``, ``above_floor``) and ``footprint`` (``radius``, ``polygon``), both ``None``
        without collision geometry, and ``unresolved_meshes`` (left out of band and footprint).

    Raises:
        RobotModelError: ``laser`` is not a link of the robot.
    """
    try:
        floor: float | None = model.floor_height
    except RobotModelError:
        floor = None
    return {
        "robot": model.name,
        "source": model.source,
        "root_link": model.root,
        "joint_state": {name: float(v) for name, v in model.joint_state.items()},
        "laser": _laser(model, laser, floor),
        "laser_candidates": model.laser_links(),
        "floor_height": floor,
        "floor_rule": model.floor_rule,
        **_geometry(model, floor),
        "unresolved_meshes": [
            {"link": link, "filename": filename} for link, filename in model.unresolved_meshes
        ],
    }
