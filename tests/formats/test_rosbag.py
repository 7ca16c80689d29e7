"""ROS bag reader: the three real bags, and bags made here with rosbags' own writer (bad input)."""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mapyard.errors import LogFormatError
from mapyard.formats.rosbag import RosbagLog
from mapyard.geometry import se2
from mapyard.scan.types import INVALID, MAX_RANGE
from tests.conftest import data_file

BAGS = "logs/bags/"
NOETIC = get_typestore(Stores.ROS1_NOETIC)


# --- bags written here ------------------------------------------------------------------------
def _header(t: float, frame: str) -> Any:
    sec = math.floor(t)
    stamp = NOETIC.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))
    return NOETIC.types["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)


def _scan(t: float, ranges: list[float], increment: float = 0.1) -> Any:
    return NOETIC.types["sensor_msgs/msg/LaserScan"](
        header=_header(t, "/laser"),
        angle_min=-0.1,
        angle_max=-0.1 + (len(ranges) - 1) * increment,
        angle_increment=increment,
        time_increment=0.0,
        scan_time=0.0,
        range_min=0.1,
        range_max=10.0,
        ranges=np.array(ranges, np.float32),
        intensities=np.zeros(0, np.float32),
    )


def _raw_bag(path: Path, scans: list[tuple[float, object]], extra: dict | None = None) -> Path:
    """A ROS1 bag with /scan messages (bag time = given t) and optional raw extra messages."""
    with Writer(path) as writer:
        conn = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=NOETIC)
        for t, msg in scans:
            data = NOETIC.serialize_ros1(msg, "sensor_msgs/msg/LaserScan") if msg else b"\x01"
            writer.write(conn, round(t * 1e9), bytes(data))
        for topic, (msgtype, msgdef, md5, payloads) in (extra or {}).items():
            c = writer.add_connection(topic, msgtype, msgdef=msgdef, md5sum=md5)
            for t, data in payloads:
                writer.write(c, round(t * 1e9), data)
    return path


def test_stamps_going_backwards_and_undecodable_messages_are_counted(tmp_path: Path) -> None:
    scans = [(1.0, _scan(1.0, [1, 2, 3])), (2.0, _scan(0.5, [1, 2, 3])),
             (3.0, None), (4.0, _scan(4.0, [float("nan"), np.inf, 2.0]))]  # fmt: skip
    with RosbagLog(_raw_bag(tmp_path / "b.bag", scans)) as log:
        got = list(log.scans())
    assert [s.stamp for s in got] == [1.0, 4.0]
    assert got[0].frame_id == "laser"  # the old leading slash is stripped
    assert np.isnan(got[1].ranges[0]) and np.isposinf(got[1].ranges[1])
    assert list(got[1].status()[:2]) == [INVALID, MAX_RANGE]
    notes = " | ".join(log.notes)
    assert "1 scans were skipped: their stamp went backwards" in notes
    assert "skipped 1 scan messages that could not be deserialised" in notes


def test_impossible_layout_is_skipped_and_counted(tmp_path: Path) -> None:
    scans = [(1.0, _scan(1.0, [1, 2], increment=0.0)), (2.0, _scan(2.0, [1, 2]))]
    with RosbagLog(_raw_bag(tmp_path / "b.bag", scans)) as log:
        assert [s.stamp for s in log.scans()] == [2.0]
        assert any("impossible beam layout" in n and "angle_increment" in n for n in log.notes)


def _blob(md5: str | None = None) -> tuple:
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg("uint8[] data", "my_msgs/msg/Blob"))
    msgdef, real = store.generate_msgdef("my_msgs/msg/Blob")
    return ("my_msgs/msg/Blob", msgdef, md5 or real, [(1.0, b"\x00\x00\x00\x00")])


def test_unknown_message_type_and_missing_topics(tmp_path: Path) -> None:
    path = _raw_bag(tmp_path / "b.bag", [(1.0, _scan(1.0, [1.0]))], {"/blob": _blob()})
    with pytest.raises(LogFormatError, match=r"scan_topic='/blob' has type my_msgs/msg/Blob"):
        RosbagLog(path, scan_topic="/blob")
    with pytest.raises(LogFormatError, match=r"odom_topic='/nope' is not in the bag"):
        RosbagLog(path, odom_topic="/nope")
    with RosbagLog(path) as log:  # the unknown type does not stop the rest
        assert len(log.read_all()) == 1
        with pytest.raises(LogFormatError, match="no odometry"):
            log.odometry()
        assert log.reference() is None


def test_a_wrong_definition_hash_is_a_clear_error(tmp_path: Path) -> None:
    path = _raw_bag(tmp_path / "b.bag", [(1.0, _scan(1.0, [1.0]))], {"/blob": _blob("0" * 32)})
    with pytest.raises(LogFormatError, match=r"my_msgs/msg/Blob' hash mismatch") as err:
        RosbagLog(path)
    assert "reindex" not in str(err.value)


def test_no_laser_scan_topic(tmp_path: Path) -> None:
    path = tmp_path / "b.bag"
    with Writer(path) as writer:
        conn = writer.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=NOETIC)
        writer.write(conn, 1, b"")
    with pytest.raises(LogFormatError, match=r"no sensor_msgs/LaserScan topic; topics: /odom"):
        RosbagLog(path)


def test_old_tf_message_with_slashes(tmp_path: Path) -> None:
    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms",
                                      "tf/msg/tfMessage"))  # fmt: skip
    t = store.types

    def tf(parent: str, child: str, x: float, yaw: float) -> bytes:
        rot = t["geometry_msgs/msg/Quaternion"](x=0, y=0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        tr = t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=x, y=0, z=0.3), rotation=rot
        )
        msg = t["tf/msg/tfMessage"](transforms=[t["geometry_msgs/msg/TransformStamped"](
            header=_header(1.0, parent), child_frame_id=child, transform=tr)])  # fmt: skip
        return bytes(store.serialize_ros1(msg, "tf/msg/tfMessage"))

    msgdef, md5 = store.generate_msgdef("tf/msg/tfMessage")
    payloads = [(1.0, tf("/odom", "/base_link", 2.0, 0.5)), (1.0, tf("/base_link", "/laser", 0.2,
                math.pi))]  # fmt: skip
    path = _raw_bag(tmp_path / "b.bag", [(1.0, _scan(1.0, [1.0]))],
                    {"/tf": ("tf/msg/tfMessage", msgdef, md5, payloads)})  # fmt: skip
    with RosbagLog(path) as log:
        info = log.info()
        assert set(info.frames) == {("odom", "base_link"), ("base_link", "laser")}
        x, y, yaw = log.mount.pose
        assert (x, y, abs(yaw)) == pytest.approx((0.2, 0.0, math.pi))
        assert log.mount.height == pytest.approx(0.3)
        odom = log.odometry()
        assert (odom.frame_id, odom.child_frame_id) == ("odom", "base_link")
        np.testing.assert_allclose(odom.poses, [[2.0, 0.0, 0.5]], atol=1e-12)


def test_truncated_bag_is_a_clear_error(tmp_path: Path) -> None:
    source = data_file(BAGS + "lgfloor2.bag")
    data = source.read_bytes()
    for size in (100, len(data) // 2, len(data) - 10):
        cut = tmp_path / f"cut{size}.bag"
        cut.write_bytes(data[:size])
        with pytest.raises(LogFormatError, match=r"cannot open the bag.*rosbag reindex"):
            RosbagLog(cut)


# --- the real bags ------------------------------------------------------------------------------
@pytest.mark.realdata
def test_lgfloor2() -> None:
    path = data_file(BAGS + "lgfloor2.bag")
    with RosbagLog(path) as log:
        info = log.info()
        batch = log.read_all()
        odom = log.odometry()
    assert info.format == "rosbag1" and info.scan_topic == "/base_scan"
    assert batch.ranges.shape == (1640, 512) and info.scan_count == 1640  # data README
    g = batch.geometry
    assert g.angle_min == pytest.approx(-math.pi / 2, abs=1e-6)  # ±90°
    assert g.angle_min + 511 * g.angle_increment == pytest.approx(math.pi / 2, abs=0.01)
    assert g.range_max == pytest.approx(5.6)
    assert info.duration == pytest.approx(163, abs=1)
    assert np.all(np.diff(batch.stamps) >= 0)
    assert {("odom", "base_link"), ("base_link", "laser")} <= set(info.frames)
    assert info.odometry_source == "tf odom → base_link" and log.reference() is None
    # Against rosbags alone: the first /base_link → /laser transform and every /odom sample.
    first, stamps = None, []
    with AnyReader([path]) as reader:
        tf = [c for c in reader.connections if c.topic == "/tf"]
        for conn, _, raw in reader.messages(connections=tf):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            for tr in msg.transforms:
                if tr.child_frame_id == "/laser" and first is None:
                    first = tr.transform
                if tr.child_frame_id == "/base_link":
                    stamps.append(tr.header.stamp.sec + tr.header.stamp.nanosec * 1e-9)
    assert first is not None
    assert log.mount.pose[:2] == pytest.approx((first.translation.x, first.translation.y))
    assert log.mount.height == pytest.approx(first.translation.z)
    assert len(odom) == len(stamps) and odom.stamps == pytest.approx(np.array(stamps))


@pytest.mark.realdata
def test_jarvis_ground_truth_matches_the_readme() -> None:
    with RosbagLog(data_file(BAGS + "jarvis_circular_path_fast.bag")) as log:
        info = log.info()
        ref = log.reference()
        scans = list(log.scans())
        odom = log.odometry()
    assert info.scan_topic == "/driver_laser_navigation/laser_scan"  # the 1 440-beam NAV350
    assert len(scans) == 204 and scans[0].geometry.num_beams == 1440
    assert info.duration == pytest.approx(25.5, abs=0.1)
    assert any("2 LaserScan topics" in n for n in info.notes)
    # The launch file: "odom -> base_footprint is 0.383m, 0.054m, 0.089rad in this bag".
    assert odom.child_frame_id == "base_footprint"
    assert odom.poses[0] == pytest.approx([0.383, 0.054, 0.089], abs=0.01)
    assert ref is not None and len(ref) == 204 and ref.frame_id == "map"
    assert info.reference_source == "/pose_ground_truth"
    # The README: a pose in the map frame is inverse(correction) ⊕ raw ground truth.
    correction = np.array([-14.5115, -3.7328, 0.02681])
    first = se2.compose(se2.inverse(correction), ref.poses[0])
    assert first[:2] == pytest.approx([14.903, 6.074], abs=2e-3)
    assert math.degrees(first[2]) % 360 == pytest.approx(179.0, abs=0.1)
    assert log.mount.height == pytest.approx(2.0, abs=0.3)  # NAV350 about 2 m high


@pytest.mark.realdata
def test_guardian_mount_is_the_chain_of_tf_transforms() -> None:
    path = data_file(BAGS + "guardian_3.bag")
    with RosbagLog(path) as log:
        info = log.info()
        odom = log.odometry()
        n = sum(1 for _ in log.scans())
        nan = sum(int(np.count_nonzero(s.status() == INVALID)) for s in log.scans())
    assert info.scan_topic == "/scan" and n == 1036
    assert info.geometry is not None and info.geometry.num_beams == 681
    assert nan > 0  # this driver writes NaN for invalid beams; they stay NaN
    assert info.odometry_source == "/guardian_node/odom" and odom.child_frame_id == "base_footprint"
    # base_footprint→base_link z 0.069; base_link→laser_tilt_mount_link (0.46781, 0, 0.24299);
    # the tilt joint (≈ 0); laser_tilt_link→hokuyo_frontal_laser_link (0.018, 0, 0.06).
    assert log.mount.pose == pytest.approx((0.46781 + 0.018, 0.0, 0.0), abs=1e-4)
    assert log.mount.height == pytest.approx(0.069 + 0.24299 + 0.06, abs=1e-4)
    with RosbagLog(path, scan_topic="/hokuyo_back_scan") as back:
        x, _, yaw = back.mount.pose  # base_link→hokuyo_back_laser_link: x −0.43171, turned 180°
        assert x == pytest.approx(-0.43171) and abs(yaw) == pytest.approx(math.pi, abs=1e-6)
        assert back.info().scan_count == 1038


@pytest.mark.realdata
def test_a_copy_without_the_bag_suffix_is_refused_by_open_log(tmp_path: Path) -> None:
    from mapyard.formats.log import open_log

    copy = tmp_path / "lgfloor2.dat"
    shutil.copy(data_file(BAGS + "lgfloor2.bag"), copy)
    with pytest.raises(LogFormatError, match=r"rename it to end in \.bag"):
        open_log(copy)


def test_rosbag2_sqlite_folder_and_db3_file(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Writer as Writer2

    from mapyard.formats.log import open_log

    store = get_typestore(Stores.ROS2_HUMBLE)
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=5, nanosec=250_000_000)
    header = t["std_msgs/msg/Header"](stamp=stamp, frame_id="laser")
    scan = t["sensor_msgs/msg/LaserScan"](
        header=header, angle_min=0.0, angle_max=0.2, angle_increment=0.1, time_increment=0.0,
        scan_time=0.0, range_min=0.1, range_max=4.0, ranges=np.array([1, 2, 3], np.float32),
        intensities=np.zeros(0, np.float32),
    )  # fmt: skip
    rot = t["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0, w=1)
    tr = t["geometry_msgs/msg/TransformStamped"](
        header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="base_link"),
        child_frame_id="laser",
        transform=t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=0.3, y=0.1, z=0.2), rotation=rot
        ),
    )
    folder = tmp_path / "run"
    with Writer2(folder, version=9) as writer:
        c1 = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=store)
        c2 = writer.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=store)
        writer.write(c2, 5_000_000_000, store.serialize_cdr(
            t["tf2_msgs/msg/TFMessage"](transforms=[tr]), "tf2_msgs/msg/TFMessage"))  # fmt: skip
        writer.write(c1, 5_250_000_000, store.serialize_cdr(scan, "sensor_msgs/msg/LaserScan"))
    db3 = next(folder.glob("*.db3"))
    for path in (folder, db3):
        with open_log(path) as log:
            assert log.format == "rosbag2"
            (got,) = list(log.scans())
            assert got.stamp == 5.25 and got.ranges.tolist() == [1, 2, 3]
            assert log.mount.pose == pytest.approx((0.3, 0.1, 0.0)) and log.mount.height == 0.2
            assert ("base_link", "laser") in log.info().frames


def test_odometry_going_backwards_is_dropped_and_counted(tmp_path: Path) -> None:
    t = NOETIC.types

    def odom(stamp: float, x: float) -> bytes:
        pose = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=x, y=0, z=0),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0, w=1),
        )
        vec = t["geometry_msgs/msg/Vector3"](x=0, y=0, z=0)
        msg = t["nav_msgs/msg/Odometry"](
            header=_header(stamp, "/odom"),
            child_frame_id="/base_link",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=t["geometry_msgs/msg/Twist"](linear=vec, angular=vec),
                covariance=np.zeros(36),
            ),
        )
        return bytes(NOETIC.serialize_ros1(msg, "nav_msgs/msg/Odometry"))

    msgdef, md5 = NOETIC.generate_msgdef("nav_msgs/msg/Odometry")
    payloads = [(1.0, odom(1.0, 0.0)), (2.0, odom(2.0, 1.0)), (3.0, odom(1.5, 9.0)),
                (4.0, odom(2.0, 9.0)), (5.0, odom(3.0, 2.0))]  # fmt: skip
    extra = {"/wheel_odom": ("nav_msgs/msg/Odometry", msgdef, md5, payloads)}
    with RosbagLog(_raw_bag(tmp_path / "b.bag", [(1.0, _scan(1.0, [1.0]))], extra)) as log:
        traj = log.odometry()
        assert traj.stamps.tolist() == [1.0, 2.0, 3.0] and traj.poses[:, 0].tolist() == [0, 1, 2]
        assert (traj.frame_id, traj.child_frame_id) == ("odom", "base_link")
        assert "dropped 2 of 5 odometry samples whose stamp was not after" in " ".join(log.notes)
