"""The simulator: a differential-drive robot with odometry and a 2D laser in a scenario's world.

Time advances in fixed ticks (``tick``; a scenario's default is 10 ms for the LMS100 at 50 Hz).
At each tick ``k`` (time ``t = k * tick``) the sensors due at ``t`` read the state at ``t``:
odometry every ``1 / odometry_rate`` seconds (with the ground-truth pose and twist beside it), a
scan every ``1 / lidar.rate_hz`` seconds; then the drive's command passes the velocity smoother
and the base moves for one tick. Scans are stamped ``t + lidar.latency``, odometry
``t + odometry.latency``; ground truth keeps the true times. Randomness comes from two streams
spawned from the one ``rng``, one for the laser and one for the odometry, so a run is a function
of its seed, and changing one sensor's settings leaves the other's noise unchanged.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import ParameterError
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.scan.types import LaserScan, ScanBatch, SensorMount, Trajectory
from mapyard.sim.drive import Drive, Stop, drive_from_config
from mapyard.sim.lidar import Lidar
from mapyard.sim.robot import (
    DriveLimits,
    Odometer,
    VelocitySmoother,
    arc_increment,
    compose,
    wheel_travel,
)
from mapyard.sim.scenario import Scenario
from mapyard.sim.world import World

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SimRecord:
    """Everything a run produced.

    Attributes:
        ground_truth: true ``base_link`` poses in ``map`` at the odometry times (true stamps).
        odometry: odometry poses of ``base_link`` in ``odom``, stamped with the odometry latency.
        velocities: (M, 2) float64 twist ``(v, w)`` of the base at the ground-truth stamps.
        scans: all scans, stamped with the laser latency.
        scan_poses: (S, 3) float64 true ``base_link`` pose in ``map`` when each scan was taken.
        grid: the base map (walls, shelving) a survey starts from.
        mount: the laser's pose on ``base_link``.
    """

    ground_truth: Trajectory
    odometry: Trajectory
    velocities: F64
    scans: ScanBatch
    scan_poses: F64
    grid: OccupancyGrid
    mount: SensorMount

    def laser_scans(self) -> Iterator[LaserScan]:
        """The scans one by one."""
        return (self.scans.scan(i) for i in range(len(self.scans)))


def _ticks(period: float, tick: float, name: str) -> int:
    n = round(period / tick)
    if n < 1 or abs(n * tick - period) > 1e-9 * max(1.0, period):
        raise ParameterError(f"{name} {period} s is not a positive multiple of the tick {tick} s")
    return n


class Simulator:
    """A robot driving through a world, recording ground truth, odometry and scans."""

    def __init__(
        self,
        world: World,
        lidar: Lidar,
        *,
        base_map: OccupancyGrid,
        start: tuple[float, float, float] = (0.0, 0.0, 0.0),
        limits: DriveLimits | None = None,
        odometer: Odometer | None = None,
        wheel_base: float = 0.23,
        odometry_rate_hz: float = 50.0,
        odometry_latency: float = 0.0,
        tick: float = 0.005,
        drive: Drive | None = None,
        rng: np.random.Generator | int | None = None,
    ) -> None:
        if not (math.isfinite(odometry_latency) and odometry_latency >= 0):
            raise ParameterError(f"odometry_latency must be >= 0 s, got {odometry_latency!r}")
        self.world, self.lidar, self.base_map = world, lidar, base_map
        self.tick = tick
        self._scan_every = _ticks(1.0 / lidar.rate_hz, tick, "the laser period")
        self._odom_every = _ticks(1.0 / odometry_rate_hz, tick, "the odometry period")
        self.odometry_latency = odometry_latency
        self.wheel_base = wheel_base
        self.smoother = VelocitySmoother(limits or DriveLimits())
        self.odometer = odometer or Odometer(wheel_base, (0.0, 0.0, 0.0, 0.0))
        self.drive: Drive = drive or Stop()
        scan_rng, odom_rng = np.random.default_rng(rng).spawn(2)
        self._scan_rng, self._odom_rng = scan_rng, odom_rng
        self._pose = (float(start[0]), float(start[1]), float(start[2]))
        self._k = 0
        self._log: dict[str, list[F64]] = {k: [] for k in ("gt", "odom", "twist", "t_odom")}
        self._scans: list[LaserScan] = []
        self._scan_poses: list[tuple[float, float, float]] = []
        self.timing = {"ray_casting": 0.0, "scan_noise": 0.0, "total": 0.0}

    @classmethod
    def from_scenario(
        cls,
        scenario: Scenario,
        rng: np.random.Generator | int | None = None,
        *,
        drive: Drive | None = None,
    ) -> Simulator:
        """The simulator of a scenario; ``rng`` defaults to the scenario's seed and ``drive`` to
        its ``drive`` section (standing still if it has none)."""
        cfg = scenario.config
        robot = cfg.robot
        if drive is None and cfg.drive is not None:
            drive = drive_from_config(cfg.drive, start=robot.start, max_w=robot.max_w)
        return cls(
            scenario.world(),
            Lidar.from_config(cfg.lidar),
            base_map=scenario.base_map,
            start=robot.start,
            limits=DriveLimits.from_config(robot),
            odometer=Odometer.from_config(robot.odometry, robot.wheel_base),
            wheel_base=robot.wheel_base,
            odometry_rate_hz=robot.odometry.rate_hz,
            odometry_latency=robot.odometry.latency,
            tick=cfg.physics_tick(),
            drive=drive,
            rng=cfg.seed if rng is None else rng,
        )

    @property
    def time(self) -> float:
        """Current simulated time, seconds."""
        return self._k * self.tick

    @property
    def pose(self) -> F64:
        """(3,) true pose of ``base_link`` in ``map``."""
        return np.array(self._pose)

    def step(self, dt: float | None = None) -> list[LaserScan]:
        """Advance by ``dt`` seconds (a multiple of the tick; one tick if None).

        Returns:
            The scans taken in ``[t, t + dt)``.
        """
        n = 1 if dt is None else _ticks(dt, self.tick, "dt")
        start = time.perf_counter()
        first = len(self._scans)
        for _ in range(n):
            self._tick()
        self.timing["total"] += time.perf_counter() - start
        return self._scans[first:]

    def run(
        self,
        duration: float,
        drive: Drive | None = None,
        *,
        on_progress: Callable[[float, float], None] | None = None,
    ) -> SimRecord:
        """Run for ``duration`` seconds (optionally with a new drive) and return the record.

        ``on_progress(done, total)`` (simulated seconds) is called about once a simulated second.
        """
        if drive is not None:
            self.drive = drive
        total = _ticks(duration, self.tick, "duration")
        chunk = max(1, round(1.0 / self.tick))
        done = 0
        while done < total:
            n = min(chunk, total - done)
            self.step(n * self.tick)
            done += n
            if on_progress is not None:
                on_progress(done * self.tick, total * self.tick)
        return self.record()

    def _tick(self) -> None:
        k, t = self._k, self._k * self.tick
        if k % self._odom_every == 0:
            self._log["odom"].append(self.odometer.sample(self._odom_rng))
            self._log["gt"].append(np.array(self._pose))
            self._log["twist"].append(np.array([self.smoother.v, self.smoother.w]))
            self._log["t_odom"].append(np.array(t))
        if k % self._scan_every == 0:
            self._scan(t)
        v_cmd, w_cmd = self.drive.command(t, np.array(self._pose))
        v, w = self.smoother.update(v_cmd, w_cmd, self.tick)
        self.odometer.roll(*wheel_travel(v, w, self.tick, self.wheel_base))
        self._pose = compose(self._pose, arc_increment(v * self.tick, w * self.tick))
        self._k += 1

    def _scan(self, t: float) -> None:
        lidar, pose = self.lidar, np.array(self._pose)
        start = time.perf_counter()
        shapes = self.world.shapes_at(t, scan_height=lidar.mount.height)
        true_ranges = lidar.true_ranges(self.world, shapes, pose)
        mid = time.perf_counter()
        ranges = lidar.measure(true_ranges, self._scan_rng)
        self._scans.append(LaserScan(t + lidar.latency, ranges, lidar.geometry, lidar.frame_id))
        self._scan_poses.append(self._pose)
        self.timing["ray_casting"] += mid - start
        self.timing["scan_noise"] += time.perf_counter() - mid

    def record(self) -> SimRecord:
        """Everything recorded so far."""
        t = np.asarray(self._log["t_odom"], dtype=np.float64).reshape(-1)
        geometry = self.lidar.geometry
        ranges = np.stack([s.ranges for s in self._scans]) if self._scans else None
        return SimRecord(
            ground_truth=Trajectory(t, _rows(self._log["gt"]), "map", "base_link"),
            odometry=Trajectory(t + self.odometry_latency, _rows(self._log["odom"]), "odom"),
            velocities=np.asarray(self._log["twist"], dtype=np.float64).reshape(-1, 2),
            scans=ScanBatch(
                np.array([s.stamp for s in self._scans], dtype=np.float64),
                np.zeros((0, geometry.num_beams), np.float32) if ranges is None else ranges,
                geometry,
                self.lidar.frame_id,
            ),
            scan_poses=np.asarray(self._scan_poses, dtype=np.float64).reshape(-1, 3),
            grid=self.base_map,
            mount=self.lidar.mount,
        )


def _rows(items: list[F64]) -> F64:
    return np.asarray(items, dtype=np.float64).reshape(-1, 3)
