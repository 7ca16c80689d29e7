"""Speed of the 2D LiDAR simulator: simulated seconds per wall-clock second, with a breakdown.

The scenario is ``scenarios/warehouse.yaml``: a 20 x 15 m warehouse on a 0.05 m map with 23
pallets, 4 racks, a door, 5 people and a forklift, seen by a SICK LMS100 (1 081 beams, 50 Hz) on a
robot driving its survey route. The anchor is real time (1x); the goal is at least 20x. Numba
kernels are compiled (or loaded from cache) by a 1 s warm-up run before anything is timed.

The breakdown comes from the simulator's own counters: *ray casting* (objects present at the
scan time, the analytic casts against edges and circles, the grid kernel), *scan noise* (range
noise and REP 117 limits) and *the rest* (drive, velocity smoother, motion, odometry, bookkeeping).
A second table replays the recorded scan poses and times the grid kernel and the analytic casts
apart. Every figure is the median over ``--rounds`` runs; the machine's other load shows in them.

Usage: ``.venv/bin/python bench/sim_speed.py [--duration 60] [--rounds 3]``.
Writes ``bench/out/sim_speed.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from mapyard.sim.lidar import cast_circles, cast_grid, cast_segments
from mapyard.sim.scenario import load_scenario
from mapyard.sim.simulator import SimRecord, Simulator

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "warehouse.yaml"
OUT = ROOT / "bench" / "out"
GOAL = 20.0


def one_run(duration: float) -> tuple[dict[str, float], SimRecord, Simulator]:
    scenario = load_scenario(SCENARIO.read_text(encoding="utf-8"))
    sim = Simulator.from_scenario(scenario)
    sim.run(1.0)  # warm-up: numba cache, first calls
    for key in sim.timing:
        sim.timing[key] = 0.0
    before = len(sim.record().scans)
    cpu, wall = time.process_time(), time.perf_counter()
    record = sim.run(duration)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    t = sim.timing
    figures = {
        "wall_s": wall,
        "cpu_s": cpu,
        "ray_casting_s": t["ray_casting"],
        "scan_noise_s": t["scan_noise"],
        "rest_s": t["total"] - t["ray_casting"] - t["scan_noise"],
        "scans": float(len(record.scans) - before),
    }
    return figures, record, sim


def replay(record: SimRecord, sim: Simulator) -> dict[str, float]:
    """Per-scan time of the grid kernel and of the analytic casts on the recorded poses."""
    lidar, world = sim.lidar, sim.world
    stamps = record.scans.stamps - lidar.latency
    grid_s = analytic_s = 0.0
    for t, pose in zip(stamps, record.scan_poses, strict=True):
        shapes = world.shapes_at(float(t), scan_height=lidar.mount.height)
        laser = lidar.laser_pose(pose)
        beams = lidar._fan.rotated(float(laser[2]))
        start = time.perf_counter()
        r = np.minimum(
            cast_segments(laser[:2], beams, shapes.segments),
            cast_circles(laser[:2], beams, shapes.circles, lidar.geometry.range_max),
        )
        mid = time.perf_counter()
        cast_grid(world.clear, world.grid, laser[:2], beams.dirs, np.minimum(r, 20.0))
        grid_s += time.perf_counter() - mid
        analytic_s += mid - start
    n = len(stamps)
    return {"analytic_ms_per_scan": 1e3 * analytic_s / n, "grid_ms_per_scan": 1e3 * grid_s / n}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    runs: list[dict[str, float]] = []
    for _ in range(args.rounds):
        figures, record, sim = one_run(args.duration)
        runs.append(figures)
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    parts = replay(record, sim)
    speed = args.duration / med["wall_s"]
    result: dict[str, Any] = {
        "scenario": "warehouse",
        "laser": "lms100 1081 beams 50 Hz",
        "people": sum(a.radius is not None for a in sim.world.agents),
        "moving_boxes": sum(a.size is not None for a in sim.world.agents),
        "duration_s": args.duration,
        "rounds": args.rounds,
        "median": med,
        "sim_s_per_wall_s": speed,
        "sim_s_per_cpu_s": args.duration / med["cpu_s"],
        "replay": parts,
        "goal": GOAL,
    }
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "sim_speed.json").write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    w = med["wall_s"]
    print(f"warehouse, LMS100 at 50 Hz, {result['people']} people, {result['moving_boxes']} "
          f"forklift, {args.duration:.0f} s simulated, median of {args.rounds}")  # fmt: skip
    print(f"  wall {w:.2f} s, cpu {med['cpu_s']:.2f} s")
    print(f"  speed {speed:.1f}x real time (anchor: real time 1x; goal >= {GOAL:.0f}x: "
          f"{'met' if speed >= GOAL else 'NOT met'})")  # fmt: skip
    for name in ("ray_casting_s", "scan_noise_s", "rest_s"):
        label = name[:-2].replace("_", " ")
        print(f"  {label:<12} {med[name]:6.2f} s  {100 * med[name] / w:5.1f} %")
    per_scan = 1e3 * med["ray_casting_s"] / med["scans"]
    print(f"  ray casting per scan {per_scan:.3f} ms: analytic (edges, circles) "
          f"{parts['analytic_ms_per_scan']:.3f} ms, grid kernel {parts['grid_ms_per_scan']:.3f} ms "
          "(replayed), the rest is the objects present at the scan time")  # fmt: skip


if __name__ == "__main__":
    main()
