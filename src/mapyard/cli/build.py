"""Body of ``mapyard build``: an octree from a scan graph or a point cloud."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

from mapyard.errors import ParameterError
from mapyard.formats.graph import read_scan_graph
from mapyard.formats.pointcloud import read_point_cloud
from mapyard.octree import write_octree
from mapyard.octree.insert import OcTreeBuilder

console = Console()


def build_command(
    source: Path,
    output: Path,
    *,
    resolution: float,
    max_range: float,
    origin: tuple[float, float, float] | None,
) -> int:
    """Insert every scan of ``source`` (``.graph``, ``.pcd``, ``.ply``) into a new octree."""
    t0 = time.perf_counter()
    builder = OcTreeBuilder(resolution, max_range=max_range)
    suffixes = [s.lower() for s in source.suffixes]
    if ".graph" in suffixes:
        graph = read_scan_graph(source)
        scans = list(graph.scans())
    else:
        if origin is None:
            raise ParameterError("a point cloud needs its sensor origin: --origin X Y Z (metres)")
        scans = [(read_point_cloud(source), np.asarray(origin, dtype=np.float64))]
    total_points = sum(len(points) for points, _ in scans)
    columns = (*Progress.get_default_columns()[:-1], MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, BarColumn(bar_width=None), console=console, transient=True) as bar:
        task = bar.add_task("inserting points", total=total_points)
        done = 0
        for points, sensor in scans:

            def report(n: int, _total: int, base: int = done) -> None:
                bar.update(task, completed=base + n)

            builder.add_scan(points, sensor, progress=report)
            done += len(points)
            bar.update(task, completed=done)
    with console.status("pruning and writing"):
        tree = builder.to_tree()
        write_octree(tree, output)
    console.print(
        f"{source.name}: {len(scans)} scans, {total_points} points -> {output}: "
        f"{tree.num_leaves} leaves at {resolution:g} m, {int(tree.occupied.sum())} occupied, "
        f"{builder.num_skipped} rays out of range, {time.perf_counter() - t0:.2f} s",
        highlight=False,
    )
    return 0
