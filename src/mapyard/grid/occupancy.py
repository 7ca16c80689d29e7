"""``OccupancyGrid``: a 2D map as nav_msgs/OccupancyGrid holds it.

Row 0 is the lowest y, column 0 the lowest x; ``origin`` is the metric pose of the lower-left corner
of cell (0, 0) in the map frame. Values: -1 unknown, 0 free ... 100 occupied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError

UNKNOWN = -1
FREE = 0
OCCUPIED = 100


@dataclass(frozen=True, slots=True)
class OccupancyGrid:
    """A 2D occupancy grid.

    Attributes:
        data: (H, W) int8 in {-1, 0..100}; ``data[row, col]``, row 0 = lowest y.
        resolution: cell edge, metres.
        origin: (x, y, yaw) of the lower-left corner of cell (0, 0), metres and radians.
    """

    data: NDArray[np.int8]
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        d = self.data
        if not isinstance(d, np.ndarray) or d.ndim != 2 or d.dtype != np.int8:
            raise ParameterError("data must be a 2-D int8 array")
        if d.size and (int(d.min()) < -1 or int(d.max()) > 100):
            raise ParameterError("data values must lie in {-1, 0..100}")
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise ParameterError(f"resolution must be finite and > 0, got {self.resolution!r}")
        if len(self.origin) != 3 or not all(math.isfinite(v) for v in self.origin):
            raise ParameterError(
                f"origin must be three finite numbers (x, y, yaw), got {self.origin!r}"
            )

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    def counts(self) -> dict[str, int]:
        """Number of occupied (> 50... precisely >= 65), free (<= 19) and unknown cells."""
        d = self.data
        unknown = int(np.count_nonzero(d < 0))
        occupied = int(np.count_nonzero(d >= 65))
        free = int(np.count_nonzero((d >= 0) & (d <= 19)))
        return {"occupied": occupied, "free": free, "unknown": unknown}

    def world_to_cell(self, xy: ArrayLike) -> NDArray[np.int64]:
        """(N, 2) metric map-frame points to (N, 2) integer (col, row) cells (yaw 0 maps only)."""
        self._require_axis_aligned()
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        o = np.array(self.origin[:2])
        return np.floor((p - o) / self.resolution).astype(np.int64)

    def cell_to_world(self, cells: ArrayLike) -> NDArray[np.float64]:
        """(N, 2) (col, row) cells to the metric centres of those cells."""
        self._require_axis_aligned()
        c = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
        return (c + 0.5) * self.resolution + np.array(self.origin[:2])

    def _require_axis_aligned(self) -> None:
        if self.origin[2] != 0.0:
            raise ParameterError("cell conversions support yaw 0 origins only")

    def save(
        self,
        yaml_path: str | Path,
        *,
        mode: str = "trinary",
        image_format: str = "pgm",
        durable: bool = False,
    ) -> Path:
        """Write map_server YAML with its image beside it. See ``mapyard.grid.io.save_map``."""
        from mapyard.grid.io import save_map

        return save_map(self, yaml_path, mode=mode, image_format=image_format, durable=durable)

    def to_message(self, frame_id: str = "map") -> dict[str, Any]:
        """nav_msgs/OccupancyGrid as a JSON-able dict (data row-major, row 0 = lowest y)."""
        return {
            "header": {"frame_id": frame_id},
            "info": {
                "resolution": self.resolution,
                "width": self.width,
                "height": self.height,
                "origin": {
                    "position": {"x": self.origin[0], "y": self.origin[1], "z": 0.0},
                    "orientation": {
                        "x": 0.0,
                        "y": 0.0,
                        "z": math.sin(self.origin[2] / 2),
                        "w": math.cos(self.origin[2] / 2),
                    },
                },
            },
            "data": self.data.ravel().tolist(),
        }
