"""``open_log``: one entry point for every 2D laser log, its format sniffed from content and suffix.

| format  | recognised by | reader |
|---|---|---|
| ROS1 bag | ``#ROSBAG V2.0`` magic (suffix ``.bag``) | :class:`~mapyard.formats.rosbag.RosbagLog` |
| ROS2 bag | MCAP magic, SQLite magic, or a folder with ``metadata.yaml`` | ``RosbagLog`` |
| CARMEN | (gzipped) text whose first record is a CARMEN record type | :class:`CarmenLog` |
| rover | text lines of 707 numbers (BreezySLAM's ``exp1.dat``) | :class:`RoverLog` |
"""

from __future__ import annotations

import gzip
import re
import zlib
from pathlib import Path

from mapyard.errors import LogFormatError
from mapyard.formats.carmen import LASER_KINDS, POSE_KINDS, CarmenLog
from mapyard.formats.laserlog import LaserLog
from mapyard.formats.rosbag import RosbagLog
from mapyard.formats.rover import HEADER_FIELDS, URG04LX, RoverLog

ROSBAG1 = b"#ROSBAG V2.0\n"
MCAP = b"\x89MCAP0\r\n"
SQLITE = b"SQLite format 3\x00"
GZIP = b"\x1f\x8b"
CARMEN_KINDS = {*LASER_KINDS, *POSE_KINDS, "PARAM", "SYNC"}
NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
SNIFF_BYTES = 1 << 16


def _text_head(path: Path, gz: bool) -> str:
    try:
        if gz:
            with gzip.open(path, "rb") as f:
                raw = f.read(SNIFF_BYTES)
        else:
            with path.open("rb") as f:
                raw = f.read(SNIFF_BYTES)
    except (OSError, EOFError, zlib.error) as err:
        raise LogFormatError(f"{path}: cannot read the gzip stream: {err}") from err
    return raw.decode("latin-1")


def _sniff_text(path: Path, head: str) -> str | None:
    for line in head.splitlines()[:-1] or head.splitlines():
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        if tokens[0] in CARMEN_KINDS:
            return "carmen"
        if len(tokens) == HEADER_FIELDS + URG04LX.num_beams and all(
            NUMBER.fullmatch(t) for t in tokens
        ):
            return "rover"
        return None
    return None


def sniff_format(path: str | Path) -> str:
    """``rosbag1``, ``rosbag2``, ``carmen`` or ``rover``, from the file's first bytes.

    Raises:
        LogFormatError: the file does not exist or is none of these.
    """
    path = Path(path)
    if path.is_dir():
        if (path / "metadata.yaml").exists():
            return "rosbag2"
        raise LogFormatError(f"{path}: a folder, but not a rosbag2 bag (no metadata.yaml)")
    if not path.is_file():
        raise LogFormatError(f"{path}: no such file")
    with path.open("rb") as f:
        magic = f.read(16)
    if magic.startswith(ROSBAG1):
        return "rosbag1"
    if magic.startswith(MCAP) or magic.startswith(SQLITE):
        return "rosbag2"
    kind = _sniff_text(path, _text_head(path, magic.startswith(GZIP)))
    if kind is None:
        raise LogFormatError(
            f"{path}: not a log mapyard reads (ROS1 bag, ROS2 .mcap/.db3 bag, CARMEN log, "
            "rover .dat)"
        )
    return kind


def _check_suffix(path: Path, kind: str) -> None:
    wanted = {"rosbag1": (".bag",), "rosbag2": (".mcap", ".db3")}.get(kind)
    if wanted and not path.is_dir() and path.suffix not in wanted:
        raise LogFormatError(
            f"{path}: the content is a {kind} bag but the name ends in {path.suffix!r}; rosbags "
            f"tells bags apart by suffix: rename it to end in {' or '.join(wanted)}"
        )
    if kind == "rosbag2" and not path.is_dir():
        with path.open("rb") as f:
            is_mcap = f.read(8) == MCAP
        if is_mcap != (path.suffix == ".mcap"):
            raise LogFormatError(f"{path}: content and suffix disagree (MCAP vs SQLite)")


def open_log(
    path: str | Path,
    *,
    scan_topic: str | None = None,
    odom_topic: str | None = None,
    pose_topic: str | None = None,
) -> LaserLog:
    """Open a 2D laser log of any supported format (see the module table).

    Args:
        path: the log file (or rosbag2 folder).
        scan_topic: bags: the LaserScan topic; CARMEN: the laser record type (``FLASER``...).
        odom_topic: bags: an Odometry/pose topic or ``"tf"``; CARMEN: ``ODOM`` or a laser type.
        pose_topic: bags: the reference pose topic; CARMEN: ``TRUEPOS`` or a laser type.

    Returns:
        A reader: ``info()``, ``scans()``, ``read_all()``, ``odometry()``, ``reference()``,
        ``mount``, ``notes``. Use it as a context manager to keep a bag open between passes.

    Raises:
        LogFormatError: unknown format, unreadable file, or a topic that is not there.
    """
    path = Path(path)
    kind = sniff_format(path)
    if kind in ("rosbag1", "rosbag2"):
        _check_suffix(path, kind)
        return RosbagLog(path, scan_topic=scan_topic, odom_topic=odom_topic, pose_topic=pose_topic)
    if kind == "carmen":
        return CarmenLog(
            path, scan_record=scan_topic, odom_record=odom_topic, pose_record=pose_topic
        )
    if scan_topic or odom_topic or pose_topic:
        raise LogFormatError(f"{path}: a rover log has one laser and wheel ticks, no topics")
    return RoverLog(path)
