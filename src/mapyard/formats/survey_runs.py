"""Runs of the survey on simulated scenarios and recorded logs: the glue between the simulator,
log readers and the survey core, which never import each other (``survey`` and ``sim`` are
siblings in the core layer). No printing: callers pass progress callbacks.

``survey_scenario`` simulates a scenario and surveys the run with a pose source
(``ground-truth`` or ``odometry``); ``eval_runs`` repeats that over seeds and shifted robot
paths and compares each survey with the scenario's ground truth (``survey.evaluate``);
``feed`` streams scan batches with poses from any ``PoseSource`` into a ``Survey``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from mapyard.errors import ParameterError
from mapyard.scan.types import ScanBatch, SensorMount, Trajectory
from mapyard.sim.scenario import Scenario, load_scenario
from mapyard.sim.simulator import SimRecord, Simulator
from mapyard.survey.config import SurveyConfig
from mapyard.survey.evaluate import RunResult, TruthObject, evaluate
from mapyard.survey.pipeline import Survey
from mapyard.survey.poses import (
    PoseSource,
    TrajectoryPoses,
    laser_poses,
    mounted_geometry,
    odometry_poses,
)

CHUNK = 250  # scans per survey call
Progressed = Callable[[float], None]


def truth_of(scenario: Scenario, mount: SensorMount) -> list[TruthObject]:
    """The objects new to the survey that the laser can see (taller than its mount)."""
    heights = {o.id: o.height for o in scenario.config.objects}
    return [
        TruthObject(o.id, o.kind, o.polygon, o.area, o.centroid, o.present_from, o.present_until)
        for o in scenario.ground_truth()
        if not o.static_in_base_map and heights.get(o.id, 1.0) > mount.height
    ]


def feed(
    survey: Survey,
    batches: Iterator[ScanBatch],
    source: PoseSource,
    mount: SensorMount,
    on_scans: Progressed | None = None,
) -> int:
    """Survey every batch with the poses of ``source``; returns the scans without a pose."""
    skipped = 0
    for batch in batches:
        lookup = source.poses_for(batch)
        keep = np.flatnonzero(lookup.valid)
        skipped += len(batch) - len(keep)
        if len(keep):
            sub = ScanBatch(
                batch.stamps[keep],
                batch.ranges[keep],
                mounted_geometry(batch.geometry, mount),
                batch.frame_id,
            )
            survey.add_scans(sub, laser_poses(lookup.poses[keep], mount))
        if on_scans is not None:
            on_scans(float(len(batch)))
    return skipped


def chunks(batch: ScanBatch, size: int = CHUNK) -> Iterator[ScanBatch]:
    for i in range(0, len(batch), size):
        yield ScanBatch(
            batch.stamps[i : i + size], batch.ranges[i : i + size], batch.geometry, batch.frame_id
        )


def simulate(
    scenario: Scenario, seed: int | None, duration: float | None, on_time: Progressed | None = None
) -> SimRecord:
    sim = Simulator.from_scenario(scenario, rng=seed)
    total = scenario.config.duration if duration is None else float(duration)
    while sim.time < total - 1e-9:
        sim.step(max(1, round(min(1.0, total - sim.time) / sim.tick)) * sim.tick)
        if on_time is not None:
            on_time(sim.time)
    return sim.record()


def scenario_poses(record: SimRecord, poses: str, scenario: Scenario) -> PoseSource:
    """``ground-truth``: the true pose at each scan; ``odometry``: dead reckoning from the start."""
    if poses == "ground-truth":
        truth = Trajectory(record.scans.stamps, record.scan_poses, "map", "base_link")
        return TrajectoryPoses(truth, name="simulator ground truth")
    if poses == "odometry":
        lag = scenario.config.robot.odometry.latency - scenario.config.lidar.latency
        return odometry_poses(record.odometry, scenario.config.robot.start, offset_s=lag)
    raise ParameterError(f"--poses must be ground-truth or odometry for a scenario, got {poses!r}")


def survey_scenario(
    scenario: Scenario,
    config: SurveyConfig,
    *,
    seed: int | None,
    poses: str = "ground-truth",
    duration: float | None = None,
    on_time: Progressed | None = None,
    on_scans: Progressed | None = None,
) -> tuple[Survey, SimRecord, PoseSource]:
    """Simulate a scenario (``on_time(t)`` as it goes) and survey the run (``on_scans(n)``)."""
    record = simulate(scenario, seed, duration, on_time)
    survey = Survey.from_config(config, record.grid)
    source = scenario_poses(record, poses, scenario)
    feed(survey, chunks(record.scans), source, record.mount, on_scans)
    return survey, record, source


def log_poses(
    log: Any,
    poses: str,
    start: tuple[float, float, float] | None,
    frame_to_map: tuple[float, float, float],
    offset: float,
) -> PoseSource:
    """The pose source of a log: its reference trajectory, or odometry placed at ``start``."""
    if poses == "reference":
        ref = log.reference()
        if ref is None:
            raise ParameterError("the log has no reference trajectory: use --poses odometry")
        return TrajectoryPoses(
            ref,
            T_map_frame=frame_to_map,
            offset_s=offset,
            name=f"log reference {ref.frame_id} -> {ref.child_frame_id}",
        )
    if poses == "odometry":
        if start is None:
            raise ParameterError("--poses odometry needs --start X Y YAW (map frame)")
        return odometry_poses(log.odometry(), start, offset_s=offset)
    raise ParameterError(f"--poses must be reference or odometry for a log, got {poses!r}")


def log_batches(log: Any, notes: list[str]) -> Iterator[ScanBatch]:
    stamps: list[float] = []
    rows: list[Any] = []
    geometry = None
    for scan in log.scans():
        if geometry is None:
            geometry = scan.geometry
        if scan.geometry != geometry:
            notes.append("skipped a scan whose beam layout differs from the first")
            continue
        stamps.append(scan.stamp)
        rows.append(scan.ranges)
        if len(rows) == CHUNK:
            yield ScanBatch(np.array(stamps), np.stack(rows), geometry, scan.frame_id)
            stamps, rows = [], []
    if rows and geometry is not None:
        yield ScanBatch(np.array(stamps), np.stack(rows), geometry)


def shifted(scenario: Scenario, offset: tuple[float, float]) -> Scenario:
    """The scenario with the robot's start and waypoints moved by ``offset`` (metres)."""
    if offset == (0.0, 0.0):
        return scenario
    doc = scenario.config.model_dump(mode="json")
    dx, dy = offset
    doc["robot"]["start"] = [
        doc["robot"]["start"][0] + dx,
        doc["robot"]["start"][1] + dy,
        doc["robot"]["start"][2],
    ]
    drive = doc.get("drive")
    if drive and drive.get("kind") == "waypoints":
        drive["waypoints"] = [[x + dx, y + dy] for x, y in drive["waypoints"]]
    base = scenario.structure if scenario.config.map.kind == "file" else None
    return load_scenario(doc, base_map=base)


def eval_runs(
    scenario: Scenario,
    config: SurveyConfig,
    seeds: list[int],
    offsets: list[tuple[float, float]],
    poses: str = "ground-truth",
    on_run: Progressed | None = None,
) -> list[tuple[int, tuple[float, float], RunResult]]:
    """Simulate and survey ``scenario`` for every seed and path offset; compare with the truth."""
    results = []
    for offset in offsets:
        moved = shifted(scenario, offset)
        for seed in seeds:
            survey, record, _ = survey_scenario(moved, config, seed=seed, poses=poses)
            truth = truth_of(moved, record.mount)
            run = evaluate(survey.areas(), truth, at_time=float(record.scans.stamps[-1]))
            results.append((seed, offset, run))
            if on_run is not None:
                on_run(1.0)
    return results
