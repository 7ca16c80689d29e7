"""Laser scans, trajectories and sensor mounting (``types``)."""

from mapyard.scan.types import (
    INVALID,
    MAX_RANGE,
    RETURN,
    TOO_CLOSE,
    LaserScan,
    ScanBatch,
    ScanGeometry,
    SensorMount,
    Trajectory,
    range_status,
)

__all__ = [
    "INVALID",
    "MAX_RANGE",
    "RETURN",
    "TOO_CLOSE",
    "LaserScan",
    "ScanBatch",
    "ScanGeometry",
    "SensorMount",
    "Trajectory",
    "range_status",
]
