"""ROS1 bags and ROS2 bags (``.db3``, ``.mcap``, rosbag2 folders), read through rosbags' AnyReader.

Scans come from a ``sensor_msgs/LaserScan`` topic; odometry from a ``nav_msgs/Odometry`` topic or,
if there is none, from the tf transform parent → base above the laser (``odom → base_link``);
a reference trajectory from a pose topic (``geometry_msgs/PoseStamped``,
``PoseWithCovarianceStamped`` or an Odometry whose name says ground truth). The laser's mount is
the chain of tf transforms from the base down to the scan's frame, static or first seen. Both
``tf2_msgs/TFMessage`` and old ``tf/tfMessage`` are read, and the leading slash of old frame names
is stripped everywhere (``/base_link`` is ``base_link``). Stamps are the messages' header stamps.
ROS1 message definitions come from the bag's own connections.
"""

from __future__ import annotations

import itertools
import math
import re
import weakref
from collections import Counter
from collections.abc import Collection, Generator, Iterator
from contextlib import closing, contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.typesys import Stores, get_typestore

from mapyard.errors import LogFormatError, ParameterError
from mapyard.formats.laserlog import LaserLog, LogInfo, TopicInfo, increasing
from mapyard.formats.rosmsg import (
    GeometryKey,
    frame_name,
    laser_scan,
    message_pose,
    mount_from_matrix,
    planar_pose,
    stamp_seconds,
)
from mapyard.formats.tftree import TfTree
from mapyard.scan.types import LaserScan, ScanGeometry, SensorMount, Trajectory

SCAN = "sensor_msgs/msg/LaserScan"
ODOM = "nav_msgs/msg/Odometry"
POSE = "geometry_msgs/msg/PoseStamped"
POSE_COV = "geometry_msgs/msg/PoseWithCovarianceStamped"
POSE_TYPES = (ODOM, POSE, POSE_COV)
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
TF_SOURCE = "tf"
TRUTH = re.compile(r"truth|(^|/)gt(_|/|$)", re.IGNORECASE)
SAMPLE_SCANS = 50


def _hint(err: Exception) -> str:
    text = str(err).lower()
    if "index" in text:
        return " (truncated? `rosbag reindex` rebuilds a ROS1 bag's index)"
    if "magic" in text:
        return " (truncated? `mcap recover` rebuilds an MCAP file's summary)"
    return ""


class RosbagLog(LaserLog):
    """A ROS1 bag (``.bag``) or ROS2 bag (``.db3``, ``.mcap`` file or rosbag2 folder).

    Args:
        path: the bag.
        scan_topic: LaserScan topic; default ``/scan`` if present, else the one with most beams.
        odom_topic: Odometry or pose topic, or ``"tf"``; default the Odometry topic, else tf.
        pose_topic: reference pose topic; default a pose or Odometry topic named ground truth.

    Raises:
        LogFormatError: the bag cannot be opened (truncated, damaged index), has no LaserScan
            topic, or a named topic is missing or of the wrong type.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        scan_topic: str | None = None,
        odom_topic: str | None = None,
        pose_topic: str | None = None,
    ) -> None:
        path = Path(path)
        super().__init__(path, "rosbag1" if path.suffix == ".bag" else "rosbag2")
        self._shared: AnyReader | None = None
        self._busy = False
        self.__enter__()
        try:
            self._summary()
            self.scan_topic = self._choose_scan(scan_topic)
            self._odom_topic = self._choose_pose_topic(odom_topic, "odom_topic", reference=False)
            self._pose_topic = self._choose_pose_topic(pose_topic, "pose_topic", reference=True)
        except BaseException:
            self.close()
            raise
        self._tree: TfTree | None = None
        self._first: LaserScan | None = None
        self._frames: tuple[str, str, SensorMount] | None = None  # odom, base, mount
        self._odometry: Trajectory | None = None

    def _summary(self) -> None:
        with self._reader() as reader:
            self._topics = {
                name: (t.msgtype or "?", t.msgcount) for name, t in sorted(reader.topics.items())
            }
            empty = reader.message_count == 0
            self._span = (None, None) if empty else (reader.start_time, reader.end_time)
            if any(c.msgdef.format == MessageDefinitionFormat.NONE for c in reader.connections):
                self.note("the bag carries no message definitions: read with ROS 2 Humble's")

    # --- opening and streaming -----------------------------------------------------------------
    @contextmanager
    def _reader(self) -> Iterator[AnyReader]:
        """The shared reader (unless a pass is using it or the log was closed), else a fresh one."""
        shared = self._shared
        if shared is not None and not self._busy:
            self._busy = True
            try:
                yield shared
            finally:
                self._busy = False
            return
        reader = self._open()
        try:
            yield reader
        finally:
            reader.close()

    def _open(self) -> AnyReader:
        store = Stores.ROS1_NOETIC if self.format == "rosbag1" else Stores.ROS2_HUMBLE
        try:
            reader = AnyReader([self.path], default_typestore=get_typestore(store))
            reader.open()
        except Exception as err:  # rosbags raises many types for damaged files
            raise LogFormatError(f"{self.path}: cannot open the bag: {err}{_hint(err)}") from err
        return reader

    def __enter__(self) -> RosbagLog:
        """(Re)open the shared reader that passes use; ``close`` or garbage collection closes it."""
        if self._shared is None:
            self._shared = self._open()
            self._finalizer = weakref.finalize(self, self._shared.close)
        return self

    def close(self) -> None:
        """Close the bag (a scan stream still running on it then fails cleanly); later passes
        reopen it for themselves."""
        if self._shared is not None:
            self._finalizer.detach()
            shared, self._shared = self._shared, None
            shared.close()

    def _messages(
        self, topics: Collection[str], what: str
    ) -> Generator[tuple[str, int, Any], None, None]:
        """(topic, bag time ns, message) of ``topics``; undecodable messages are counted."""
        bad = 0
        with self._reader() as reader:
            conns = [c for c in reader.connections if c.topic in topics]
            if not conns:
                return
            try:
                for conn, t_ns, raw in reader.messages(connections=conns):
                    try:
                        msg = reader.deserialize(raw, conn.msgtype)
                    except Exception:  # mangled bytes raise serde, struct or numpy errors
                        bad += 1
                        continue
                    yield conn.topic, t_ns, msg
            except LogFormatError:
                raise
            except Exception as err:
                raise LogFormatError(f"{self.path}: damaged data in the bag: {err}") from err
            finally:
                if bad:
                    self.note(f"skipped {bad} {what} messages that could not be deserialised")

    def _first_message(self, topic: str, what: str) -> Any:
        with closing(self._messages({topic}, what)) as stream:
            return next(stream, (None, None, None))[2]

    def _listing(self) -> str:
        return ", ".join(f"{n} ({t})" for n, (t, _) in self._topics.items()) or "none"

    def _of_type(self, *types: str) -> list[str]:
        return [name for name, (t, _) in self._topics.items() if t in types]

    def _check_topic(self, topic: str, types: tuple[str, ...], argument: str) -> None:
        if topic not in self._topics:
            raise LogFormatError(
                f"{self.path}: {argument}={topic!r} is not in the bag; topics: {self._listing()}"
            )
        if (msgtype := self._topics[topic][0]) not in types:
            raise LogFormatError(
                f"{self.path}: {argument}={topic!r} has type {msgtype}, expected "
                + " or ".join(types)
            )

    def _choose_scan(self, requested: str | None) -> str:
        if requested is not None:
            self._check_topic(requested, (SCAN,), "scan_topic")
            return requested
        candidates = self._of_type(SCAN)
        if not candidates:
            raise LogFormatError(
                f"{self.path}: no sensor_msgs/LaserScan topic; topics: {self._listing()}"
            )
        if len(candidates) == 1:
            return candidates[0]
        chosen = "/scan"
        if chosen not in candidates:
            first = {c: self._first_message(c, "scan") for c in candidates}
            beams = {c: 0 if m is None else len(m.ranges) for c, m in first.items()}
            chosen = max(candidates, key=lambda c: (beams[c], self._topics[c][1]))
        self.note(
            f"{len(candidates)} LaserScan topics ({', '.join(candidates)}): reading {chosen}; "
            "choose another with scan_topic"
        )
        return chosen

    def _choose_pose_topic(self, requested: str | None, arg: str, reference: bool) -> str | None:
        if requested is not None:
            if not reference and requested.lstrip("/") == TF_SOURCE:
                return None
            self._check_topic(requested, POSE_TYPES, arg)
            return requested
        if reference:
            found = [t for t in self._of_type(*POSE_TYPES) if TRUTH.search(t)]
        else:
            found = [t for t in self._of_type(ODOM) if not TRUTH.search(t)]
        if len(found) > 1:
            self.note(f"several candidates for {arg} ({', '.join(found)}): using {found[0]}")
        return found[0] if found else None

    # --- scans ------------------------------------------------------------------------------------
    def scans(self) -> Generator[LaserScan, None, None]:
        cache: dict[GeometryKey, ScanGeometry] = {}
        last, skipped = -math.inf, Counter[str]()
        try:
            for _, t_ns, msg in self._messages({self.scan_topic}, "scan"):
                stamp = stamp_seconds(msg.header.stamp)
                if stamp == 0.0:
                    skipped["had a zero header stamp: their bag time is used"] += 1
                    stamp = t_ns * 1e-9
                try:
                    scan, note = laser_scan(msg, stamp, cache)
                except ParameterError as err:
                    skipped[f"were skipped: impossible beam layout ({err})"] += 1
                    continue
                if note:
                    self.note(note)
                if stamp < last:
                    skipped["were skipped: their stamp went backwards"] += 1
                    continue
                last = stamp
                yield scan
        finally:
            for why, n in skipped.items():
                self.note(f"{n} scans {why}")

    def _first_scan(self) -> LaserScan | None:
        if self._first is None:
            with closing(self.scans()) as stream:
                self._first = next(stream, None)
        return self._first

    # --- tf and mount -----------------------------------------------------------------------------
    def _tf(self) -> TfTree:
        if self._tree is None:
            tree = TfTree()
            for topic, _, msg in self._messages(self._of_type(*TF_TYPES), "tf"):
                for tr in msg.transforms:
                    tree.add(tr, static=topic.endswith("tf_static"))
            for child, kept, other in tree.conflicts:
                self.note(f"frame {child} has two tf parents ({kept}, {other}): using {kept}")
            self._tree = tree
        return self._tree

    def _resolve(self) -> tuple[str, str, SensorMount]:
        """(odometry frame, base frame, mount of the laser on the base)."""
        if self._frames is None:
            tree = self._tf()
            first = self._first_scan()
            chain = tree.chain(first.frame_id if first is not None else "laser")
            base = self._base_frame(chain)
            t_base_laser, moving = tree.transform(chain, base)
            for parent, child, edge in moving:
                self.note(
                    f"tf {parent} → {child} on the laser's mount moves (up to "
                    f"{edge.moved * 1e3:.1f} mm, {math.degrees(edge.turned):.2f}°): the mount "
                    "uses its first value"
                )
            mount, tilt = mount_from_matrix(t_base_laser)
            if tilt > math.radians(1.0):
                self.note(f"the laser is tilted {math.degrees(tilt):.1f}° from the base plane")
            self._frames = (tree.parent.get(base, "odom"), base, mount)
        return self._frames

    def _base_frame(self, chain: list[str]) -> str:
        if self._odom_topic is not None:
            msg = self._first_message(self._odom_topic, "odometry")
            child = frame_name(getattr(msg, "child_frame_id", ""))
            if child in chain:
                return child
        if "odom" in chain[1:]:
            return chain[chain.index("odom") - 1]
        for name in ("base_footprint", "base_link"):
            if name in chain:
                return name
        if len(chain) == 1:
            self.note(f"no tf transform leads to the laser frame {chain[0]}: mount is identity")
        return chain[-1]

    @property
    def mount(self) -> SensorMount:
        return self._resolve()[2]

    # --- trajectories -----------------------------------------------------------------------------
    def _samples(self, topic: str | None, edge: tuple[str, str]) -> Iterator[tuple[Any, ...]]:
        """(stamp, pose, frame, child) of a pose topic's messages, or of one tf edge."""
        if topic is not None:
            for _, _, msg in self._messages({topic}, topic):
                child = frame_name(getattr(msg, "child_frame_id", ""))
                frame = frame_name(msg.header.frame_id)
                yield stamp_seconds(msg.header.stamp), message_pose(msg), frame, child
            return
        for _, _, msg in self._messages(self._of_type(*TF_TYPES), "tf"):
            for tr in msg.transforms:
                if (frame_name(tr.header.frame_id), frame_name(tr.child_frame_id)) == edge:
                    pose = planar_pose(tr.transform.translation, tr.transform.rotation)
                    yield stamp_seconds(tr.header.stamp), pose, *edge

    def _trajectory(self, topic: str | None, edge: tuple[str, str], what: str) -> Trajectory:
        samples = list(self._samples(topic, edge))
        t = np.array([s[0] for s in samples], dtype=np.float64)
        p = np.array([s[1] for s in samples], dtype=np.float64).reshape(-1, 3)
        keep = increasing(t) & np.all(np.isfinite(p), axis=1)
        if not keep.all():
            self.note(
                f"dropped {int((~keep).sum())} of {len(t)} {what} samples whose stamp was not "
                "after the previous one (or not finite)"
            )
        frame = next((s[2] for s in samples if s[2]), edge[0])
        child = next((s[3] for s in samples if s[3]), edge[1])
        return Trajectory(t[keep], p[keep], frame, child)

    def odometry(self) -> Trajectory:
        if self._odometry is None:
            odom, base, _ = self._resolve()
            if self._odom_topic is None and (odom, base) not in self._tf().edges:
                raise LogFormatError(
                    f"{self.path}: no odometry: no nav_msgs/Odometry topic and no tf transform "
                    f"above the base frame {base!r}"
                )
            self._odometry = self._trajectory(self._odom_topic, (odom, base), "odometry")
        return self._odometry

    def reference(self) -> Trajectory | None:
        if self._pose_topic is None:
            return None
        return self._trajectory(self._pose_topic, ("map", self._resolve()[1]), "reference")

    # --- summary ----------------------------------------------------------------------------------
    def _odometry_source(self) -> str | None:
        if self._odom_topic is not None:
            return self._odom_topic
        odom, base, _ = self._resolve()
        return f"tf {odom} → {base}" if (odom, base) in self._tf().edges else None

    def _sample_ranges(self) -> None:
        """A note if many of the first scans' ranges lie below range_min (0 from old drivers)."""
        n = below = 0
        with closing(self.scans()) as stream:
            for scan in itertools.islice(stream, SAMPLE_SCANS):
                n += scan.ranges.size
                below += int(np.count_nonzero(scan.ranges < scan.geometry.range_min))
        if below:
            self.note(
                f"{100 * below / n:.1f}% of the first scans' ranges lie below range_min (older "
                "drivers wrote 0 for no return): REP 117 reads them as too close"
            )

    def info(self) -> LogInfo:
        self._sample_ranges()
        first = self._first_scan()
        start, end = self._span
        return LogInfo(
            path=str(self.path),
            format=self.format,
            topics=tuple(TopicInfo(n, t, c) for n, (t, c) in self._topics.items()),
            start=None if start is None else start * 1e-9,
            end=None if end is None else end * 1e-9,
            scan_topic=self.scan_topic,
            scan_count=self._topics[self.scan_topic][1],
            geometry=None if first is None else first.geometry,
            frames=tuple(sorted(self._tf().edges)),
            odometry_source=self._odometry_source(),
            reference_source=self._pose_topic,
            mount=self.mount,
            notes=tuple(self.notes),
        )
