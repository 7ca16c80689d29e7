"""open_log and format sniffing, scan/pose alignment, LogInfo, and the ``log info`` command body."""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest

from mapyard.cli.log import log_info_command
from mapyard.errors import LogFormatError, ParameterError
from mapyard.formats.carmen import CarmenLog
from mapyard.formats.log import open_log, sniff_format
from mapyard.formats.rosbag import RosbagLog
from mapyard.formats.rover import RoverLog
from mapyard.formats.writer import write_run
from mapyard.scan.odometry import AlignedScans, align
from mapyard.scan.types import LaserScan, ScanBatch, ScanGeometry, SensorMount, Trajectory
from tests.conftest import data_file

G = ScanGeometry(0.0, 0.5, 3, 0.1, 5.0)


def _trajectory() -> Trajectory:
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, math.pi / 2], [1.0, 2.0, math.pi]])
    return Trajectory(np.array([0.0, 1.0, 2.0]), poses)


def test_align_interpolates_and_counts_the_scans_outside() -> None:
    stamps = np.array([-0.5, 0.5, 1.0, 1.5, 2.0, 2.5, np.nan])
    al = align(stamps, _trajectory())
    assert al.indices.tolist() == [1, 2, 3, 4]
    assert (al.skipped_before, al.skipped_after, al.skipped) == (2, 1, 3)  # NaN counts as before
    np.testing.assert_allclose(
        al.poses, [[0.5, 0, math.pi / 4], [1, 0, math.pi / 2], [1, 1, 3 * math.pi / 4],
                   [1, 2, -math.pi]], atol=1e-12)  # fmt: skip
    shifted = align(stamps, _trajectory(), offset_s=0.5)  # scan i seen at stamp_i + 0.5
    assert shifted.indices.tolist() == [0, 1, 2, 3] and shifted.stamps[0] == -0.5
    assert shifted.poses[0].tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ParameterError, match="offset_s"):
        align(stamps, _trajectory(), offset_s=math.inf)
    with pytest.raises(ParameterError, match="empty trajectory"):
        align(stamps, Trajectory(np.zeros(0), np.zeros((0, 3))))


def test_align_takes_batches_and_scan_lists_and_streams() -> None:
    scans = [LaserScan(t, np.ones(3, np.float32), G) for t in (-1.0, 0.25, 1.75, 3.0)]
    batch = ScanBatch(np.array([s.stamp for s in scans]), np.ones((4, 3), np.float32), G)
    a, b = align(batch, _trajectory()), align(scans, _trajectory())
    assert a.indices.tolist() == b.indices.tolist() == [1, 2]
    np.testing.assert_array_equal(a.poses, b.poses)
    stream = AlignedScans(iter(scans), _trajectory())
    pairs = list(stream)
    assert [s.stamp for s, _ in pairs] == [0.25, 1.75]
    np.testing.assert_allclose([p for _, p in pairs], a.poses, atol=1e-12)
    assert (stream.skipped_before, stream.skipped_after) == (1, 1)


def test_sniffing_refuses_what_it_does_not_know(tmp_path: Path) -> None:
    (tmp_path / "empty.log").write_bytes(b"")
    (tmp_path / "noise.bin").write_bytes(bytes(range(256)) * 10)
    (tmp_path / "text.txt").write_text("hello\nworld\n")
    (tmp_path / "bad.gz").write_bytes(b"\x1f\x8b\x08\x00garbage")
    (tmp_path / "folder").mkdir()
    for name in ("empty.log", "noise.bin", "text.txt", "folder"):
        with pytest.raises(LogFormatError):
            open_log(tmp_path / name)
    with pytest.raises(LogFormatError, match="gzip"):
        sniff_format(tmp_path / "bad.gz")
    with pytest.raises(LogFormatError, match="no such file"):
        sniff_format(tmp_path / "missing.bag")


def test_written_runs_are_sniffed_by_content(tmp_path: Path) -> None:
    scans = [LaserScan(1.0 + 0.1 * i, np.full(3, 2.0, np.float32), G) for i in range(3)]
    odom = Trajectory(np.array([0.9, 1.5]), np.zeros((2, 3)))
    for fmt, kind in (("mcap", "rosbag2"), ("bag", "rosbag1")):
        path = tmp_path / f"run.{fmt}"
        write_run(path, scans, odom, mount=SensorMount(), format=fmt)  # type: ignore[arg-type]
        assert sniff_format(path) == kind
        with open_log(path) as log:
            assert isinstance(log, RosbagLog) and len(log.read_all()) == 3
    wrong = tmp_path / "run.db3"
    wrong.write_bytes((tmp_path / "run.mcap").read_bytes())
    with pytest.raises(LogFormatError, match="content and suffix disagree"):
        open_log(wrong)


def test_log_info_command_prints_json_and_tables(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scans = [LaserScan(1.0 + 0.1 * i, np.full(3, 2.0, np.float32), G) for i in range(4)]
    odom = Trajectory(np.array([0.9, 1.5]), np.zeros((2, 3)))
    path = tmp_path / "run.mcap"
    write_run(path, scans, odom, mount=SensorMount((0.3, 0.0, 0.0), 0.2))
    assert log_info_command(path, json_output=True) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["format"] == "rosbag2" and info["scan_count"] == 4
    assert info["geometry"]["num_beams"] == 3 and info["mount"]["pose"] == [0.3, 0.0, 0.0]
    assert {"name": "/scan", "msgtype": "sensor_msgs/msg/LaserScan", "count": 4} in info["topics"]
    assert info["duration"] == pytest.approx(0.6)  # from 0.9 s (odometry) to 1.5 s
    assert log_info_command(path, json_output=False) == 0
    out = capsys.readouterr().out
    assert "/scan" in out and "sensor_msgs/msg/LaserScan" in out and "0.300 m" in out


@pytest.mark.realdata
@pytest.mark.parametrize(
    ("relative", "cls", "kind"),
    [
        ("logs/bags/lgfloor2.bag", RosbagLog, "rosbag1"),
        ("logs/bags/jarvis_circular_path_fast.bag", RosbagLog, "rosbag1"),
        ("logs/bags/guardian_3.bag", RosbagLog, "rosbag1"),
        ("logs/carmen/intel-corrected.log.gz", CarmenLog, "carmen"),
        ("logs/carmen/aces-corrected.log.gz", CarmenLog, "carmen"),
        ("logs/carmen/csail-corrected.log.gz", CarmenLog, "carmen"),
        ("logs/carmen/freiburg-079-corrected.log.gz", CarmenLog, "carmen"),
        ("logs/rover/exp1.dat", RoverLog, "rover"),
    ],
)
def test_every_real_log_opens_and_summarises(relative: str, cls: type, kind: str) -> None:
    path = data_file(relative)
    assert sniff_format(path) == kind
    with open_log(path) as log:
        assert isinstance(log, cls)
        info = log.info()
    text = json.dumps(info.to_dict())  # JSON-ready
    assert info.scan_count > 0 and info.geometry is not None and json.loads(text)["format"] == kind


@pytest.mark.realdata
def test_a_plain_carmen_copy_is_sniffed(tmp_path: Path) -> None:
    with gzip.open(data_file("logs/carmen/aces-corrected.log.gz"), "rb") as f:
        plain = tmp_path / "aces.log"
        plain.write_bytes(f.read())
    assert sniff_format(plain) == "carmen" and len(open_log(plain).read_all()) == 440
