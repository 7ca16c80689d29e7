"""Body of ``mapyard log info LOG``: what a laser log holds (topics, counts, clock, frames)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from rich.console import Console
from rich.table import Table

from mapyard.formats.laserlog import LogInfo
from mapyard.formats.log import open_log

console = Console()


def _summary(info: LogInfo) -> Table:
    table = Table(title=Path(info.path).name, show_header=False)
    table.add_row("format", info.format)
    duration = info.duration
    clock = "no usable clock (line order)" if duration is None else f"{duration:.3f} s"
    table.add_row("duration", clock)
    table.add_row("scans", f"{info.scan_count} on {info.scan_topic}")
    g = info.geometry
    if g is not None:
        span = math.degrees(g.angle_increment * (g.num_beams - 1))
        table.add_row(
            "scan geometry",
            f"{g.num_beams} beams, from {math.degrees(g.angle_min):.2f}° over {span:.2f}° "
            f"(step {math.degrees(g.angle_increment):.4f}°), range {g.range_min:g}–"
            f"{g.range_max:g} m",
        )
    table.add_row("odometry", info.odometry_source or "none")
    table.add_row("reference", info.reference_source or "none")
    if info.mount is not None:
        x, y, yaw = info.mount.pose
        flipped = ", upside down" if info.mount.upside_down else ""
        table.add_row(
            "laser mount",
            f"x {x:.3f} m, y {y:.3f} m, yaw {math.degrees(yaw):.2f}°, "
            f"height {info.mount.height:.3f} m{flipped}",
        )
    table.add_row("frames", ", ".join(f"{p} → {c}" for p, c in info.frames) or "none")
    return table


def log_info_command(path: Path, json_output: bool) -> int:
    """Print the summary of a laser log as tables (or JSON); returns the exit code."""
    with open_log(path) as log:
        info = log.info()
    if json_output:
        print(json.dumps(info.to_dict(), indent=2))  # noqa: T201
        return 0
    console.print(_summary(info))
    topics = Table(title="topics")
    for column in ("topic", "type", "messages"):
        topics.add_column(column, justify="right" if column == "messages" else "left")
    for t in info.topics:
        topics.add_row(t.name, t.msgtype, str(t.count))
    console.print(topics)
    for note in info.notes:
        console.print(f"[yellow]note:[/] {note}", highlight=False)
    return 0
