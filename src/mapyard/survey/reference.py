"""Stage 1, the reference: which scan end points the base map already explains.

The base map's occupied cells are dilated by a margin (the thesis used twice the resolution) with
the exact EDT of ``grid.distance``; an end point inside that margin, in a cell the base map never
saw (unknown, -1), or outside the map is *not a candidate* for change. Cells are the base map's
own: cell ``(col, row)`` spans ``[ox + col res, ox + (col + 1) res) x [oy + row res, ...)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError
from mapyard.grid.distance import dilate_mask, obstacle_mask
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.survey.config import ReferenceConfig


@dataclass(frozen=True, slots=True)
class Reference:
    """The base map's explained cells.

    Attributes:
        excluded: (H, W) bool, True where an end point is not a candidate (dilated obstacles and
            unknown cells); row 0 = lowest y, as the base map.
        resolution: cell edge, metres.
        origin: (x, y) of the lower-left corner of cell (0, 0), map frame, metres.
        margin_cells: the dilation radius used, cells.
    """

    excluded: NDArray[np.bool_]
    resolution: float
    origin: tuple[float, float]
    margin_cells: int

    @classmethod
    def from_map(
        cls, base_map: OccupancyGrid, *, margin: float | None = None, occupied_threshold: int = 65
    ) -> Reference:
        """The reference of ``base_map`` (yaw 0 only).

        Args:
            base_map: the map the survey starts from.
            margin: dilation radius, metres; None: twice the map's resolution. Rounded to whole
                cells (a disk of radius ``round(margin / res)`` cells, EDT between centres).
            occupied_threshold: map value (0..100) from which a cell is occupied.

        Raises:
            ParameterError: a rotated map, an empty map or a negative margin.
        """
        if base_map.origin[2] != 0.0:
            raise ParameterError("the survey needs a base map with yaw 0 (origin[2] == 0)")
        if base_map.data.size == 0:
            raise ParameterError("the base map is empty (0 cells)")
        res = base_map.resolution
        m = 2.0 * res if margin is None else float(margin)
        if not (math.isfinite(m) and m >= 0):
            raise ParameterError(f"margin must be a finite number >= 0 metres, got {margin!r}")
        cells = round(m / res)
        occupied = obstacle_mask(base_map, occupied_threshold=occupied_threshold)
        excluded = dilate_mask(occupied, cells, "disk") | (base_map.data < 0)
        origin = (float(base_map.origin[0]), float(base_map.origin[1]))
        return cls(np.ascontiguousarray(excluded), res, origin, cells)

    @classmethod
    def from_config(cls, config: ReferenceConfig, base_map: OccupancyGrid) -> Reference:
        """The reference of ``base_map`` with the settings of ``config``."""
        return cls.from_map(
            base_map, margin=config.margin, occupied_threshold=config.occupied_threshold
        )

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) cells."""
        return (int(self.excluded.shape[0]), int(self.excluded.shape[1]))

    def cells_of(self, points: ArrayLike) -> NDArray[np.int64]:
        """Flat cell index ``row * W + col`` of (..., 2) map-frame points, -1 outside the map."""
        p = np.asarray(points, dtype=np.float64)
        h, w = self.shape
        col = np.floor((p[..., 0] - self.origin[0]) / self.resolution)
        row = np.floor((p[..., 1] - self.origin[1]) / self.resolution)
        inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
        flat = np.where(inside, row * w + col, -1.0)
        return flat.astype(np.int64)

    def candidates(self, points: ArrayLike) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
        """Which (..., 2) end points are candidates, and their flat cells (-1 outside the map).

        NaN points are no candidates.
        """
        flat = self.cells_of(points)
        ok = flat >= 0
        ok[ok] = ~self.excluded.reshape(-1)[flat[ok]]
        return ok, flat
