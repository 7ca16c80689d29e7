"""Small scenarios for the simulator tests, built as mappings."""

from __future__ import annotations

from typing import Any


def room_scenario(**overrides: Any) -> dict[str, Any]:
    """An 8 x 6 m walled room (0.05 m cells, 0.1 m walls), robot at rest at (2, 3) facing +x."""
    doc: dict[str, Any] = {
        "name": "test-room",
        "seed": 5,
        "duration": 2.0,
        "map": {"kind": "room", "size": [8.0, 6.0], "resolution": 0.05, "wall_thickness": 0.1},
        "robot": {"start": [2.0, 3.0, 0.0]},
        "lidar": {"model": "lms100"},
    }
    doc.update(overrides)
    return doc
