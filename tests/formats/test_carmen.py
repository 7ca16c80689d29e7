"""CARMEN reader: the four corrected logs of the data README, and hand-written hostile logs."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest

from mapyard.errors import LogFormatError
from mapyard.formats.carmen import CarmenLog
from mapyard.formats.log import open_log
from mapyard.scan.odometry import align
from mapyard.scan.types import MAX_RANGE
from tests.conftest import data_file

LOGS = {"intel": (910, 180), "aces": (440, 180), "csail": (406, 361), "freiburg-079": (4791, 360)}


def _flaser(ranges: list[float], pose: tuple[float, float, float], t: float | str) -> str:
    values = " ".join(str(r) for r in ranges)
    x, y, th = pose
    return f"FLASER {len(ranges)} {values} {x} {y} {th} {x} {y} {th} {t} host {t}\n"


def _odom(pose: tuple[float, float, float], t: float | str) -> str:
    return f"ODOM {pose[0]} {pose[1]} {pose[2]} 0 0 0 {t} host {t}\n"


def _write(path: Path, lines: list[str], gz: bool = False) -> Path:
    text = "".join(lines).encode("latin-1")
    path.write_bytes(gzip.compress(text) if gz else text)
    return path


def _log(tmp_path: Path) -> list[str]:
    return [
        "# a comment\n",
        "PARAM robot_front_laser_max 5.0 host 0\n",
        "PARAM robot_frontlaser_offset 0.1 host 0\n",
        _odom((0, 0, 0), 0.5),
        _flaser([1, 2, 3], (0.0, 0.0, 0.0), 1.0),
        _odom((1, 0, 0), 1.5),
        _flaser([1, 6, 3], (1.0, 0.0, 0.0), 2.0),
        "FLASER 3 1.0 abc 2.0 0 0 0 0 0 0 2.5 host 2.5\n",  # garbage number
        "FLASER 99 1.0 2.0\n",  # more readings announced than present
        "\x00\x01 binary junk\n",
        "SYNC 1 2 3\n",  # an unknown record type
        _flaser([1, 2, 3], (5.0, 0.0, 0.0), 1.7),  # time going backwards
        _odom((2, 0, 0), 2.5),
        _flaser([1, 2, 3], (2.0, 0.0, 0.0), 3.0),
        _odom((3, 0, 0), 3.5),
    ]


def test_hostile_lines_are_counted_not_fatal(tmp_path: Path) -> None:
    log = CarmenLog(_write(tmp_path / "run.log", _log(tmp_path)))
    batch = log.read_all()
    assert batch.stamps.tolist() == [1.0, 2.0, 3.0] and log.clock == "timestamps"
    assert batch.ranges.tolist() == [[1, 2, 3], [1, 6, 3], [1, 2, 3]]
    assert batch.geometry.range_max == 5.0  # PARAM robot_front_laser_max
    assert batch.geometry.angle_min == pytest.approx(-math.pi / 2)  # 3 beams over 180°
    assert batch.geometry.angle_increment == pytest.approx(math.pi / 2)
    assert list(batch.scan(1).status()).count(MAX_RANGE) == 1  # 6 m >= 5 m
    notes = " | ".join(log.notes)
    assert "skipped 2 malformed FLASER lines (first at line 8)" in notes
    assert "skipped 1 unreadable lines" in notes
    assert "SYNC ×1" in notes
    assert "skipped 1 scans whose timestamp went backwards" in notes
    assert log.mount.pose == (0.1, 0.0, 0.0)
    odom = log.odometry()
    assert odom.stamps.tolist() == [0.5, 1.5, 2.5, 3.5] and odom.poses[:, 0].tolist() == [
        0,
        1,
        2,
        3,
    ]
    assert log.reference() is None  # not a corrected log: FLASER poses are not a reference
    aligned = align(batch, odom)
    assert aligned.poses[:, 0] == pytest.approx([0.5, 1.5, 2.5])  # halfway between ODOM lines


def test_corrected_flag_and_truncated_gzip(tmp_path: Path) -> None:
    data = gzip.compress("".join(_log(tmp_path)).encode())
    cut = tmp_path / "cut-corrected.log.gz"
    cut.write_bytes(data[: len(data) - 30])
    log = CarmenLog(cut)
    assert any(n.startswith("the file ends early") for n in log.notes)
    ref = log.reference()
    assert ref is not None and ref.poses[:, 0].tolist()[:2] == [0.0, 1.0]
    assert len(log.read_all()) == len(ref)


def test_unusable_timestamps_fall_back_to_line_order(tmp_path: Path) -> None:
    coarse = "1.13486e+09"  # 6 significant digits of Unix time, as in csail
    lines = [
        _odom((0, 0, 0), coarse),
        _flaser([1, 2], (0, 0, 0), coarse),
        _odom((0, 0, 0), 0),
        _odom((1, 0, 0), coarse),
        _flaser([1, 2], (1, 0, 0), coarse),
        _odom((2, 0, 0), coarse),
    ]
    log = CarmenLog(_write(tmp_path / "x.log", lines))
    assert log.clock == "line order" and log.info().duration is None
    assert [s.stamp for s in log.scans()] == [2.0, 5.0]  # line numbers
    odom = log.odometry()
    assert odom.stamps.tolist() == [1.0, 4.0, 6.0]  # the zero-stamped line 3 is dropped
    assert any("stamps are line numbers" in n for n in log.notes)


def test_rawlaser_and_robotlaser_layouts(tmp_path: Path) -> None:
    raw = "RAWLASER1 0 -1.5 3.0 0.5 20.0 0.01 0 4 1 2 3 4 0 10.0 host 10.0\n"
    robot = ("ROBOTLASER1 0 -1.0 2.0 1.0 30.0 0.01 0 3 5 6 7 1 0.5 "
             "1.2 0.0 0.0 1.0 0.0 0.0 0 0 0 0 0 11.0 host 11.0\n")  # fmt: skip
    path = _write(tmp_path / "r.log", [raw, robot, _odom((0, 0, 0), 9.0), _odom((1, 0, 0), 12.0)])
    log = CarmenLog(path, scan_record="RAWLASER1")
    (scan,) = list(log.scans())
    assert (scan.geometry.angle_min, scan.geometry.angle_increment) == (-1.5, 0.5)
    assert scan.geometry.range_max == 20.0 and scan.ranges.tolist() == [1, 2, 3, 4]
    rl = CarmenLog(tmp_path / "r.log")  # FLASER absent: ROBOTLASER1 comes before RAWLASER1
    assert rl.scan_record == "ROBOTLASER1"
    assert rl.mount.pose == pytest.approx((0.2, 0.0, 0.0))  # laser pose seen from the robot
    with pytest.raises(LogFormatError, match="scan_record='FLASER' is not available"):
        CarmenLog(tmp_path / "r.log", scan_record="FLASER")


def test_not_carmen(tmp_path: Path) -> None:
    path = _write(tmp_path / "x.log", ["PARAM a 1 h 0\n", "hello world\n"])
    with pytest.raises(LogFormatError, match="no readable FLASER"):
        CarmenLog(path)


@pytest.mark.realdata
@pytest.mark.parametrize("name", sorted(LOGS))
def test_real_corrected_logs(name: str) -> None:
    path = data_file(f"logs/carmen/{name}-corrected.log.gz")
    scans, beams = LOGS[name]
    with gzip.open(path, "rt") as f:
        kinds = [line.split(maxsplit=1)[0] for line in f if line.strip()]
    n_odom, n_flaser = kinds.count("ODOM"), kinds.count("FLASER")
    log = open_log(path)
    assert isinstance(log, CarmenLog)
    batch = log.read_all()
    assert batch.ranges.shape == (scans, beams)  # the data README's counts
    assert log.info().scan_count == n_flaser == scans
    ref = log.reference()
    assert ref is not None and len(ref) == scans  # FLASER poses: the corrected trajectory
    # Every FLASER is followed by an ODOM echo of its pose: odometry() leaves those out.
    assert len(log.odometry()) == n_odom - n_flaser
    aligned = align(batch, ref)
    assert aligned.skipped == 0
    np.testing.assert_allclose(aligned.poses, ref.poses, atol=1e-9)


@pytest.mark.realdata
def test_real_quirks() -> None:
    csail = CarmenLog(data_file("logs/carmen/csail-corrected.log.gz"))
    assert csail.clock == "line order"  # 6 significant digits of Unix time
    g = csail.read_all().geometry
    assert (g.angle_min, g.angle_increment) == pytest.approx((-math.pi / 2, math.radians(0.5)))
    assert g.range_max == 50.0  # PARAM robot_front_laser_max 50
    aces = CarmenLog(data_file("logs/carmen/aces-corrected.log.gz"))
    assert aces.clock == "timestamps" and aces.info().duration == pytest.approx(1339.08 - 21.0199)
    first = aces.reference()
    assert first is not None
    assert first.poses[0] == pytest.approx([0.89706, -0.180771, -0.454003])  # first FLASER line
    intel = CarmenLog(data_file("logs/carmen/intel-corrected.log.gz"))
    assert intel.clock == "line order" and len(intel.read_all()) == 910  # jittery ODOM stamps
    freiburg = CarmenLog(data_file("logs/carmen/freiburg-079-corrected.log.gz"))
    assert freiburg.mount.pose == (-0.04, 0.0, 0.0)  # PARAM robot_frontlaser_offset -0.04
    fg = freiburg.read_all().geometry
    assert fg.range_max == 80.99 and fg.angle_min == pytest.approx(-math.radians(89.75))
    big = sum(int(np.count_nonzero(s.ranges >= 80.99)) for s in freiburg.scans())
    flagged = sum(int(np.count_nonzero(s.status() == MAX_RANGE)) for s in freiburg.scans())
    assert big == flagged > 0  # the 81.91 "no return" readings are max range
