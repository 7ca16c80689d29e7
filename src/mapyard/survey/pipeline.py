"""The ``Survey``: scans with laser poses in, occupied areas with ids, m² and outlines out.

Per scan: ``evidence`` (the change grid, against the ``reference``). Every
``tracking.cluster_interval`` seconds of scan time: ``cleanup`` (radius outlier removal, then
Euclidean clusters of the occupied cells), ``tracking`` (ids, confirmation, ends), and ``measure``
for areas just confirmed, grown by 10 % (at most every 5 s) or not measured for
``tracking.measure_interval`` seconds (an area that ends keeps the measurement from the most
points it had). ``areas()`` and ``report()`` first run a pass at the last scan and measure every
active area afresh.

Scans must arrive in time order, their poses in the map frame: the laser's pose, not the base's
(``poses.laser_poses``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.scan.types import LaserScan, ScanBatch
from mapyard.survey.cleanup import lattice_cleanup
from mapyard.survey.config import SurveyConfig
from mapyard.survey.evidence import CellEvidence, ChangeGrid
from mapyard.survey.measure import Measurement, measure
from mapyard.survey.reference import Reference
from mapyard.survey.tracking import Track, Tracker

F64 = NDArray[np.float64]
CHUNK = 250  # scans per kernel call: bounds the temporary (M, N) arrays
PATH_STEP = 0.2  # s between the laser poses kept for the path
REGROW = 1.1  # an area is re-measured once it has this many times the cells of its last one
REGROW_WAIT = 5.0  # s, but not sooner than this after its last measurement


@dataclass(frozen=True, slots=True)
class Area:
    """An occupied area (frozen view of a track).

    Attributes:
        id: stable id (from 1) for as long as the area stays.
        status: ``active`` or ``ended``.
        measurement: area, centroid, box, outline, sides, confidence, estimators.
        first_seen, last_seen: first and last hit of its cells, seconds.
        confirmed_at: pass time at which it was confirmed, seconds.
        ended_at, end_reason: when (pass time) and why it ended; None while active.
        dwell: the longest time one of its cells stayed occupied with hits, seconds.
    """

    id: int
    status: str
    measurement: Measurement
    first_seen: float
    last_seen: float
    confirmed_at: float
    ended_at: float | None
    end_reason: str | None
    dwell: float


class Survey:
    """An occupied-area survey against one base map (see the module docstring).

    Args:
        base_map: the map the survey starts from (yaw 0).
        config: all settings (defaults: ``SurveyConfig()``).
    """

    def __init__(self, base_map: OccupancyGrid, config: SurveyConfig | None = None) -> None:
        self.config = config or SurveyConfig()
        self.base_map = base_map
        self.reference = Reference.from_config(self.config.reference, base_map)
        self.grid = ChangeGrid.from_config(self.config.evidence, self.reference)
        h, w = self.reference.shape
        self.tracker = Tracker(h * w, self.config.tracking.min_dwell)
        self.timing = {"evidence": 0.0, "cleanup_tracking": 0.0, "measure": 0.0}
        self.num_passes = 0
        self._first: float | None = None
        self._last: float | None = None
        self._next_pass: float | None = None
        self._passed_at: float | None = None
        self._path: list[F64] = []
        self._path_next = -np.inf

    @classmethod
    def from_config(cls, config: SurveyConfig, base_map: OccupancyGrid) -> Survey:
        """A survey of ``base_map`` with the settings of ``config``."""
        return cls(base_map, config)

    # --- input ---------------------------------------------------------------------------------
    def add_scans(self, batch: ScanBatch, laser_poses: ArrayLike) -> None:
        """Integrate a batch of scans (stamps non-decreasing, after every earlier scan).

        Args:
            batch: the scans.
            laser_poses: (M, 3) x, y, yaw of the laser in the map frame at each scan.

        Raises:
            ParameterError: wrong shapes, non-finite poses, or stamps going back in time.
        """
        if not isinstance(batch, ScanBatch):
            raise ParameterError(f"batch must be a ScanBatch, got {type(batch)}")
        poses = np.asarray(laser_poses, dtype=np.float64)
        if poses.shape != (len(batch), 3):
            raise ParameterError(f"laser_poses must be ({len(batch)}, 3), got {poses.shape}")
        stamps = np.asarray(batch.stamps, dtype=np.float64)
        if len(stamps) == 0:
            return
        if np.any(np.diff(stamps) < 0) or (self._last is not None and stamps[0] < self._last):
            raise ParameterError("scan stamps must not go back in time")
        interval = self.config.tracking.cluster_interval
        if self._next_pass is None:
            self._first, self._next_pass = float(stamps[0]), float(stamps[0]) + interval
        start = 0
        while start < len(stamps):
            stop = int(np.searchsorted(stamps, self._next_pass, side="left"))
            stop = min(max(stop, start), start + CHUNK)
            if stop > start:
                self._integrate(batch, poses, start, stop)
            if stop < len(stamps) and stamps[stop] >= self._next_pass:
                self._pass(float(self._last if self._last is not None else stamps[stop]))
                while self._next_pass <= stamps[stop]:
                    self._next_pass += interval
            start = stop

    def update(self, scan: LaserScan, laser_pose: ArrayLike) -> None:
        """Integrate one scan with the laser's (3,) map-frame pose."""
        pose = np.asarray(laser_pose, dtype=np.float64).reshape(1, 3)
        batch = ScanBatch(
            np.array([scan.stamp]), scan.ranges.reshape(1, -1), scan.geometry, scan.frame_id
        )
        self.add_scans(batch, pose)

    def _integrate(self, batch: ScanBatch, poses: F64, start: int, stop: int) -> None:
        t0 = time.perf_counter()
        stamps = batch.stamps[start:stop]
        self.grid.integrate(batch.ranges[start:stop], batch.geometry, poses[start:stop], stamps)
        self._last = float(stamps[-1])
        keep = np.flatnonzero(stamps >= self._path_next)
        if len(keep):
            thin = [keep[0]]
            for i in keep[1:]:
                if stamps[i] >= stamps[thin[-1]] + PATH_STEP:
                    thin.append(i)
            self._path.append(np.column_stack([stamps[thin], poses[start:stop][thin]]))
            self._path_next = float(stamps[thin[-1]]) + PATH_STEP
        self.timing["evidence"] += time.perf_counter() - t0

    # --- passes --------------------------------------------------------------------------------
    def _clusters(self) -> list[CellEvidence]:
        """Occupied cells without outliers, clustered (PCL semantics on the cell centres)."""
        c, res = self.config.cleanup, self.reference.resolution
        h, w = self.reference.shape
        occ = self.grid.occupied()
        _, groups = lattice_cleanup(
            occ.cells,
            w,
            h,
            outlier_cells=c.outlier_radius / res,
            min_neighbours=c.outlier_min_neighbours,
            tolerance_cells=c.cluster_tolerance / res,
            min_size=c.min_cluster_size,
            max_size=c.max_cluster_size,
        )
        return [occ.subset(g) for g in groups]

    def _pass(self, now: float) -> None:
        t0 = time.perf_counter()
        confirmed = self.tracker.update(self._clusters(), now)
        self.num_passes += 1
        self._passed_at = now
        t1 = time.perf_counter()
        self.timing["cleanup_tracking"] += t1 - t0
        every = self.config.tracking.measure_interval
        for track in self.tracker.active:
            if track.confirmed_at is not None and (
                track in confirmed
                or now - track.measured_at >= every
                or (
                    len(track.cells) >= REGROW * track.measured_cells
                    and now - track.measured_at >= REGROW_WAIT
                )
            ):
                self._measure(track, now)
        self.timing["measure"] += time.perf_counter() - t1

    def _measure(self, track: Track, now: float) -> Measurement:
        slots = self.grid.slots_of(track.cells)
        points, origins, weights, _ = self.grid.points(slots)
        m = measure(
            track.cells,
            points,
            origins,
            weights,
            width=self.reference.shape[1],
            resolution=self.reference.resolution,
            config=self.config.measure,
        )
        track.measured(m, now)
        return m

    def flush(self) -> None:
        """Run a pass at the last scan (if scans came since the last pass) and measure every
        active confirmed area afresh."""
        if self._last is None:
            return
        if self._passed_at is None or self._passed_at < self._last:
            self._pass(self._last)
        t0 = time.perf_counter()
        for track in self.tracker.active:
            if track.confirmed_at is not None and track.measured_at < self._last:
                self._measure(track, self._last)
        self.timing["measure"] += time.perf_counter() - t0

    # --- output --------------------------------------------------------------------------------
    def areas(self, *, include_ended: bool = False) -> tuple[Area, ...]:
        """The confirmed areas present now (and, with ``include_ended``, those that ended)."""
        self.flush()
        active = [_area(t, "active") for t in self.tracker.active if t.confirmed_at is not None]
        if not include_ended:
            return tuple(active)
        return tuple(active) + self.history()

    def history(self) -> tuple[Area, ...]:
        """Confirmed areas that ended, in the order they ended."""
        return tuple(_area(t, "ended") for t in self.tracker.history if t.best is not None)

    def report(self, *, source: str = "") -> dict[str, Any]:
        """The JSON-able report (``report.survey_report``): areas, history, totals, zones."""
        from mapyard.survey.report import survey_report  # report builds on this module

        return survey_report(self, source=source)

    @property
    def path(self) -> F64:
        """(K, 4) float64 ``t, x, y, yaw`` of the laser every ``PATH_STEP`` seconds, map frame."""
        return np.concatenate(self._path) if self._path else np.zeros((0, 4))

    @property
    def span(self) -> tuple[float, float] | None:
        """First and last scan stamp, seconds (None before any scan)."""
        return None if self._first is None or self._last is None else (self._first, self._last)


def _area(track: Track, status: str) -> Area:
    m = track.measurement if status == "active" else track.best
    assert m is not None and track.confirmed_at is not None  # callers filter
    return Area(
        id=track.id,
        status=status,
        measurement=m,
        first_seen=track.first_seen,
        last_seen=track.last_seen,
        confirmed_at=track.confirmed_at,
        ended_at=track.ended_at,
        end_reason=track.end_reason,
        dwell=track.dwell,
    )
