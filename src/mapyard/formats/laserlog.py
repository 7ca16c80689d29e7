"""The common face of every 2D laser log reader: ``LaserLog``, its ``LogInfo`` summary.

A reader streams: ``scans()`` yields one :class:`~mapyard.scan.LaserScan` at a time, so a long log
never has to fit in memory; ``read_all()`` stacks them into a :class:`~mapyard.scan.ScanBatch`
when it does. ``odometry()`` and ``reference()`` return whole trajectories (three floats per pose).
Everything a reader skipped or guessed is said in ``notes``: counts of skipped messages and why,
clock fallbacks, unusual frames. A reader never silently drops or invents data.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Generator
from dataclasses import asdict, dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import LogFormatError
from mapyard.scan.types import LaserScan, ScanBatch, ScanGeometry, SensorMount, Trajectory

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class TopicInfo:
    """One stream of a log: a bag topic, or a CARMEN record type.

    Attributes:
        name: topic name (``/scan``) or record type (``FLASER``).
        msgtype: message type (``sensor_msgs/msg/LaserScan``) or a short description.
        count: number of messages or records.
    """

    name: str
    msgtype: str
    count: int


@dataclass(frozen=True, slots=True)
class LogInfo:
    """What a log holds, without reading all of it.

    Attributes:
        path: the log's file (or rosbag2 folder).
        format: ``rosbag1``, ``rosbag2``, ``carmen`` or ``rover``.
        topics: streams with their counts.
        start, end: first and last stamp, seconds; None if the log has no usable clock.
        scan_topic: the stream the scans come from; scan_count: its message count.
        geometry: beam layout of the first scan (None if there is no scan).
        frames: ``(parent, child)`` transforms seen (tf edges), slashes stripped.
        odometry_source, reference_source: where ``odometry()`` / ``reference()`` come from.
        mount: the laser's pose on the base, if known.
        notes: skips, fallbacks and quirks found so far.
    """

    path: str
    format: str
    topics: tuple[TopicInfo, ...]
    start: float | None
    end: float | None
    scan_topic: str | None
    scan_count: int
    geometry: ScanGeometry | None
    frames: tuple[tuple[str, str], ...]
    odometry_source: str | None
    reference_source: str | None
    mount: SensorMount | None
    notes: tuple[str, ...]

    @property
    def duration(self) -> float | None:
        """Seconds between the first and last stamp, or None without a clock."""
        if self.start is None or self.end is None:
            return None
        return self.end - self.start

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (tuples become lists, dataclasses dictionaries)."""
        out = asdict(self)
        out["duration"] = self.duration
        out["topics"] = [asdict(t) for t in self.topics]
        out["frames"] = [list(f) for f in self.frames]
        out["notes"] = list(self.notes)
        if self.mount is not None:
            out["mount"] = {
                "pose": list(self.mount.pose),
                "height": self.mount.height,
                "upside_down": self.mount.upside_down,
            }
        return out


def increasing(stamps: F64) -> NDArray[np.bool_]:
    """Mask of the samples to keep so that the kept stamps strictly increase.

    A sample is kept if its stamp is finite and later than every earlier finite stamp; the
    others (time going backwards, repeated stamps, NaN) are dropped, never reordered.
    """
    t = np.asarray(stamps, dtype=np.float64)
    finite = np.isfinite(t)
    filled = np.where(finite, t, -np.inf)
    prev = np.maximum.accumulate(np.concatenate([[-np.inf], filled[:-1]]))
    return finite & (filled > prev)


class LaserLog(ABC):
    """A 2D laser log: scans, odometry, an optional reference trajectory, the laser's mount.

    Subclasses open the file in their constructor far enough to fail early on a file they cannot
    read (:class:`~mapyard.errors.LogFormatError`), and stream it again for each ``scans()``.
    """

    def __init__(self, path: str | Path, format: str) -> None:
        self.path = Path(path)
        self.format = format
        self.notes: list[str] = []

    def note(self, message: str) -> None:
        """Record a skip, fallback or quirk once (repeated passes do not repeat it)."""
        if message not in self.notes:
            self.notes.append(message)

    @abstractmethod
    def info(self) -> LogInfo:
        """Topics, counts, time span, scan geometry, frames and notes."""

    @abstractmethod
    def scans(self) -> Generator[LaserScan, None, None]:
        """Stream the scans in log order; stamps never decrease (earlier ones are skipped)."""

    @abstractmethod
    def odometry(self) -> Trajectory:
        """Odometry of the base (e.g. ``base_link`` in ``odom``), stamps strictly increasing."""

    @abstractmethod
    def reference(self) -> Trajectory | None:
        """A reference trajectory (ground truth, corrected poses), or None if the log has none."""

    @property
    @abstractmethod
    def mount(self) -> SensorMount:
        """The laser's pose on the base (identity if the log does not say)."""

    def read_all(self, *, max_scans: int | None = None) -> ScanBatch:
        """All scans (or the first ``max_scans``) of the first scan's geometry as one batch.

        Scans of another geometry (a driver reconfigured mid-log) are skipped and counted.

        Raises:
            LogFormatError: the log holds no readable scan.
        """
        stamps: list[float] = []
        rows: list[NDArray[np.float32]] = []
        geometry: ScanGeometry | None = None
        frame = "laser"
        other = 0
        for scan in self.scans():
            if max_scans is not None and len(rows) >= max_scans:
                break
            if geometry is None:
                geometry, frame = scan.geometry, scan.frame_id
            elif scan.geometry != geometry:
                other += 1
                continue
            stamps.append(scan.stamp)
            rows.append(scan.ranges)
        if other:
            self.note(f"read_all skipped {other} scans whose beam layout differs from the first")
        if geometry is None:
            raise LogFormatError(f"{self.path}: the log holds no readable scan")
        return ScanBatch(np.array(stamps), np.stack(rows), geometry, frame)

    def close(self) -> None:  # noqa: B027 - readers that hold nothing open need no close
        """Release what the reader holds open (most hold nothing between calls)."""

    def __enter__(self) -> LaserLog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({str(self.path)!r})"
