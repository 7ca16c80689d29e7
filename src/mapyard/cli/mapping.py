"""Body of ``mapyard map-from-log``: a map_server map from a laser log and a trajectory."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

from mapyard.errors import LogFormatError, ParameterError
from mapyard.formats.laserlog import LaserLog
from mapyard.formats.log import open_log
from mapyard.geometry import se2
from mapyard.grid.config import MappingConfig
from mapyard.grid.mapping import GridMapper
from mapyard.scan.odometry import AlignedScans
from mapyard.scan.types import LaserScan, Trajectory

console = Console(stderr=True)
CHUNK = 64


def _trajectory(log: LaserLog, poses: str) -> Trajectory:
    if poses == "odom":
        return log.odometry()
    reference = log.reference()
    if reference is None:
        what = "a reference trajectory" if poses == "log" else f"poses on {poses}"
        raise LogFormatError(f"{log.path}: the log has no {what}; try --poses odom")
    return reference


def map_from_log_command(
    log_path: Path,
    output: Path,
    *,
    poses: str,
    config: MappingConfig,
    offset_s: float,
    scan_topic: str | None,
    max_scans: int | None,
) -> int:
    """Integrate every scan of the log at its interpolated pose and save the map."""
    if output.suffix.lower() not in (".yaml", ".yml"):
        raise ParameterError(f"--output must be MAP.yaml, got {output}")
    pose_topic = None if poses in ("odom", "log") else poses
    t0 = time.perf_counter()
    with open_log(log_path, scan_topic=scan_topic, pose_topic=pose_topic) as log:
        info = log.info()
        trajectory = _trajectory(log, poses)
        mapper = GridMapper.from_config(config)
        mount = np.array(log.mount.pose)
        total = info.scan_count if max_scans is None else min(max_scans, info.scan_count)
        aligned = AlignedScans(log.scans(), trajectory, offset_s=offset_s)
        columns = (*Progress.get_default_columns()[:-1], MofNCompleteColumn(), TimeElapsedColumn())
        with Progress(*columns, BarColumn(bar_width=None), console=console, transient=True) as bar:
            task = bar.add_task("integrating scans", total=total)
            chunk: list[tuple[LaserScan, np.ndarray]] = []
            for scan, pose in aligned:
                chunk.append((scan, pose))
                if len(chunk) == CHUNK or mapper.num_scans + len(chunk) >= total:
                    _integrate(mapper, chunk, mount)
                    bar.update(task, completed=mapper.num_scans)
                    chunk = []
                if mapper.num_scans >= total:
                    break
            _integrate(mapper, chunk, mount)
        notes = list(log.notes)
    grid = mapper.to_occupancy_grid()
    output.parent.mkdir(parents=True, exist_ok=True)
    grid.save(output)
    counts = grid.counts()
    record = {
        "log": str(log_path),
        "poses": poses,
        "offset_s": offset_s,
        "config": config.model_dump(),
        "scans_integrated": mapper.num_scans,
        "scans_outside_trajectory": aligned.skipped_before + aligned.skipped_after,
        "cells": counts,
        "notes": notes,
        "seconds": round(time.perf_counter() - t0, 3),
    }
    output.with_suffix(".json").write_text(json.dumps(record, indent=2))
    outside = record["scans_outside_trajectory"]
    Console().print(
        f"{log_path.name}: {mapper.num_scans} scans at their {poses} poses -> {output}: "
        f"{grid.width}x{grid.height} cells at {grid.resolution:g} m, "
        f"{counts['occupied']} occupied, {counts['free']} free "
        f"({outside} scans outside the trajectory, {record['seconds']} s)",
        highlight=False,
    )
    for note in notes:
        console.print(f"note: {note}", highlight=False)
    return 0


def _integrate(
    mapper: GridMapper, chunk: list[tuple[LaserScan, np.ndarray]], mount: np.ndarray
) -> None:
    """One batch call per chunk of scans of equal geometry (the laser pose = base ⊕ mount)."""
    if not chunk:
        return
    geometry = chunk[0][0].geometry
    same = [(s, p) for s, p in chunk if s.geometry == geometry]
    ranges = np.stack([s.ranges for s, _ in same])
    base = np.stack([p for _, p in same])
    mapper.integrate_ranges(ranges, geometry, se2.compose(base, mount))
