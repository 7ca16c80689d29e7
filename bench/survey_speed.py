"""Speed of the whole survey pipeline on simulated LMS100 data (50 Hz x 1 081 beams) vs real time.

The anchor is real time: a survey must keep up with the laser, and the goal is 20x real time on
one core, periodic clustering included. ``warehouse.yaml`` is simulated first (not timed); then
the scans go through ``Survey.add_scans`` in 1 s batches, as a live survey would receive them,
with a clustering pass every ``tracking.cluster_interval`` (1 s) and the areas measured as
configured, and a final ``areas()``. Times are the process's CPU time (``time.process_time``,
one thread: numba kernels run single-threaded), so other load on a shared machine does not
count; wall time is reported beside it. For context the grid mapper's exact Amanatides-Woo
traversal of every beam (``GridMapper.integrate_batch``) is timed on the same scans.

Usage: ``.venv/bin/python bench/survey_speed.py [--duration 180] [--rounds 3]``.
Writes ``bench/out/survey_speed.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

from mapyard.formats.survey_runs import chunks, simulate
from mapyard.grid.mapping import GridMapper
from mapyard.sim.scenario import load_scenario
from mapyard.survey.pipeline import Survey
from mapyard.survey.poses import laser_poses

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"


def _clock() -> tuple[float, float]:
    return time.process_time(), time.perf_counter()


def survey_once(record: Any) -> dict[str, Any]:
    """One survey of the whole record: CPU and wall seconds, per-stage CPU, what it found."""
    poses = laser_poses(record.scan_poses, record.mount)
    survey = Survey(record.grid)
    cpu0, wall0 = _clock()
    start = 0
    for batch in chunks(record.scans, 50):
        survey.add_scans(batch, poses[start : start + len(batch)])
        start += len(batch)
    areas = survey.areas()
    cpu1, wall1 = _clock()
    return {
        "cpu_s": cpu1 - cpu0,
        "wall_s": wall1 - wall0,
        "stages_wall_s": dict(survey.timing),
        "passes": survey.num_passes,
        "areas": len(areas),
        "evidence_cells": survey.grid.evidence_cells,
    }


def grid_once(record: Any) -> float:
    mapper = GridMapper(record.grid.resolution, clear_max_range=20.0)
    poses = laser_poses(record.scan_poses, record.mount)
    cpu0, _ = _clock()
    mapper.integrate_batch(record.scans, poses)
    return time.process_time() - cpu0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=180.0, help="simulated seconds")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    scenario = load_scenario((ROOT / "scenarios" / "warehouse.yaml").read_text())
    record = simulate(scenario, 42, args.duration)
    seconds = float(record.scans.stamps[-1] - record.scans.stamps[0]) + 0.02
    warm = chunks(record.scans, 100)
    Survey(record.grid).add_scans(next(warm), laser_poses(record.scan_poses[:100], record.mount))
    GridMapper(0.05).integrate_batch(next(warm), record.scan_poses[100:200])  # compile
    runs = [survey_once(record) for _ in range(args.rounds)]
    grid = [grid_once(record) for _ in range(args.rounds)]
    cpu = statistics.median(r["cpu_s"] for r in runs)
    result = {
        "scenario": "warehouse.yaml (seed 42)",
        "data_seconds": seconds,
        "scans": len(record.scans),
        "beams": record.scans.geometry.num_beams,
        "survey_cpu_s": cpu,
        "survey_wall_s": statistics.median(r["wall_s"] for r in runs),
        "realtime_factor_cpu": seconds / cpu,
        "goal_realtime_factor": 20.0,
        "grid_traversal_cpu_s": statistics.median(grid),
        "grid_traversal_realtime_factor": seconds / statistics.median(grid),
        "runs": runs,
    }
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "survey_speed.json").write_text(json.dumps(result, indent=2))
    print(
        f"survey: {seconds:.0f} s of LMS100 data ({len(record.scans)} scans) in {cpu:.2f} s CPU "
        f"= {seconds / cpu:.1f}x real time (goal 20x); stages (wall) {runs[0]['stages_wall_s']}; "
        f"grid-mapper traversal alone {seconds / statistics.median(grid):.1f}x"
    )


if __name__ == "__main__":
    main()
