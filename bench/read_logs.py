"""Scan reading speed: mapyard's bag reader side by side with rosbags deserialising raw messages.

Both sides open the bag, read every message of the scan topic and deserialise it; mapyard also
turns each message into a validated :class:`~mapyard.scan.LaserScan` (header stamp, float32 ranges,
shared beam layout, frame without slash, stamp order check). The anchor is rosbags' ``AnyReader``
alone, the library mapyard reads bags with, so the ratio is mapyard's overhead. The two alternate
in one process, ``--rounds`` times each; figures are medians.

Usage: ``.venv/bin/python bench/read_logs.py [--rounds 7] [BAG]`` (default: lgfloor2.bag of
``../shared/data``). Prints scans per second of each side and their ratio.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from rosbags.highlevel import AnyReader

from mapyard.formats.log import open_log

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_BAG = ROOT.parent / "shared" / "data" / "logs" / "bags" / "lgfloor2.bag"


def mapyard_pass(path: Path) -> tuple[int, float]:
    start = time.perf_counter()
    with open_log(path) as log:
        count = sum(1 for _ in log.scans())
    return count, time.perf_counter() - start


def rosbags_pass(path: Path, topic: str) -> tuple[int, float]:
    start = time.perf_counter()
    count = 0
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _, raw in reader.messages(connections=conns):
            reader.deserialize(raw, conn.msgtype)
            count += 1
    return count, time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bag", nargs="?", type=Path, default=DEFAULT_BAG)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    if not args.bag.exists():
        print(f"no bag at {args.bag}", file=sys.stderr)
        return 1
    with open_log(args.bag) as log:
        topic = log.info().scan_topic
    assert topic is not None
    ours: list[float] = []
    theirs: list[float] = []
    counts = set()
    for _ in range(args.rounds):
        n_ours, t_ours = mapyard_pass(args.bag)
        n_theirs, t_theirs = rosbags_pass(args.bag, topic)
        counts.add((n_ours, n_theirs))
        ours.append(n_ours / t_ours)
        theirs.append(n_theirs / t_theirs)
    a, b = statistics.median(ours), statistics.median(theirs)
    print(f"{args.bag.name}: topic {topic}, scans per pass {sorted(counts)}")
    print(f"  mapyard open_log().scans(): {a:10.0f} scans/s (median of {args.rounds})")
    print(f"  rosbags AnyReader + deserialize: {b:10.0f} scans/s")
    print(f"  ratio mapyard / rosbags: {a / b:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
