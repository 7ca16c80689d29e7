"""Bodies of the robot commands: ``mapyard robot ROBOT`` and ``mapyard srdl ROBOT.urdf``.

Exit codes: 0 success, 1 the robot description is unusable (the message says why), 2 the output
could not be written.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from mapyard.errors import RobotModelError
from mapyard.robot import load_robot, robot_summary, write_srdl


def _vector(values: Sequence[float], unit: str) -> str:
    return "(" + ", ".join(f"{v:.4f}" for v in values) + f") {unit}"


def _laser_rows(summary: dict[str, Any]) -> list[tuple[str, str]]:
    laser = summary["laser"]
    if laser is None:
        return [("laser", "none found (give --laser LINK)")]
    height = laser["height_above_floor"]
    return [
        ("laser link", laser["link"] + ("" if laser["horizontal"] else " (tilted)")),
        ("laser xyz", _vector(laser["xyz"], "m")),
        ("laser rpy", _vector(laser["rpy"], "rad")),
        ("laser above floor", "unknown" if height is None else f"{height:.4f} m"),
    ]


def _geometry_rows(summary: dict[str, Any]) -> list[tuple[str, str]]:
    floor = summary["floor_height"]
    rows = [("floor z", "unknown" if floor is None else f"{floor:.4f} m ({summary['floor_rule']})")]
    band, footprint = summary["height_band"], summary["footprint"]
    if band is None:
        return [*rows, ("height band", "no collision geometry")]
    rows.append(("height band z", f"{band['z_min']:.4f} .. {band['z_max']:.4f} m"))
    if band["above_floor"] is not None:
        low, high = band["above_floor"]
        rows.append(("band above floor", f"{low:.4f} .. {high:.4f} m"))
    rows.append(("footprint radius", f"{footprint['radius']:.4f} m"))
    rows.append(("footprint polygon", f"{len(footprint['polygon'])} vertices"))
    return rows


def _table(summary: dict[str, Any]) -> Table:
    table = Table(title=f"robot {escape(summary['robot'])}", show_header=False)
    moved = {k: v for k, v in summary["joint_state"].items() if v != 0.0}
    rows = [
        ("source", summary["source"]),
        ("root link", summary["root_link"]),
        ("laser candidates", ", ".join(summary["laser_candidates"]) or "none"),
        *_laser_rows(summary),
        *_geometry_rows(summary),
        ("joints off zero", ", ".join(f"{k}={v:g}" for k, v in moved.items()) or "none"),
        ("unresolved meshes", str(len(summary["unresolved_meshes"]))),
    ]
    for key, value in rows:
        table.add_row(key, escape(value))
    return table


def robot_command(
    path: Path,
    laser: str | None,
    joints: Mapping[str, float],
    package_paths: Sequence[Path],
    json_output: bool,
    *,
    console: Console | None = None,
) -> int:
    """Print laser pose, floor, height band, footprint and unresolved meshes of a robot file."""
    out = console or Console()
    try:
        model = load_robot(path, dict(joints), package_paths=list(package_paths))
        summary = robot_summary(model, laser)
    except RobotModelError as exc:
        Console(stderr=True).print(f"[red]error:[/] {escape(str(exc))}")
        return 1
    if json_output:
        out.out(json.dumps(summary, indent=2), highlight=False)
        return 0
    out.print(_table(summary))
    missing = summary["unresolved_meshes"]
    if missing:
        out.print(
            f"[yellow]{len(missing)} collision meshes not found[/] (band and footprint leave them "
            "out; add --package-path):"
        )
        for item in missing[:20]:
            line = f"  {escape(item['link'])}: {escape(item['filename'])}"
            out.print(line, highlight=False, soft_wrap=True)
        if len(missing) > 20:
            out.print(f"  ... and {len(missing) - 20} more")
    return 0


def _write_atomically(path: Path, text: str) -> None:
    handle, tmp = tempfile.mkstemp(dir=path.parent or Path("."), prefix=f".{path.name}.")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def srdl_command(
    urdf_path: Path,
    output_path: Path | None,
    *,
    package_paths: Sequence[Path] = (),
    joints: Mapping[str, float] | None = None,
) -> int:
    """Write the SRDL of a URDF/xacro robot to ``output_path`` (stdout when ``None`` or ``-``)."""
    err = Console(stderr=True)
    try:
        text = write_srdl(load_robot(urdf_path, joints, package_paths=list(package_paths)))
    except RobotModelError as exc:
        err.print(f"[red]error:[/] {escape(str(exc))}")
        return 1
    if output_path is None or str(output_path) == "-":
        sys.stdout.write(text)
        return 0
    try:
        _write_atomically(Path(output_path), text)
    except OSError as exc:
        err.print(f"[red]error:[/] cannot write {escape(str(output_path))}: {escape(str(exc))}")
        return 2
    err.print(f"wrote {len(text.encode('utf-8'))} bytes of SRDL to {escape(str(output_path))}")
    return 0
