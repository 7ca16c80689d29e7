"""Speed benchmark of 2D occupancy grid updates: mapyard's GridMapper side by side with OctoMap.

Scans are LMS100-like (1 081 beams over 270°, range_max 20 m) at 0.05 m cells, in two workloads:

* ``warehouse``: ranges ray-cast (numpy) in a synthetic 60 m x 40 m hall with rack rows, pillars
  and 3 m aisles, along a 50 Hz drive through the aisles at 1.5 m/s; 1 cm range noise, beams that
  see nothing within 20 m are max-range (``inf``);
* ``random``: independent uniform ranges 0.5-20 m from random poses on that drive, 5 % max-range.

The anchor is OctoMap's own ``OcTree::insertPointCloud`` (the C++ library, through pyoctomap)
integrating the same scans into a one-voxel-thick tree at the same resolution: returns as points
at z = res / 2, max-range beams as points beyond ``maxrange`` = 20 m (which OctoMap cuts to 20 m
and only clears along, as ``clear_max_range=20`` does for mapyard). In OctoMap's favour, its point
clouds are built before the clock starts and it runs with ``lazy_eval=True`` (pyoctomap otherwise
adds a whole-tree ``updateInnerOccupancy`` after every scan), with one ``updateInnerOccupancy`` at
the end inside the timing. mapyard's time includes turning ranges into end points.

Both run in this process, alternately, ``--rounds`` times, each on a fresh map; figures are medians.
mapyard is timed twice: one ``integrate`` call per scan, and one ``integrate_batch`` call for all.
After the runs the two maps are compared cell by cell (OctoMap's tree written as .ot and read back
with mapyard's codec) and the share of cells with the same state is reported.

Usage: ``.venv/bin/python bench/grid_update.py [--scans 300] [--rounds 5] [--workload both]``.
Writes ``bench/out/grid_update.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mapyard.grid.mapping import GridMapper
from mapyard.octree.insert import finest_voxels
from mapyard.octree.io import read_octree
from mapyard.scan.types import MAX_RANGE, RETURN, ScanBatch, ScanGeometry, range_status

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
RES = 0.05
RATE_HZ = 50.0
LMS100 = ScanGeometry(
    angle_min=-3 * math.pi / 4,
    angle_increment=1.5 * math.pi / 1080,
    num_beams=1081,
    range_min=0.05,
    range_max=20.0,
)


# --- synthetic scans ----------------------------------------------------------------------------
def _boxes() -> NDArray[np.float64]:
    """(B, 4) axis-aligned boxes x0, y0, x1, y1 of a 60 m x 40 m hall: racks and pillars."""
    boxes = []
    for row in range(6):  # rack rows 1.2 m deep, 3 m aisles, two 22 m racks per row
        y0 = 4.0 + row * 4.2
        boxes += [(4.0, y0, 26.0, y0 + 1.2), (32.0, y0, 54.0, y0 + 1.2)]
    boxes += [(x, 1.0, x + 0.4, 1.4) for x in np.arange(6.0, 56.0, 8.0)]  # pillars by the wall
    return np.array(boxes, np.float64)


def _segments() -> NDArray[np.float64]:
    """(S, 4) wall and box edges as segments x0, y0, x1, y1."""
    segs = [(0, 0, 60, 0), (60, 0, 60, 40), (60, 40, 0, 40), (0, 40, 0, 0)]
    for x0, y0, x1, y1 in _boxes():
        segs += [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]
    return np.array(segs, np.float64)


def _drive(num: int) -> NDArray[np.float64]:
    """(num, 3) laser poses at 50 Hz and 1.5 m/s, back and forth through the aisles."""
    aisles = [2.6123 + 4.2 * k for k in range(7)]  # off the cell borders, as a robot would be
    waypoints = []
    for i, y in enumerate(aisles):
        xs = (2.0, 58.0) if i % 2 == 0 else (58.0, 2.0)
        waypoints += [(xs[0], y), (xs[1], y)]
    pts = np.array(waypoints)
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    s = (np.arange(num) * 1.5 / RATE_HZ) % lengths.sum()
    idx = np.searchsorted(np.cumsum(lengths), s, side="right")
    t = (s - np.concatenate([[0], np.cumsum(lengths)])[idx]) / lengths[idx]
    xy = pts[idx] + t[:, None] * seg[idx]
    yaw = np.arctan2(seg[idx, 1], seg[idx, 0]) + 0.2 * np.sin(np.arange(num) / 40.0)
    return np.column_stack([xy, yaw])


def _ray_cast(pose: NDArray[np.float64], segs: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N,) distance to the first segment along each beam, inf if none (vectorised N x S)."""
    a = LMS100.angles + pose[2]
    d = np.stack([np.cos(a), np.sin(a)], 1)[:, None, :]
    p, e = segs[None, :, :2], (segs[:, 2:] - segs[:, :2])[None]
    q = p - pose[None, None, :2]
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (q[..., 0] * e[..., 1] - q[..., 1] * e[..., 0]) / denom
        u = (q[..., 0] * d[..., 1] - q[..., 1] * d[..., 0]) / denom
    t = np.where((np.abs(denom) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1), t, np.inf)
    return np.asarray(t.min(axis=1))


def make_scans(workload: str, num: int, seed: int = 0) -> tuple[ScanBatch, NDArray[np.float64]]:
    """``num`` scans of one workload and their (num, 3) map-frame laser poses."""
    rng = np.random.default_rng(seed)
    poses = _drive(num)
    if workload == "warehouse":
        segs = _segments()
        r = np.stack([_ray_cast(pose, segs) for pose in poses])
        r = r + rng.normal(0.0, 0.01, r.shape)
        r[r >= LMS100.range_max] = np.inf
    else:
        r = rng.uniform(0.5, 20.0, (num, LMS100.num_beams))
        r[rng.random(r.shape) < 0.05] = np.inf
    batch = ScanBatch(stamps=np.arange(num) / RATE_HZ, ranges=r.astype(np.float32), geometry=LMS100)
    return batch, poses


def octomap_clouds(
    batch: ScanBatch, poses: NDArray[np.float64]
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Per scan (points (K, 3), origin (3,)): returns, and max-range beams beyond maxrange."""
    clouds = []
    z = RES / 2
    for ranges, pose in zip(batch.ranges, poses, strict=True):
        status = range_status(ranges, LMS100)
        keep = (status == RETURN) | (status == MAX_RANGE)
        r = np.where(status == RETURN, ranges, 2 * LMS100.range_max)[keep].astype(np.float64)
        a = LMS100.angles[keep] + pose[2]
        pts = np.column_stack(
            [pose[0] + r * np.cos(a), pose[1] + r * np.sin(a), np.full(len(r), z)]
        )
        clouds.append((pts, np.array([pose[0], pose[1], z])))
    return clouds


# --- timed runs ---------------------------------------------------------------------------------
def run_mapyard(
    batch: ScanBatch, poses: NDArray[np.float64], *, batched: bool
) -> tuple[float, Any]:
    mapper = GridMapper(RES, clear_max_range=LMS100.range_max)
    start = time.perf_counter()
    if batched:
        mapper.integrate_batch(batch, poses)
    else:
        for ranges, pose in zip(batch.ranges, poses, strict=True):
            mapper.integrate(ranges, LMS100, pose)
    return time.perf_counter() - start, mapper


def run_octomap(pyoctomap: Any, clouds: list) -> tuple[float, Any]:
    tree = pyoctomap.OcTree(RES)
    start = time.perf_counter()
    for points, origin in clouds:
        tree.insertPointCloud(points, origin, LMS100.range_max, lazy_eval=True)
    tree.updateInnerOccupancy()
    return time.perf_counter() - start, tree


def agreement(mapper: GridMapper, tree: Any) -> dict[str, float]:
    """Share of cells (union of both maps' known cells) with the same state, and same log-odds."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "tree.ot"
        if not tree.write(str(path)):
            raise RuntimeError("pyoctomap could not write the tree")
        keys, values = finest_voxels(read_octree(path))
    kx = (keys >> 32).astype(np.int64) - 32768
    ky = ((keys >> 16) & 0xFFFF).astype(np.int64) - 32768
    theirs = {(int(x), int(y)): v for x, y, v in zip(kx, ky, values, strict=True)}
    k0 = (round(mapper.origin[0] / RES), round(mapper.origin[1] / RES))
    rows, cols = np.nonzero(mapper.known)
    ours = dict(
        zip(zip(cols + k0[0], rows + k0[1], strict=True), mapper.log_odds[rows, cols], strict=True)
    )
    ours = {(int(x), int(y)): v for (x, y), v in ours.items()}
    union = set(ours) | set(theirs)

    def state(cells: dict, key: tuple[int, int]) -> int:
        return -1 if key not in cells else int(cells[key] >= 0)

    same = sum(state(ours, k) == state(theirs, k) for k in union)
    same_value = sum(ours.get(k) == theirs.get(k) for k in union)
    return {
        "cells": len(union),
        "same_state": same / len(union),
        "same_log_odds": same_value / len(union),
    }


def bench_workload(pyoctomap: Any, workload: str, num: int, rounds: int) -> dict[str, Any]:
    batch, poses = make_scans(workload, num)
    clouds = octomap_clouds(batch, poses)
    warm, _ = make_scans(workload, 4, seed=1)
    run_mapyard(warm, _drive(4), batched=False)  # compile or load the numba cache, untimed
    times: dict[str, list[float]] = {"mapyard": [], "mapyard_batch": [], "octomap": []}
    mapper = tree = None
    for _ in range(rounds):
        t, mapper = run_mapyard(batch, poses, batched=False)
        times["mapyard"].append(t)
        t, _ = run_mapyard(batch, poses, batched=True)
        times["mapyard_batch"].append(t)
        t, tree = run_octomap(pyoctomap, clouds)
        times["octomap"].append(t)
    rates = {k: num / statistics.median(v) for k, v in times.items()}
    assert mapper is not None and tree is not None
    return {
        "workload": workload,
        "scans": num,
        "rounds": rounds,
        "scans_per_s": rates,
        "ratio": rates["mapyard"] / rates["octomap"],
        "ratio_batch": rates["mapyard_batch"] / rates["octomap"],
        "real_time_factor_50hz": {k: v / RATE_HZ for k, v in rates.items()},
        "cell_updates_per_scan": mapper.num_updates / mapper.num_scans,
        "grid_shape": list(mapper.log_odds.shape),
        "agreement": agreement(mapper, tree),
    }


def report(result: dict[str, Any]) -> None:
    r, rtf = result["scans_per_s"], result["real_time_factor_50hz"]
    updates = result["cell_updates_per_scan"]
    print(f"\n{result['workload']}: {result['scans']} scans x {LMS100.num_beams} beams")
    print(f"  {updates:.0f} cell updates per scan, median of {result['rounds']} rounds")
    names = {
        "mapyard": "mapyard integrate",
        "mapyard_batch": "mapyard integrate_batch",
        "octomap": "OctoMap insertPointCloud",
    }
    for key, name in names.items():
        print(f"  {name:26s} {r[key]:9.1f} scans/s   {rtf[key]:7.1f}x real time at 50 Hz")
    print(f"  ratio mapyard / OctoMap: {result['ratio']:.1f}x (batch {result['ratio_batch']:.1f}x)")
    a = result["agreement"]
    print(f"  same cell state: {a['same_state']:.6%} of {a['cells']} cells")
    print(f"  same log-odds:   {a['same_log_odds']:.6%}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scans", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--workload", choices=["warehouse", "random", "both"], default="both")
    parser.add_argument("--out", type=Path, default=OUT / "grid_update.json")
    args = parser.parse_args(argv)
    try:
        import pyoctomap
    except ImportError:
        print("bench/grid_update.py: pyoctomap is not installed", file=sys.stderr)
        return 2
    workloads = ["warehouse", "random"] if args.workload == "both" else [args.workload]
    results = [bench_workload(pyoctomap, w, args.scans, args.rounds) for w in workloads]
    for result in results:
        report(result)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
