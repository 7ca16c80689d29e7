"""Write a run (simulated, or a processed log) to MCAP (ROS 2) or a ROS1 bag, for Foxglove and RViz.

| topic | type | what |
|---|---|---|
| ``/scan`` | sensor_msgs/LaserScan | every scan, in its own frame (``laser``) |
| ``/odom`` | nav_msgs/Odometry | every odometry sample, ``odom → base_link`` |
| ``/tf`` | tf2_msgs/TFMessage | per odometry sample: ``odom → base_link``, ``base_link → laser`` |
| ``/map`` | nav_msgs/OccupancyGrid | once, first; latched (ROS1) / transient local (ROS 2) |
| ``/ground_truth`` | nav_msgs/Odometry | optional reference, e.g. ``map → base_link`` |

Messages go out in time order; a message's log time is its header stamp. LaserScan angles and
range limits and the map's resolution are float32 on the wire (as ROS defines them). MCAP files
are written with rosbags' rosbag2 writer (MCAP storage, CDR, ROS 2 Humble definitions) and kept
as a single ``.mcap`` file (``ros2 bag play`` and Foxglove open it directly); bags with rosbags'
rosbag1 writer and ROS1 Noetic definitions. The file is written under a temporary name beside the
target and renamed when complete: a failed write leaves nothing half-written.
"""

from __future__ import annotations

import heapq
import itertools
import math
import os
import shutil
import uuid
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, Literal

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime as T
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mapyard.errors import ParameterError
from mapyard.formats.rosmsg import frame_name, split_stamp, stamp_ns, yaw_quaternion
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.scan.types import LaserScan, SensorMount, Trajectory

SCAN, ODOM = "sensor_msgs/msg/LaserScan", "nav_msgs/msg/Odometry"
TF, GRID = "tf2_msgs/msg/TFMessage", "nav_msgs/msg/OccupancyGrid"
LATCHED = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
              T(0, 0), T(0, 0), QosLiveliness.AUTOMATIC, T(0, 0), False)  # fmt: skip


def mount_quaternion(mount: SensorMount) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of the laser's attitude on the base: yaw, after a roll by pi if flipped."""
    qx, qy, qz, qw = yaw_quaternion(mount.pose[2])
    if mount.upside_down:  # q_yaw ⊗ q_roll(pi), q_roll(pi) = (1, 0, 0, 0)
        return qw, qz, 0.0, 0.0
    return qx, qy, qz, qw


class _Build:
    """ROS messages of one distribution's typestore (Humble for ROS 2, Noetic for ROS1)."""

    def __init__(self, ros1: bool) -> None:
        self.ros1 = ros1
        self.store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        if TF not in self.store.types:  # Noetic's store lacks tf2_msgs: the ROS definition
            self.store.register(
                get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TF)
            )
        self.t = self.store.types

    def serialize(self, msg: Any, msgtype: str) -> bytes:
        if self.ros1:
            return bytes(self.store.serialize_ros1(msg, msgtype))
        return bytes(self.store.serialize_cdr(msg, msgtype))

    def header(self, stamp: float, frame: str) -> Any:
        sec, nsec = split_stamp(stamp)
        time = self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        if self.ros1:
            return self.t["std_msgs/msg/Header"](seq=0, stamp=time, frame_id=frame)
        return self.t["std_msgs/msg/Header"](stamp=time, frame_id=frame)

    def pose(self, x: float, y: float, z: float, q: tuple[float, ...]) -> Any:
        point = self.t["geometry_msgs/msg/Point"](x=x, y=y, z=z)
        qx, qy, qz, qw = q
        rot = self.t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw)
        return self.t["geometry_msgs/msg/Pose"](position=point, orientation=rot)

    def scan(self, scan: LaserScan) -> Any:
        g = scan.geometry
        return self.t[SCAN](
            header=self.header(scan.stamp, frame_name(scan.frame_id)),
            angle_min=g.angle_min,
            angle_max=g.angle_min + (g.num_beams - 1) * g.angle_increment,
            angle_increment=g.angle_increment,
            time_increment=0.0,
            scan_time=0.0,
            range_min=g.range_min,
            range_max=g.range_max,
            ranges=np.ascontiguousarray(scan.ranges, dtype=np.float32),
            intensities=np.zeros(0, np.float32),
        )

    def odometry(self, stamp: float, pose: np.ndarray, frame: str, child: str) -> Any:
        t = self.t
        vec = t["geometry_msgs/msg/Vector3"]
        cov = np.zeros(36)
        return t[ODOM](
            header=self.header(stamp, frame),
            child_frame_id=child,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=self.pose(pose[0], pose[1], 0.0, yaw_quaternion(pose[2])), covariance=cov
            ),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=t["geometry_msgs/msg/Twist"](linear=vec(x=0, y=0, z=0),
                                                   angular=vec(x=0, y=0, z=0)),
                covariance=cov,
            ),
        )  # fmt: skip

    def transform(self, stamp: float, parent: str, child: str, xyz: tuple, q: tuple) -> Any:
        t = self.t
        transform = t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]),
            rotation=t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        )
        return t["geometry_msgs/msg/TransformStamped"](
            header=self.header(stamp, parent), child_frame_id=child, transform=transform
        )

    def grid(self, grid: OccupancyGrid, stamp: float, frame: str) -> Any:
        t = self.t
        x, y, yaw = grid.origin
        sec, nsec = split_stamp(stamp)
        info = t["nav_msgs/msg/MapMetaData"](
            map_load_time=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            resolution=grid.resolution,
            width=grid.width,
            height=grid.height,
            origin=self.pose(x, y, 0.0, yaw_quaternion(yaw)),
        )
        data = np.ascontiguousarray(grid.data, dtype=np.int8).reshape(-1)
        return t[GRID](header=self.header(stamp, frame), info=info, data=data)


def _check_order(scans: Iterable[LaserScan]) -> Iterator[tuple[int, int, str, Any]]:
    last = -math.inf
    for i, scan in enumerate(scans):
        if not isinstance(scan, LaserScan):
            raise ParameterError(f"scans[{i}] is a {type(scan).__name__}, not a LaserScan")
        if scan.stamp < last:
            raise ParameterError(
                f"scans must come in time order: scans[{i}].stamp {scan.stamp} < {last}"
            )
        last = scan.stamp
        yield stamp_ns(scan.stamp), 2, "/scan", scan


def _samples(traj: Trajectory, topic: str, order: int) -> Iterator[tuple[int, int, str, Any]]:
    for i in range(len(traj)):
        yield stamp_ns(float(traj.stamps[i])), order, topic, i


def _events(
    scans: Iterable[LaserScan], odometry: Trajectory, ground_truth: Trajectory | None
) -> Iterator[tuple[int, int, str, Any]]:
    streams = [_check_order(scans), _samples(odometry, "/odom", 0)]
    if ground_truth is not None:
        streams.append(_samples(ground_truth, "/ground_truth", 1))
    return heapq.merge(*streams, key=lambda e: (e[0], e[1]))


class _Sink:
    """One open bag: connections by topic, message counts."""

    def __init__(self, tmp: Path, build: _Build) -> None:
        self.build = build
        self.ros1 = build.ros1
        if self.ros1:
            self.writer: Any = Writer1(tmp)
        else:
            self.writer = Writer2(tmp, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.conns: dict[str, Any] = {}
        self.counts: dict[str, int] = {}

    def add(self, topic: str, msgtype: str, latched: bool = False) -> None:
        store = self.build.store
        if self.ros1:
            conn = self.writer.add_connection(
                topic, msgtype, typestore=store, latching=1 if latched else None
            )
        else:
            qos = [LATCHED] if latched else []
            conn = self.writer.add_connection(
                topic, msgtype, typestore=store, offered_qos_profiles=qos
            )
        self.conns[topic] = (conn, msgtype)
        self.counts[topic] = 0

    def write(self, topic: str, t_ns: int, msg: Any) -> None:
        conn, msgtype = self.conns[topic]
        self.writer.write(conn, t_ns, self.build.serialize(msg, msgtype))
        self.counts[topic] += 1

    def close(self) -> None:
        self.writer.close()


def _write(
    sink: _Sink,
    scans: Iterator[LaserScan],
    odometry: Trajectory,
    mount: SensorMount,
    ground_truth: Trajectory | None,
    grid: OccupancyGrid | None,
) -> None:
    b = sink.build
    first = next(scans, None)
    laser = frame_name(first.frame_id) if first is not None else "laser"
    odom, base = frame_name(odometry.frame_id), frame_name(odometry.child_frame_id)
    for topic, msgtype in (("/scan", SCAN), ("/odom", ODOM), ("/tf", TF)):
        sink.add(topic, msgtype)
    if ground_truth is not None:
        sink.add("/ground_truth", ODOM)
    starts = [float(odometry.stamps[0])] + ([first.stamp] if first is not None else [])
    if grid is not None:
        sink.add("/map", GRID, latched=True)
        map_frame = frame_name(ground_truth.frame_id) if ground_truth is not None else "map"
        sink.write("/map", stamp_ns(min(starts)), b.grid(grid, min(starts), map_frame))
    x, y, _ = mount.pose
    mount_q = mount_quaternion(mount)
    stream = scans if first is None else itertools.chain([first], scans)
    for t_ns, _, topic, item in _events(stream, odometry, ground_truth):
        if topic == "/scan":
            sink.write(topic, t_ns, b.scan(item))
            continue
        traj = ground_truth if topic == "/ground_truth" and ground_truth else odometry
        stamp, pose = float(traj.stamps[item]), traj.poses[item]
        sink.write(topic, t_ns, b.odometry(stamp, pose, frame_name(traj.frame_id),
                                           frame_name(traj.child_frame_id)))  # fmt: skip
        if topic == "/odom":
            tf = [
                b.transform(stamp, odom, base, (pose[0], pose[1], 0.0), yaw_quaternion(pose[2])),
                b.transform(stamp, base, laser, (x, y, mount.height), mount_q),
            ]
            sink.write("/tf", t_ns, b.t[TF](transforms=tf))


def write_run(
    path: str | os.PathLike[str],
    scans: Iterable[LaserScan],
    odometry: Trajectory,
    *,
    mount: SensorMount,
    ground_truth: Trajectory | None = None,
    grid: OccupancyGrid | None = None,
    format: Literal["mcap", "bag"] = "mcap",
    overwrite: bool = False,
) -> dict[str, int]:
    """Write scans, odometry, tf, an optional map and ground truth as MCAP or a ROS1 bag.

    Args:
        path: target file (``.mcap`` or ``.bag``).
        scans: the scans in time order; streamed, never held all at once.
        odometry: base in odom (``odom → base_link``), at least one sample.
        mount: the laser's pose on the base, published as ``base_link → laser``.
        ground_truth: optional reference trajectory, published on ``/ground_truth``.
        grid: optional map, published once on ``/map`` in the ground truth's frame (or ``map``).
        format: ``"mcap"`` (ROS 2) or ``"bag"`` (ROS1).
        overwrite: replace an existing file.

    Returns:
        Message counts per topic.

    Raises:
        ParameterError: bad format, existing target, empty odometry, scans out of order.
    """
    target = Path(path)
    if format not in ("mcap", "bag"):
        raise ParameterError(f"format must be 'mcap' or 'bag', got {format!r}")
    if target.exists() and not overwrite:
        raise ParameterError(f"{target} exists: pass overwrite=True to replace it")
    if len(odometry) == 0:
        raise ParameterError("odometry must hold at least one pose")
    tmp = target.parent / f".{target.name}.{uuid.uuid4().hex[:8]}.partial"
    try:
        sink = _Sink(tmp, _Build(ros1=format == "bag"))
        try:
            _write(sink, iter(scans), odometry, mount, ground_truth, grid)
        finally:
            sink.close()
        produced = tmp if format == "bag" else tmp / f"{tmp.name}.mcap"
        os.replace(produced, target)
    finally:
        if tmp.is_dir():
            shutil.rmtree(tmp)
        elif tmp.exists():
            tmp.unlink()
    return sink.counts
