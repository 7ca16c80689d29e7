"""Writing runs to MCAP and ROS1 bags: read back by rosbags and by our reader, identical."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from mapyard.errors import LogFormatError, ParameterError
from mapyard.formats.log import open_log
from mapyard.formats.rosmsg import quaternion_matrix
from mapyard.formats.writer import mount_quaternion, write_run
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.scan.types import LaserScan, ScanGeometry, SensorMount, Trajectory
from tests.conftest import data_file

Format = Literal["mcap", "bag"]
GEOMETRY = ScanGeometry(-1.0, 0.5, 5, 0.1, 8.0)
# sensor_msgs/LaserScan holds angles and range limits as float32:
ON_THE_WIRE = ScanGeometry(-1.0, 0.5, 5, float(np.float32(0.1)), 8.0)
T0 = 1_700_000_000.123456789  # large Unix stamps: float seconds must survive sec + nanosec


def _scans(n: int = 12) -> list[LaserScan]:
    rng = np.random.default_rng(1)
    out = []
    for i in range(n):
        r = rng.uniform(0.2, 7.0, 5).astype(np.float32)
        r[i % 5] = [np.inf, -np.inf, np.nan, 0.05, 8.0][i % 5]  # every REP 117 state
        out.append(LaserScan(T0 + 0.1 * i, r, GEOMETRY, "laser"))
    return out


def _trajectory(frame: str, child: str, n: int = 30, shift: float = 0.0) -> Trajectory:
    t = T0 - 0.05 + 0.047 * np.arange(n, dtype=np.float64)
    poses = np.stack([np.cos(t - T0) + shift, np.sin(t - T0), np.linspace(-3, 3, n)], 1)
    return Trajectory(t, poses, frame, child)


def _grid() -> OccupancyGrid:
    data = np.full((4, 6), -1, np.int8)
    data[1, 2], data[2, :] = 100, 0
    return OccupancyGrid(data, 0.05, (-1.5, 2.0, 0.0))


MOUNT = SensorMount((0.2, -0.05, 0.3), 0.25)


@pytest.mark.parametrize("fmt", ["mcap", "bag"])
def test_round_trip_through_our_reader(tmp_path: Path, fmt: Format) -> None:
    scans, odom = _scans(), _trajectory("odom", "base_link")
    truth = _trajectory("map", "base_link", shift=1.0)
    path = tmp_path / f"run.{fmt}"
    counts = write_run(path, iter(scans), odom, mount=MOUNT, ground_truth=truth, grid=_grid(),
                       format=fmt)  # fmt: skip
    assert counts == {"/scan": 12, "/odom": 30, "/tf": 30, "/ground_truth": 30, "/map": 1}
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary left behind
    with open_log(path) as log:
        back = list(log.scans())
        assert [s.stamp for s in back] == [s.stamp for s in scans]
        for a, b in zip(back, scans, strict=True):
            assert a.ranges.tobytes() == b.ranges.tobytes()  # bit for bit, NaN and ±inf too
            assert a.geometry == ON_THE_WIRE and a.frame_id == "laser"
        got = log.odometry()
        assert np.array_equal(got.stamps, odom.stamps)
        np.testing.assert_allclose(got.poses, odom.poses, atol=1e-12)
        ref = log.reference()
        assert ref is not None and ref.frame_id == "map"
        np.testing.assert_allclose(ref.poses, truth.poses, atol=1e-12)
        assert log.mount.pose == pytest.approx(MOUNT.pose) and log.mount.height == 0.25
        info = log.info()
    assert info.format == ("rosbag2" if fmt == "mcap" else "rosbag1")
    assert info.odometry_source == "/odom" and info.reference_source == "/ground_truth"
    assert set(info.frames) == {("odom", "base_link"), ("base_link", "laser")}


@pytest.mark.parametrize("fmt", ["mcap", "bag"])
def test_rosbags_reads_the_standard_topics(tmp_path: Path, fmt: Format) -> None:
    path = tmp_path / f"run.{fmt}"
    write_run(path, _scans(3), _trajectory("odom", "base_link", 4), mount=MOUNT, grid=_grid(),
              format=fmt)  # fmt: skip
    seen: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([path]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, t_ns, raw in reader.messages():
            seen.setdefault(conn.topic, []).append((t_ns, reader.deserialize(raw, conn.msgtype)))
    assert types == {
        "/scan": "sensor_msgs/msg/LaserScan",
        "/odom": "nav_msgs/msg/Odometry",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/map": "nav_msgs/msg/OccupancyGrid",
    }
    ((t_map, grid),) = seen["/map"]
    assert grid.info.width == 6 and grid.info.height == 4
    assert grid.info.resolution == pytest.approx(0.05)  # float32 on the wire
    assert grid.info.origin.position.x == -1.5 and grid.header.frame_id == "map"
    assert np.array_equal(np.asarray(grid.data).reshape(4, 6), _grid().data)  # row 0 = lowest y
    all_times = [t for msgs in seen.values() for t, _ in msgs]
    assert t_map == min(all_times)
    tf = seen["/tf"][0][1].transforms
    assert [(x.header.frame_id, x.child_frame_id) for x in tf] == [
        ("odom", "base_link"), ("base_link", "laser")]  # fmt: skip
    scan_times = [t for t, _ in seen["/scan"]]
    assert scan_times == [round((s.stamp - math.floor(s.stamp)) * 1e9) + math.floor(s.stamp)
                          * 10**9 for s in _scans(3)]  # fmt: skip


def test_mcap_is_valid_for_the_mcap_library(tmp_path: Path) -> None:
    mcap_reader = pytest.importorskip("mcap.reader", reason="the mcap package is not installed")
    path = tmp_path / "run.mcap"
    write_run(path, _scans(3), _trajectory("odom", "base_link", 4), mount=MOUNT)
    with path.open("rb") as f:
        summary = mcap_reader.make_reader(f).get_summary()
    schemas = {s.name: s.encoding for s in summary.schemas.values()}
    assert schemas["sensor_msgs/msg/LaserScan"] == "ros2msg"
    channels = {c.topic: c.message_encoding for c in summary.channels.values()}
    assert channels == {"/scan": "cdr", "/odom": "cdr", "/tf": "cdr"}
    assert summary.statistics.message_count == 3 + 4 + 4


def test_upside_down_mount_round_trips() -> None:
    mount = SensorMount((0.1, 0.0, 0.7), 0.4, upside_down=True)
    r = quaternion_matrix(*mount_quaternion(mount))
    # A flipped laser: its z axis points down and its x axis is yawed by 0.7 rad.
    assert r[:, 2] == pytest.approx([0, 0, -1])
    assert math.atan2(r[1, 0], r[0, 0]) == pytest.approx(0.7)


def test_upside_down_mount_is_read_back(tmp_path: Path) -> None:
    mount = SensorMount((0.1, 0.0, 0.7), 0.4, upside_down=True)
    path = tmp_path / "run.bag"
    write_run(path, _scans(2), _trajectory("odom", "base_link", 3), mount=mount, format="bag")
    with open_log(path) as log:
        assert log.mount.upside_down and log.mount.pose == pytest.approx(mount.pose)


def test_bad_arguments_leave_nothing_behind(tmp_path: Path) -> None:
    odom = _trajectory("odom", "base_link")
    scans = _scans()
    path = tmp_path / "run.mcap"
    with pytest.raises(ParameterError, match="time order"):
        write_run(path, [scans[1], scans[0]], odom, mount=MOUNT)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ParameterError, match="format must be"):
        write_run(path, scans, odom, mount=MOUNT, format="db3")  # type: ignore[arg-type]
    empty = Trajectory(np.zeros(0), np.zeros((0, 3)))
    with pytest.raises(ParameterError, match="at least one pose"):
        write_run(path, scans, empty, mount=MOUNT)
    write_run(path, scans, odom, mount=MOUNT)
    with pytest.raises(ParameterError, match="exists"):
        write_run(path, scans, odom, mount=MOUNT)
    assert write_run(path, scans[:2], odom, mount=MOUNT, overwrite=True)["/scan"] == 2


def test_truncated_mcap_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    write_run(path, _scans(), _trajectory("odom", "base_link"), mount=MOUNT)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(LogFormatError, match="mcap recover"):
        open_log(cut)


@pytest.mark.realdata
@pytest.mark.parametrize("fmt", ["mcap", "bag"])
def test_real_log_round_trip(tmp_path: Path, fmt: Format) -> None:
    with open_log(data_file("logs/bags/lgfloor2.bag")) as log:
        original = log.read_all()
        odom, mount = log.odometry(), log.mount
        path = tmp_path / f"lgfloor2.{fmt}"
        write_run(path, log.scans(), odom, mount=mount, format=fmt)
    with open_log(path) as back:
        batch = back.read_all()
        assert np.array_equal(batch.stamps, original.stamps)
        assert batch.ranges.tobytes() == original.ranges.tobytes()
        assert batch.geometry == original.geometry
        np.testing.assert_allclose(back.odometry().poses, odom.poses, atol=1e-12)
        assert back.mount.pose == pytest.approx(mount.pose)
