"""A small sample world: a warehouse room as an octree, and a mobile robot's URDF to go with it.

The room (12 m x 8 m x 3 m, floor at z = 0) holds two shelf racks, a table whose top (0.72 m) is
above a base laser at 0.25 m, a few boxes on the floor and a pillar. Solids are occupied voxels;
everything else inside the walls is free, so both 2D maps show the table as the paper's example:
four legs in the localization map, a full rectangle in the navigation map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mapyard.octree.structure import prune
from mapyard.octree.tree import DEFAULT_SENSOR_MODEL, KEY_OFFSET, OcTree


@dataclass(frozen=True, slots=True)
class Box:
    """An axis-aligned solid box, metres in the map frame."""

    name: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


ROOM = Box("room", (-6.0, -4.0, -0.1), (6.0, 4.0, 3.0))
WALL = 0.2


def _table(x: float, y: float) -> list[Box]:
    top = Box("table top", (x - 0.8, y - 0.45, 0.70), (x + 0.8, y + 0.45, 0.75))
    legs = [
        Box("table leg", (x + dx - 0.03, y + dy - 0.03, 0.0), (x + dx + 0.03, y + dy + 0.03, 0.70))
        for dx in (-0.75, 0.75)
        for dy in (-0.40, 0.40)
    ]
    return [top, *legs]


def _rack(x0: float, y0: float, length: float) -> list[Box]:
    posts = [
        Box("rack post", (x, y, 0.0), (x + 0.1, y + 0.1, 2.2))
        for x in np.arange(x0, x0 + length + 0.01, length / 3)
        for y in (y0, y0 + 0.9)
    ]
    shelves = [
        Box("rack shelf", (x0, y0, z), (x0 + length + 0.1, y0 + 1.0, z + 0.05))
        for z in (0.45, 1.2, 1.95)
    ]
    return posts + shelves


def sample_objects() -> list[Box]:
    """The solids of the sample room, walls first."""
    (x0, y0, _), (x1, y1, z1) = ROOM.lo, ROOM.hi
    walls = [
        Box("floor", (x0, y0, -0.1), (x1, y1, 0.0)),
        Box("wall", (x0, y0, 0.0), (x0 + WALL, y1, z1)),
        Box("wall", (x1 - WALL, y0, 0.0), (x1, y1, z1)),
        Box("wall", (x0, y0, 0.0), (x1, y0 + WALL, z1)),
        Box("wall", (x0, y1 - WALL, 0.0), (x1, y1, z1)),
    ]
    boxes = [
        Box("box", (1.0, -2.5, 0.0), (1.6, -2.0, 0.5)),
        Box("box", (2.2, -2.6, 0.0), (2.6, -2.2, 0.4)),
        Box("pillar", (0.0, 1.5, 0.0), (0.3, 1.8, 3.0)),
    ]
    return walls + _rack(-5.0, 2.5, 4.0) + _rack(-5.0, -3.5, 4.0) + _table(3.0, 1.5) + boxes


def voxel_occupancy(resolution: float) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Keys of the room's voxels (x, y, z) and whether each lies in a solid (by its centre)."""
    lo = np.floor(np.array(ROOM.lo) / resolution).astype(np.int64)
    hi = np.ceil(np.array(ROOM.hi) / resolution).astype(np.int64)
    axes = [np.arange(a, b) for a, b in zip(lo, hi, strict=True)]
    centres = [(a + 0.5) * resolution for a in axes]
    occupied = np.zeros([len(a) for a in axes], bool)
    for box in sample_objects():
        sel = [(c >= box.lo[i]) & (c < box.hi[i]) for i, c in enumerate(centres)]
        occupied[np.ix_(*sel)] = True
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return grid + KEY_OFFSET, occupied.ravel()


def sample_environment(resolution: float = 0.05) -> OcTree:
    """The sample room as a pruned ``OcTree`` with clamped (maximum-likelihood) log-odds."""
    keys, occupied = voxel_occupancy(resolution)
    sm = DEFAULT_SENSOR_MODEL
    values = np.where(occupied, np.float32(sm.log_clamp_max), np.float32(sm.log_clamp_min))
    tree = OcTree(
        resolution=float(resolution),
        keys=keys.astype(np.uint16),
        depths=np.full(len(keys), 16, np.uint8),
        log_odds=values.astype(np.float32),
    )
    return prune(tree)


def sample_robot_urdf(name: str = "yardbot") -> str:
    """URDF of a small mobile base with a base laser at 0.25 m and a lifting mast (0..0.4 m)."""
    return f"""<?xml version="1.0"?>
<robot name="{name}">
  <link name="base_footprint"/>
  <joint name="base_joint" type="fixed">
    <parent link="base_footprint"/><child link="base_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.6 0.45 0.2"/></geometry></collision>
  </link>
  <joint name="base_laser_joint" type="fixed">
    <parent link="base_link"/><child link="base_laser_link"/>
    <origin xyz="0.25 0 0.2" rpy="0 0 0"/>
  </joint>
  <link name="base_laser_link">
    <collision><geometry><cylinder radius="0.04" length="0.06"/></geometry></collision>
  </link>
  <joint name="mast_joint" type="prismatic">
    <parent link="base_link"/><child link="mast_link"/>
    <origin xyz="-0.1 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.4" effort="100" velocity="0.1"/>
  </joint>
  <link name="mast_link">
    <collision><origin xyz="0 0 0.4"/><geometry><box size="0.12 0.12 0.8"/></geometry></collision>
  </link>
  <joint name="head_joint" type="continuous">
    <parent link="mast_link"/><child link="head_link"/>
    <origin xyz="0 0 0.85"/><axis xyz="0 0 1"/>
  </joint>
  <link name="head_link">
    <collision><geometry><sphere radius="0.1"/></geometry></collision>
  </link>
</robot>
"""
