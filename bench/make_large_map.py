"""Build a large real-derived octree: OctoMap's spherical scan graph inserted at a fine resolution.

At 0.01 m the one spherical scan (10 201 rays of up to 4 m) gives about 5.2 million nodes; the
tree is written as ``bench/out/spherical_fine.bt`` (git-ignored) for the extraction benchmarks.
The script prints each phase with its time, then the tree's nodes and leaves.

Usage: ``.venv/bin/python bench/make_large_map.py [--res 0.01] [--graph FILE] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from mapyard.formats.graph import read_scan_graph
from mapyard.octree.insert import OcTreeBuilder
from mapyard.octree.io import write_octree

ROOT = Path(__file__).resolve().parents[1]
GRAPH = ROOT.parent / "shared" / "data" / "octomap" / "spherical_scan.graph"
OUT = ROOT / "bench" / "out" / "spherical_fine.bt"


class Clock:
    """Prints a phase as it starts and its duration when it ends."""

    def __init__(self) -> None:
        self.start = time.perf_counter()

    def phase(self, name: str) -> float:
        now = time.perf_counter()
        print(f"  {name:<28}", end="", flush=True)
        return now

    def done(self, since: float, note: str = "") -> None:
        print(f"{time.perf_counter() - since:7.2f} s  {note}", flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--res", type=float, default=0.01)
    parser.add_argument("--graph", type=Path, default=GRAPH)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    if not args.graph.exists():
        print(f"{args.graph} not found (the shared real data)", file=sys.stderr)
        return 2
    clock = Clock()
    print(f"building {args.out} from {args.graph.name} at {args.res} m")
    t = clock.phase("read graph")
    graph = read_scan_graph(args.graph)
    clock.done(t, f"{len(graph)} scans, {graph.num_points} points")
    builder = OcTreeBuilder(args.res)
    for i, (points, origin) in enumerate(graph.scans()):
        t = clock.phase(f"insert scan {i + 1}/{len(graph)}")
        builder.add_scan(points, origin)
        clock.done(t, f"{builder.num_voxels} voxels known")
    t = clock.phase("prune")
    tree = builder.to_tree()
    clock.done(t, f"{tree.num_leaves} leaves")
    t = clock.phase("count nodes")
    nodes = tree.num_nodes()
    clock.done(t, f"{nodes} nodes")
    t = clock.phase("write .bt")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_octree(tree, args.out)
    clock.done(t, f"{args.out.stat().st_size} bytes")
    total = time.perf_counter() - clock.start
    print(f"nodes {nodes}  leaves {tree.num_leaves}  total {total:.1f} s  -> {args.out}")
    if nodes < 5_000_000:
        print(f"warning: fewer than 5 million nodes at {args.res} m; use a finer --res")
    return 0


if __name__ == "__main__":
    sys.exit(main())
