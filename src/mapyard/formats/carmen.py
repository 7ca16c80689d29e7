"""CARMEN logs (plain or gzip): ``FLASER``, ``RLASER``, ``ROBOTLASER1/2``, ``RAWLASER1..4``,
``ODOM``, ``TRUEPOS``, ``PARAM``.

Record layouts (CARMEN's logger, fields separated by white space; every record ends with
``ipc_timestamp ipc_hostname logger_timestamp``):

- ``FLASER n r1..rn x y theta odom_x odom_y odom_theta ...``: x y theta is the laser's pose, the
  odom fields the robot's (base) pose. ``RLASER`` is the same for the rear laser.
- ``RAWLASERk type start_angle fov resolution max_range accuracy remission_mode n r1..rn
  m e1..em ...`` and ``ROBOTLASERk`` (the same, then laser pose, robot pose, tv rv forward and
  side safety distances, turn axis).
- ``ODOM x y theta tv rv accel ...``; ``TRUEPOS true_x true_y true_theta odom_x odom_y odom_theta``.

FLASER scans carry no angles: like the data's source repository (acschaefer/ple, ``carmenread.m``)
the beams spread symmetrically over 180° (``laser_front_laser_resolution`` if the log has it), and
``range_max`` is ``robot_front_laser_max`` or 50 m; readings at or beyond it are max range.

The file is read twice, streaming: an index pass keeps the poses and stamps (a few floats per
record), then ``scans()`` parses the ranges. Clock: the records' ``ipc_timestamp``; if those are
unusable (zero, or too coarse to order the scans, like 6 significant digits of Unix time) the
records' line numbers stand in for seconds, and ``notes`` says so. Malformed lines, unknown
record types, stamps going backwards and a truncated gzip stream are counted and reported.
"""

from __future__ import annotations

import gzip
import math
import re
import zlib
from collections import Counter
from collections.abc import Generator, Iterator
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import LogFormatError
from mapyard.formats.laserlog import LaserLog, LogInfo, TopicInfo, increasing
from mapyard.geometry import se2
from mapyard.scan.types import LaserScan, ScanGeometry, SensorMount, Trajectory

F64 = NDArray[np.float64]
LASER_KINDS = ("FLASER", "ROBOTLASER1", "RAWLASER1", "RLASER", "ROBOTLASER2", "RAWLASER2",
               "RAWLASER3", "RAWLASER4")  # fmt: skip
POSE_KINDS = ("ODOM", "TRUEPOS")
KIND = re.compile(r"[A-Z][A-Z0-9_]*")
MAX_LINE = 1 << 20  # characters; a longer line is garbage, skipped without being held
MAX_BEAMS = 100_000
DEFAULT_RANGE_MAX = 50.0
BAD_CLOCK = 0.01  # fraction of unordered scan stamps above which line order is used
Pose = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class _Laser:
    """One laser record: ranges (m), its own layout if it has one, poses, stamp."""

    ranges: F64
    layout: tuple[float, float, float] | None  # angle_min, increment, range_max
    laser: Pose | None
    robot: Pose | None
    stamp: float


@dataclass(slots=True)
class _Index:
    """Everything but the ranges, from one pass over the file."""

    counts: Counter[str] = field(default_factory=Counter)
    params: dict[str, str] = field(default_factory=dict)
    lasers: dict[str, list[tuple[int, float, Pose | None, Pose | None]]] = field(
        default_factory=dict
    )
    poses: dict[str, list[tuple[int, float, Pose]]] = field(default_factory=dict)
    malformed: Counter[str] = field(default_factory=Counter)
    first_bad: dict[str, int] = field(default_factory=dict)
    unreadable: int = 0
    stopped: str = ""


def _pose(tokens: list[str]) -> Pose:
    """x, y, theta with theta wrapped into [-pi, pi) (logs hold some beyond pi)."""
    x, y, theta = (float(t) for t in tokens)
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
        raise ValueError("pose not finite")
    return x, y, (theta + math.pi) % (2.0 * math.pi) - math.pi


def _count(tokens: list[str], at: int) -> int:
    n = int(tokens[at])
    if not 0 < n <= MAX_BEAMS or len(tokens) <= at + n:
        raise ValueError(f"bad reading count {n}")
    return n


def parse_laser(tokens: list[str]) -> _Laser:
    """Parse the tokens of one laser record (``tokens[0]`` is its type).

    Raises:
        ValueError, IndexError: the record is malformed.
    """
    kind = tokens[0]
    if kind in ("FLASER", "RLASER"):
        n = _count(tokens, 1)
        ranges = np.array(tokens[2 : 2 + n], dtype=np.float64)
        rest = tokens[2 + n :]
        return _Laser(ranges, None, _pose(rest[0:3]), _pose(rest[3:6]), float(rest[6]))
    start, _fov, resolution, max_range = (float(t) for t in tokens[2:6])
    n = _count(tokens, 8)
    ranges = np.array(tokens[9 : 9 + n], dtype=np.float64)
    m = int(tokens[9 + n])
    if m < 0:
        raise ValueError(f"bad remission count {m}")
    rest = tokens[10 + n + m :]
    layout = (start, resolution, max_range)
    if kind.startswith("ROBOTLASER"):
        return _Laser(ranges, layout, _pose(rest[0:3]), _pose(rest[3:6]), float(rest[11]))
    return _Laser(ranges, layout, None, None, float(rest[0]))


@dataclass(slots=True)
class _Reading:
    stopped: str = ""


def _open_text(path: Path) -> IO[str]:
    with path.open("rb") as f:
        gz = f.read(2) == b"\x1f\x8b"
    if gz:
        return gzip.open(path, "rt", encoding="latin-1")
    return path.open("rt", encoding="latin-1")


def _lines(path: Path, state: _Reading) -> Iterator[tuple[int, list[str] | None]]:
    """(line number, tokens); None for an overlong line. Stops at a broken gzip stream."""
    number = 0
    with _open_text(path) as f:
        while True:
            try:
                line = f.readline(MAX_LINE)
                if len(line) == MAX_LINE and not line.endswith("\n"):
                    while (rest := f.readline(MAX_LINE)) and not rest.endswith("\n"):
                        pass
                    number += 1
                    yield number, None
                    continue
            except (EOFError, OSError, zlib.error) as err:
                state.stopped = f"the file ends early after line {number} ({err})"
                return
            if not line:
                return
            number += 1
            yield number, line.split()


def _index(path: Path) -> _Index:
    index = _Index()
    state = _Reading()
    for number, tokens in _lines(path, state):
        if tokens is not None and (not tokens or tokens[0].startswith("#")):
            continue  # blank line or comment
        if tokens is None or not KIND.fullmatch(tokens[0]):
            index.unreadable += 1
            continue
        kind = tokens[0]
        index.counts[kind] += 1
        try:
            if kind in LASER_KINDS:
                laser = parse_laser(tokens)
                entry = (number, laser.stamp, laser.laser, laser.robot)
                index.lasers.setdefault(kind, []).append(entry)
            elif kind in POSE_KINDS:
                stamp = float(tokens[7])
                index.poses.setdefault(kind, []).append((number, stamp, _pose(tokens[1:4])))
            elif kind == "PARAM":
                index.params[tokens[1]] = tokens[2]
        except (ValueError, IndexError):
            index.malformed[kind] += 1
            index.first_bad.setdefault(kind, number)
    index.stopped = state.stopped
    return index


def _param(params: dict[str, str], name: str, default: float) -> float:
    try:
        value = float(params[name])
    except (KeyError, ValueError):
        return default
    return value if math.isfinite(value) else default


class CarmenLog(LaserLog):
    """A CARMEN log.

    Args:
        path: ``.log`` or ``.log.gz``.
        scan_record: laser record type to read; default FLASER, else the first present.
        odom_record: ``ODOM`` (default, if present) or a laser type (its robot-pose fields).
        pose_record: ``TRUEPOS`` (default, if present) or a laser type whose poses are the
            reference; by default a file named ``*corrected*`` has its laser records' poses
            taken as the reference trajectory (they are the SLAM-corrected poses).
        corrected: force (True) or refuse (False) that reading of the laser records' poses.

    Raises:
        LogFormatError: no laser record, or the requested record type is absent.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        scan_record: str | None = None,
        odom_record: str | None = None,
        pose_record: str | None = None,
        corrected: bool | None = None,
    ) -> None:
        super().__init__(path, "carmen")
        self._index = _index(self.path)
        self._report_index()
        self.scan_record = self._choose(scan_record, LASER_KINDS, "scan_record")
        self._odom_record = self._choose(odom_record, ("ODOM", self.scan_record), "odom_record")
        if corrected is None:
            corrected = "corrected" in self.path.name.lower()
        ref_default = ("TRUEPOS", self.scan_record) if corrected else ("TRUEPOS",)
        self._pose_record = self._choose(pose_record, ref_default, "pose_record", required=False)
        if self._pose_record == self.scan_record and pose_record is None:
            self.note(
                f"{self.scan_record} poses are taken as the reference trajectory (the file is "
                "named as a SLAM-corrected log)"
            )
        self._echoes = self._echo_lines()
        if echoes := len(self._echoes):
            self.note(
                f"{echoes} ODOM records repeat the pose of the scan just before them: the ODOM "
                "track restarts from each scan's (corrected) pose (odometry() leaves them out)"
            )
        self._lines, self._stamps = self._scan_clock()
        self._geometries: dict[int, ScanGeometry] = {}

    def _report_index(self) -> None:
        index = self._index
        if index.stopped:
            self.note(index.stopped)
        for kind, n in sorted(index.malformed.items()):
            self.note(f"skipped {n} malformed {kind} lines (first at line {index.first_bad[kind]})")
        if index.unreadable:
            self.note(f"skipped {index.unreadable} unreadable lines (not a CARMEN record)")
        known = {*LASER_KINDS, *POSE_KINDS, "PARAM"}
        ignored = {k: n for k, n in index.counts.items() if k not in known}
        if ignored:
            listed = ", ".join(f"{k} ×{n}" for k, n in sorted(ignored.items()))
            self.note(f"ignored record types without laser or pose data: {listed}")

    def _choose(
        self, requested: str | None, kinds: tuple[str, ...], arg: str, required: bool = True
    ) -> str:
        present = {**self._index.lasers, **self._index.poses}
        if requested is not None:
            if requested not in kinds or requested not in present:
                raise LogFormatError(
                    f"{self.path}: {arg}={requested!r} is not available; choose one of "
                    + ", ".join(k for k in kinds if k in present)
                )
            return requested
        for kind in kinds:
            if kind in present:
                return kind
        if required:
            raise LogFormatError(
                f"{self.path}: no readable {' or '.join(kinds)} record; records found: "
                + (", ".join(sorted(self._index.counts)) or "none")
            )
        return ""

    # --- clock --------------------------------------------------------------------------------
    def _clock(self, raw: F64) -> str:
        """``timestamps`` if the scans' and the odometry's stamps are ordered, else line order."""
        odom = self._index.poses.get(self._odom_record, [])
        o = np.array([r[1] for r in odom if r[0] not in self._echoes], dtype=np.float64)
        o = o[np.isfinite(o) & (o != 0)]
        streams = {self.scan_record: raw, self._odom_record: o} if len(o) else {"": raw}
        for kind, stamps in streams.items():
            bad = ~np.isfinite(stamps) | (stamps <= 0)
            unordered = np.count_nonzero(np.diff(stamps) <= 0)
            allowed = max(1.0, BAD_CLOCK * len(stamps))  # one glitch does not discard a clock
            if len(stamps) == 0 or bad.sum() > allowed or unordered > allowed:
                self.note(
                    f"{kind or self.scan_record} timestamps are unusable ({unordered} of "
                    f"{max(len(stamps) - 1, 0)} do not increase, {int(bad.sum())} are zero or "
                    "negative): stamps are line numbers, and scans meet poses in line order"
                )
                return "line order"
        return "timestamps"

    def _scan_clock(self) -> tuple[NDArray[np.int64], F64]:
        """Line numbers of the scans to yield and their stamps (seconds, or line numbers)."""
        records = self._index.lasers[self.scan_record]
        lines = np.array([r[0] for r in records], dtype=np.int64)
        raw = np.array([r[1] for r in records], dtype=np.float64)
        self.clock = self._clock(raw)
        if self.clock == "line order":
            return lines, lines.astype(np.float64)
        keep = increasing(raw)
        if not keep.all():
            self.note(f"skipped {int((~keep).sum())} scans whose timestamp went backwards")
        return lines[keep], raw[keep]

    def _echo_lines(self) -> set[int]:
        """Lines of ODOM records right after a scan that repeat its robot pose (corrected logs)."""
        robot = {r[0] + 1: r[3] for r in self._index.lasers[self.scan_record]}
        return {n for n, _, p in self._index.poses.get("ODOM", []) if robot.get(n) == p}

    def _pose_track(self, kind: str, frame: str) -> Trajectory:
        """ODOM/TRUEPOS records on the scans' clock; echoes, zero and unordered stamps dropped."""
        recs = self._index.poses[kind]
        lines = np.array([r[0] for r in recs], dtype=np.int64)
        raw = np.array([r[1] for r in recs], dtype=np.float64)
        poses = np.array([r[2] for r in recs], dtype=np.float64).reshape(-1, 3)
        echo = np.array([kind == "ODOM" and r[0] in self._echoes for r in recs], dtype=bool)
        zero = (~np.isfinite(raw) | (raw == 0)) & ~echo
        if self.clock == "line order":
            stamps, keep = lines.astype(np.float64), ~(zero | echo)
        else:
            stamps, keep = raw, increasing(np.where(zero | echo, np.nan, raw))
        unordered = int(np.count_nonzero(~keep & ~zero & ~echo))
        for n, why in ((echo.sum(), "that repeat the scan before them"),
                       (zero.sum(), "with a zero timestamp"),
                       (unordered, "whose timestamp was not after the previous one")):  # fmt: skip
            if n:
                self.note(f"dropped {int(n)} {kind} records {why}")
        return Trajectory(stamps[keep], poses[keep], frame, "base_link")

    def _trajectory(self, kind: str, frame: str) -> Trajectory:
        if kind in self._index.poses:
            return self._pose_track(kind, frame)
        by_line = {r[0]: r[3] for r in self._index.lasers[kind]}
        robot = [by_line.get(int(n)) for n in self._lines]
        if any(p is None for p in robot):
            raise LogFormatError(f"{self.path}: {kind} records carry no robot pose")
        poses = np.array(robot, dtype=np.float64).reshape(-1, 3)
        keep = increasing(self._stamps)
        return Trajectory(self._stamps[keep], poses[keep], frame, "base_link")

    # --- public -------------------------------------------------------------------------------
    def odometry(self) -> Trajectory:
        return self._trajectory(self._odom_record, "odom")

    def reference(self) -> Trajectory | None:
        return self._trajectory(self._pose_record, "map") if self._pose_record else None

    @property
    def mount(self) -> SensorMount:
        params = self._index.params
        prefix = "robot_rearlaser" if self.scan_record == "RLASER" else "robot_frontlaser"
        x = _param(params, f"{prefix}_offset", 0.0)
        y = _param(params, f"{prefix}_side_offset", 0.0)
        yaw = _param(params, f"{prefix}_angular_offset", 0.0)
        if self.scan_record == "RLASER":
            yaw += math.pi
        if self.scan_record.startswith("ROBOTLASER"):
            first = self._index.lasers[self.scan_record][0]
            if first[2] is not None and first[3] is not None:
                x, y, yaw = (float(v) for v in se2.between(first[3], first[2]))
        return SensorMount((x, y, float(se2.wrap_angle(yaw))))

    def _geometry(self, laser: _Laser) -> ScanGeometry:
        n = len(laser.ranges)
        if laser.layout is not None:
            start, increment, range_max = laser.layout
            return ScanGeometry(start, increment, n, 0.0, range_max)
        if n not in self._geometries:
            params = self._index.params
            front = self.scan_record == "FLASER"
            res_deg = _param(params, "laser_front_laser_resolution", 0.0) if front else 0.0
            increment = math.radians(res_deg) if res_deg > 0 else math.pi / max(n - 1, 1)
            name = "robot_front_laser_max" if front else "robot_rear_laser_max"
            range_max = _param(params, name, DEFAULT_RANGE_MAX)
            start = -0.5 * increment * (n - 1)
            self._geometries[n] = ScanGeometry(start, increment, n, 0.0, range_max)
        return self._geometries[n]

    def scans(self) -> Generator[LaserScan, None, None]:
        stamps = dict(zip(self._lines.tolist(), self._stamps.tolist(), strict=True))
        for number, tokens in _lines(self.path, _Reading()):
            if number in stamps and tokens and tokens[0] == self.scan_record:
                laser = parse_laser(tokens)  # the index pass parsed this line already
                ranges = laser.ranges.astype(np.float32)
                yield LaserScan(stamps[number], ranges, self._geometry(laser), "laser")

    def info(self) -> LogInfo:
        index = self._index
        topics = tuple(TopicInfo(k, "CARMEN record", n) for k, n in sorted(index.counts.items()))
        timed = self.clock == "timestamps" and len(self._stamps)
        with closing(self.scans()) as stream:
            first = next(stream, None)
        return LogInfo(
            path=str(self.path),
            format=self.format,
            topics=topics,
            start=float(self._stamps[0]) if timed else None,
            end=float(self._stamps[-1]) if timed else None,
            scan_topic=self.scan_record,
            scan_count=index.counts[self.scan_record],
            geometry=None if first is None else first.geometry,
            frames=(("odom", "base_link"), ("base_link", "laser")),
            odometry_source=self._odom_record,
            reference_source=self._pose_record or None,
            mount=self.mount,
            notes=tuple(self.notes),
        )
