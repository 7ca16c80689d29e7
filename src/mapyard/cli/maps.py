"""Bodies of the map commands: ``info``, ``extract``, ``demo``."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from mapyard.errors import ParameterError
from mapyard.extraction import (
    ExtractionConfig,
    map_parameters,
    maps_for,
    project_map,
    scale_map,
    slice_map,
)
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.octree import read_octree, write_octree
from mapyard.octree.stats import tree_info

console = Console()


def parse_joints(items: list[str]) -> dict[str, float]:
    """``["torso=0.3", ...]`` to ``{"torso": 0.3}``."""
    joints: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            joints[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise ParameterError(f"--joint takes NAME=VALUE with a number, got {item!r}")
    return joints


def info_command(path: Path, json_output: bool) -> int:
    tree = read_octree(path)
    info = tree_info(tree)
    if json_output:
        print(json.dumps(info, indent=2))  # noqa: T201
        return 0
    table = Table(title=f"{path.name}", show_header=False)
    for key, value in info.items():
        if key == "depth_histogram":
            value = ", ".join(f"{d}: {c}" for d, c in value.items())
        elif isinstance(value, list):
            value = "(" + ", ".join(f"{v:.3f}" for v in value) + ")"
        elif isinstance(value, float):
            value = f"{value:.4g} m"
        elif value is None:
            value = "not seen"
        table.add_row(key.replace("_", " "), str(value))
    console.print(table)
    return 0


def _save(grid: OccupancyGrid, yaml_path: Path, png: bool) -> None:
    grid.save(yaml_path)
    if png:
        from mapyard.grid.io import encode_png, trinary_pixels

        yaml_path.with_suffix(".png").write_bytes(encode_png(trinary_pixels(grid)))


def _describe(name: str, grid: OccupancyGrid, path: Path) -> str:
    c = grid.counts()
    return (
        f"{name}: {grid.width}x{grid.height} cells at {grid.resolution:g} m, "
        f"{c['occupied']} occupied, {c['free']} free, {c['unknown']} unknown -> {path}"
    )


def extract_command(
    map_path: Path,
    output: Path,
    *,
    slice_z: float | None,
    band: tuple[float, float] | None,
    robot: Path | None,
    laser: str | None,
    joints: list[str],
    package_paths: list[Path],
    options: dict[str, Any],
    scale: bool,
    png: bool,
) -> int:
    chosen = sum(x is not None for x in (slice_z, band, robot))
    if chosen != 1:
        raise ParameterError("give exactly one of --slice Z, --band ZMIN ZMAX, --robot ROBOT")
    config = ExtractionConfig(**options)
    t0 = time.perf_counter()
    tree = read_octree(map_path)
    kw: dict[str, Any] = {"threshold": config.threshold, "max_depth": config.max_depth}
    record: dict[str, Any] = {"map": str(map_path), "config": config.model_dump()}
    if robot is not None:
        record |= _robot_maps(tree, robot, laser, joints, package_paths, config, output, png)
    else:
        if output.suffix.lower() not in (".yaml", ".yml"):
            raise ParameterError(f"--output must be OUT.yaml for --slice/--band, got {output}")
        output.parent.mkdir(parents=True, exist_ok=True)
        if slice_z is not None:
            grid = slice_map(tree, config.floor + slice_z, **kw)
            record["slice_z"] = config.floor + slice_z
        else:
            assert band is not None
            grid = project_map(tree, config.floor + band[0], config.floor + band[1], **kw)
            record["band"] = [config.floor + band[0], config.floor + band[1]]
            if scale:
                scale_map(tree, *record["band"], max_depth=config.max_depth).save(
                    output.with_name(output.stem + "_scale.yaml"), mode="scale"
                )
        _save(grid, output, png)
        console.print(_describe("map", grid, output))
    record["seconds"] = round(time.perf_counter() - t0, 4)
    config_path = (output if robot is not None else output.parent) / (
        "maps.json" if robot is not None else output.stem + ".json"
    )
    config_path.write_text(json.dumps(record, indent=2))
    return 0


def _robot_maps(
    tree: Any,
    robot_path: Path,
    laser: str | None,
    joints: list[str],
    package_paths: list[Path],
    config: ExtractionConfig,
    out: Path,
    png: bool,
) -> dict[str, Any]:
    from mapyard.robot import load_robot

    model = load_robot(robot_path, parse_joints(joints), package_paths=package_paths)
    params = map_parameters(
        model,
        laser,
        floor=config.floor,
        clearance=config.clearance,
        threshold=config.threshold,
        max_depth=config.max_depth,
    )
    maps = maps_for(tree, params)
    out.mkdir(parents=True, exist_ok=True)
    console.print(
        f"robot {robot_path.name}: laser [bold]{params.laser}[/] at {params.laser_height:.3f} m "
        f"above the floor; height band {params.band_low:.3f}..{params.band_high:.3f} m; "
        f"navigation band {params.z_min:.3f}..{params.z_max:.3f} m (map frame)",
        highlight=False,
    )
    for name, grid in (("localization", maps.localization), ("navigation", maps.navigation)):
        path = out / f"{name}.yaml"
        _save(grid, path, png)
        console.print(_describe(name, grid, path), highlight=False)
    return {"robot": str(robot_path), "parameters": params.as_dict()}


def demo_command(out: Path, resolution: float) -> int:
    """Generate the sample room and robot into ``out`` and extract the robot's maps there."""
    from mapyard.sim.sample import sample_environment, sample_robot_urdf

    out.mkdir(parents=True, exist_ok=True)
    with console.status("building the sample warehouse room"):
        tree = sample_environment(resolution)
    room = write_octree(tree, out / "sample_room.bt")
    write_octree(tree, out / "sample_room.ot")
    urdf = out / "yardbot.urdf"
    urdf.write_text(sample_robot_urdf())
    console.print(f"wrote {room} ({tree.num_nodes()} nodes) and {urdf}", highlight=False)
    info_command(room, json_output=False)
    code = extract_command(
        room,
        out / "yardbot",
        slice_z=None,
        band=None,
        robot=urdf,
        laser=None,
        joints=[],
        package_paths=[],
        options={},
        scale=False,
        png=True,
    )
    console.print(
        f"open {out / 'yardbot' / 'localization.yaml'} with map_server, or the PNGs beside it"
    )
    return code
