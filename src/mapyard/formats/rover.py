"""The rover log of BreezySLAM's examples (``exp1.dat``): wheel encoder ticks and a Hokuyo URG-04LX.

One line per scan, white-space separated: ``t_us``, an unidentified field, cumulative left and right
wheel ticks, 21 more fields (unused), then 682 ranges in millimetres. The lines have a double space
before the ranges, after 25 fields; BreezySLAM's own loader (``examples/mines.py``) instead starts
the ranges at field 24 and drops the line's last value (``split()[0:-1]``), one beam off.

The rover (CoreSLAM's, Steux & El Hamzaoui 2010): wheel radius 77 mm, half axle 165 mm, 2000 ticks
per wheel revolution, the laser 145 mm ahead of the axle. The URG-04LX measures steps 44..725 of
1024 per turn with step 384 straight ahead (Hokuyo's specification): 682 beams 2π/1024 apart over
239.8°. Readings below 20 mm are error codes: 0 (no echo) becomes +inf (max range), 1..19 NaN.
The odometry is integrated from the ticks (:func:`mapyard.scan.odometry.odometry_from_ticks`);
there is no ground truth.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import LogFormatError
from mapyard.formats.laserlog import LaserLog, LogInfo, TopicInfo
from mapyard.scan.odometry import odometry_from_ticks
from mapyard.scan.types import LaserScan, ScanGeometry, SensorMount, Trajectory

HEADER_FIELDS = 25
URG04LX = ScanGeometry(
    angle_min=(44 - 384) * 2.0 * math.pi / 1024,
    angle_increment=2.0 * math.pi / 1024,
    num_beams=682,
    range_min=0.02,
    range_max=5.6,
)
MAX_LINE = 1 << 16


@dataclass(frozen=True, slots=True)
class Rover:
    """Geometry of a differential-drive rover with a laser ahead of its axle (SI units)."""

    wheel_radius: float = 0.077
    half_axle: float = 0.165
    ticks_per_rev: float = 2000.0
    laser_offset: float = 0.145


def ranges_from_mm(values: NDArray[np.float64]) -> NDArray[np.float32]:
    """URG-04LX millimetres to REP 117 metres: 0 → +inf (no echo), 1..19 → NaN (error codes)."""
    out = (values * 1e-3).astype(np.float32)
    out[values == 0] = np.inf
    out[(values > 0) & (values < 20)] = np.nan
    return out


class RoverLog(LaserLog):
    """A BreezySLAM-style rover log: scans plus odometry integrated from wheel ticks.

    Args:
        path: the ``.dat`` file.
        rover: the rover's geometry (defaults: BreezySLAM's ``Rover`` and ``MinesLaser``).
        geometry: the laser's beam layout.

    Raises:
        LogFormatError: no line of the file has the expected layout.
    """

    def __init__(
        self, path: str | Path, *, rover: Rover | None = None, geometry: ScanGeometry = URG04LX
    ) -> None:
        super().__init__(path, "rover")
        self.rover = rover or Rover()
        self.geometry = geometry
        self._fields = HEADER_FIELDS + geometry.num_beams
        self._index()

    def _rows(self) -> Iterator[tuple[int, NDArray[np.float64] | None]]:
        """(line number, values) per line; None for a line of the wrong layout."""
        with self.path.open("rt", encoding="latin-1") as f:
            for number, line in enumerate(iter(lambda: f.readline(MAX_LINE), ""), start=1):
                tokens = line.split()
                if not tokens:
                    continue
                try:
                    values = np.array(tokens, dtype=np.float64)
                except ValueError:
                    yield number, None
                    continue
                ok = len(values) == self._fields and bool(np.all(np.isfinite(values)))
                yield number, values if ok else None

    def _index(self) -> None:
        lines: list[int] = []
        header: list[NDArray[np.float64]] = []
        bad = backwards = 0
        last = -math.inf
        for number, values in self._rows():
            if values is None:
                bad += 1
            elif values[0] * 1e-6 <= last:
                backwards += 1
            else:
                last = values[0] * 1e-6
                lines.append(number)
                header.append(values[:4])
        if not lines:
            raise LogFormatError(
                f"{self.path}: no line has the rover layout ({self._fields} numbers: t_us, ?, "
                "left ticks, right ticks, 21 unused, ranges in mm)"
            )
        if bad:
            self.note(f"skipped {bad} lines that are not {self._fields} finite numbers")
        if backwards:
            self.note(f"skipped {backwards} lines whose time did not increase")
        self._lines = set(lines)
        h = np.array(header)
        self._stamps, self._ticks = h[:, 0] * 1e-6, h[:, 2:4]

    def scans(self) -> Generator[LaserScan, None, None]:
        it = iter(self._stamps.tolist())
        for number, values in self._rows():
            if number in self._lines and values is not None:
                ranges = ranges_from_mm(values[HEADER_FIELDS:])
                yield LaserScan(next(it), ranges, self.geometry, "laser")

    def odometry(self) -> Trajectory:
        r = self.rover
        return odometry_from_ticks(
            self._stamps,
            self._ticks[:, 0],
            self._ticks[:, 1],
            wheel_radius=r.wheel_radius,
            half_axle=r.half_axle,
            ticks_per_rev=r.ticks_per_rev,
        )

    def reference(self) -> Trajectory | None:
        return None

    @property
    def mount(self) -> SensorMount:
        return SensorMount((self.rover.laser_offset, 0.0, 0.0))

    def info(self) -> LogInfo:
        n = len(self._stamps)
        return LogInfo(
            path=str(self.path),
            format=self.format,
            topics=(
                TopicInfo("laser", f"URG-04LX, {self.geometry.num_beams} ranges in mm", n),
                TopicInfo("wheel ticks", "cumulative left, right encoder counts", n),
            ),
            start=float(self._stamps[0]),
            end=float(self._stamps[-1]),
            scan_topic="laser",
            scan_count=n,
            geometry=self.geometry,
            frames=(("odom", "base_link"), ("base_link", "laser")),
            odometry_source="wheel ticks (differential drive)",
            reference_source=None,
            mount=self.mount,
            notes=(*self.notes, "no ground truth in this log"),
        )
