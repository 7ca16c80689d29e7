"""Agreement of mapyard's scan insertion with OctoMap's ``graph2tree`` on the same scan graph.

For each resolution, ``graph2tree -i GRAPH -o OUT.bt -res RES -m MAX_RANGE`` builds OctoMap's tree
(it inserts every node with ``insertPointCloud(scan, origin, maxrange)`` and the default sensor
model, prunes as it goes, and writes the full log-odds tree as ``OUT.bt.ot`` before turning it
into maximum likelihood for the ``.bt``). mapyard reads the same graph and calls ``insert_scans``.
Both trees are expanded to their finest voxels; over the union of known voxels the script reports
the share whose state (occupied / free / unknown) agrees and the share with equal log-odds, plus
both build times (graph2tree's own "time to insert scans" and mapyard's wall clock after a warm-up).

Usage: ``.venv/bin/python bench/graph_agreement.py [--graph FILE] [--res 0.1 0.05 0.02]
[--max-range -1]``. Needs ``graph2tree`` (Debian package ``octomap-tools``).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mapyard.formats.graph import read_scan_graph
from mapyard.octree.insert import finest_voxels, insert_scans
from mapyard.octree.io import read_octree

ROOT = Path(__file__).resolve().parents[1]
GRAPH = ROOT.parent / "shared" / "data" / "octomap" / "spherical_scan.graph"


def states(keys: np.ndarray, values: np.ndarray, union: np.ndarray) -> np.ndarray:
    """-1 free, 0 unknown, 1 occupied (OctoMap's threshold 0.5, i.e. log-odds >= 0)."""
    out = np.zeros(len(union), np.int8)
    out[np.searchsorted(union, keys)] = np.where(values >= 0, 1, -1)
    return out


def compare(graph: Path, res: float, max_range: float, exe: str) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "ref.bt"
        cmd = [exe, "-i", str(graph), "-o", str(out), "-res", str(res), "-m", str(max_range)]
        log = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        ref_keys, ref_values = finest_voxels(read_octree(f"{out}.ot"), max_voxels=1 << 30)
    found = re.search(r"time to insert scans: ([0-9.e+-]+) sec", log)
    octomap_s = float(found.group(1)) if found else float("nan")
    scans = list(read_scan_graph(graph).scans())
    start = time.perf_counter()
    tree = insert_scans(scans, res, max_range=max_range)
    mapyard_s = time.perf_counter() - start
    keys, values = finest_voxels(tree, max_voxels=1 << 30)
    union = np.union1d(keys, ref_keys)
    agree = states(keys, values, union) == states(ref_keys, ref_values, union)
    same_values = len(keys) == len(ref_keys) and np.array_equal(keys, ref_keys)
    equal = float(np.mean(values == ref_values)) if same_values else float("nan")
    return {
        "voxels": float(len(union)),
        "state_agreement": float(np.mean(agree)) if len(union) else 1.0,
        "log_odds_equal": equal,
        "leaves": float(tree.num_leaves),
        "octomap_s": octomap_s,
        "mapyard_s": mapyard_s,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--graph", type=Path, default=GRAPH)
    parser.add_argument("--res", type=float, nargs="+", default=[0.1, 0.05, 0.02])
    parser.add_argument("--max-range", type=float, default=-1.0)
    args = parser.parse_args()
    exe = shutil.which("graph2tree")
    if exe is None:
        print("graph2tree not found: apt-get install octomap-tools", file=sys.stderr)
        return 2
    if not args.graph.exists():
        print(f"{args.graph} not found", file=sys.stderr)
        return 2
    warm = read_scan_graph(args.graph).nodes[0]
    insert_scans([(warm.world_points()[:10], warm.origin)], 0.1)  # compile / load the kernels
    print(f"graph {args.graph.name}, max range {args.max_range} m")
    print(f"{'res m':>7} {'voxels':>10} {'leaves':>9} {'state agree':>12} {'log-odds eq':>12} "
          f"{'graph2tree s':>13} {'mapyard s':>10}")  # fmt: skip
    for res in args.res:
        r = compare(args.graph, res, args.max_range, exe)
        print(
            f"{res:7.3f} {int(r['voxels']):10d} {int(r['leaves']):9d} "
            f"{r['state_agreement']:12.4%} {r['log_odds_equal']:12.4%} "
            f"{r['octomap_s']:13.3f} {r['mapyard_s']:10.3f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
