"""Distance fields, dilation and nav2-style inflation of an :class:`OccupancyGrid`, vectorised.

All three start from the grid's obstacle cells (value >= ``occupied_threshold``, map_server's
``occupied_thresh`` 0.65 by default) and measure Euclidean distances between cell centres with
``scipy.ndimage.distance_transform_edt`` (exact EDT, Maurer et al., IEEE PAMI 25(2), 2003).
Unknown cells (-1) are handled as the caller says: as free space, as obstacles, or (for the
distance field) masked out of the result.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from mapyard.errors import ParameterError
from mapyard.grid.occupancy import OCCUPIED, OccupancyGrid

LETHAL_OBSTACLE = 254  # nav2_costmap_2d cost values
INSCRIBED_INFLATED_OBSTACLE = 253
NO_INFORMATION = 255
FREE_SPACE = 0
DEFAULT_OCCUPIED_THRESHOLD = 65

Unknown = Literal["free", "occupied", "nan"]
Shape = Literal["square", "disk"]


def obstacle_mask(
    grid: OccupancyGrid,
    *,
    unknown: Literal["free", "occupied"] = "free",
    occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
) -> NDArray[np.bool_]:
    """(H, W) bool: cells at or above ``occupied_threshold`` (0..100), and unknown ones if asked."""
    if not (isinstance(occupied_threshold, int) and 0 <= occupied_threshold <= 100):
        raise ParameterError(
            f"occupied_threshold must be an integer in 0..100, got {occupied_threshold!r}"
        )
    if unknown not in ("free", "occupied"):
        raise ParameterError(f"unknown must be 'free' or 'occupied', got {unknown!r}")
    mask = grid.data >= occupied_threshold
    if unknown == "occupied":
        mask |= grid.data < 0
    return np.asarray(mask)


def _distance_cells(obstacles: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Distance in cells from every cell centre to the nearest obstacle centre; inf without any."""
    if not obstacles.any():
        return np.full(obstacles.shape, np.inf)
    return np.asarray(ndimage.distance_transform_edt(~obstacles), dtype=np.float64)


def distance_field(
    grid: OccupancyGrid,
    *,
    unknown: Unknown = "free",
    occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
) -> NDArray[np.float64]:
    """Metres from each cell centre to the centre of the nearest obstacle cell.

    Args:
        grid: the map.
        unknown: ``"free"``: unknown cells are no obstacles; ``"occupied"``: they are;
            ``"nan"``: no obstacles, and their own distance is NaN.
        occupied_threshold: value (0..100) from which a cell is an obstacle.

    Returns:
        (H, W) float64, 0 on obstacles, ``inf`` everywhere if the grid has no obstacle.
    """
    if unknown not in ("free", "occupied", "nan"):
        raise ParameterError(f"unknown must be 'free', 'occupied' or 'nan', got {unknown!r}")
    mode: Literal["free", "occupied"] = "occupied" if unknown == "occupied" else "free"
    mask = obstacle_mask(grid, unknown=mode, occupied_threshold=occupied_threshold)
    if not mask.any():
        out = np.full(mask.shape, np.inf)
    else:
        sampling = (grid.resolution, grid.resolution)
        out = np.asarray(ndimage.distance_transform_edt(~mask, sampling=sampling), np.float64)
    if unknown == "nan":
        out[grid.data < 0] = np.nan
    return out


def structuring_element(cells: int, shape: Shape = "disk") -> NDArray[np.bool_]:
    """(2k+1, 2k+1) bool: all offsets (square) or those with ``dx² + dy² <= k²`` (disk)."""
    _check_cells(cells)
    if shape == "square":
        return np.ones((2 * cells + 1, 2 * cells + 1), bool)
    if shape == "disk":
        d = np.arange(-cells, cells + 1)
        return np.asarray(d[:, None] ** 2 + d[None, :] ** 2 <= cells * cells)
    raise ParameterError(f"shape must be 'square' or 'disk', got {shape!r}")


def dilate_mask(mask: NDArray[np.bool_], cells: int, shape: Shape = "disk") -> NDArray[np.bool_]:
    """Morphological dilation of a boolean mask by ``cells`` cells (square or disk element).

    The square is a maximum filter (separable, fast for any ``k``); the disk thresholds the exact
    EDT at ``k``, which is the dilation by :func:`structuring_element` (cost independent of ``k``).
    """
    structuring_element(0, shape)  # validates shape
    _check_cells(cells)
    m = np.asarray(mask, dtype=bool)
    if cells == 0 or not m.any():
        return m.copy()
    if shape == "square":
        return np.asarray(ndimage.maximum_filter(m, size=2 * cells + 1, mode="constant"))
    return np.asarray(_distance_cells(m) <= cells)


def dilate(
    grid: OccupancyGrid,
    cells: int,
    *,
    shape: Shape = "disk",
    unknown: Literal["free", "occupied"] = "free",
    occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
) -> OccupancyGrid:
    """The grid with every cell within ``cells`` of an obstacle set to 100 (others unchanged)."""
    mask = obstacle_mask(grid, unknown=unknown, occupied_threshold=occupied_threshold)
    grown = dilate_mask(mask, cells, shape)
    data = grid.data.copy()
    data[grown] = OCCUPIED
    return OccupancyGrid(data=data, resolution=grid.resolution, origin=grid.origin)


def inflation_costmap(
    grid: OccupancyGrid,
    *,
    inscribed_radius: float,
    inflation_radius: float = 0.55,
    cost_scaling_factor: float = 10.0,
    unknown_cost: int | None = NO_INFORMATION,
    inflate_unknown: bool = False,
    occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
) -> NDArray[np.uint8]:
    """nav2's static layer plus inflation layer as one (H, W) uint8 costmap.

    Follows ``nav2_costmap_2d::InflationLayer::computeCost`` with ``d`` the distance in cells from
    a cell centre to the nearest obstacle centre: 254 (lethal) at ``d = 0``; 253 (inscribed) while
    ``d res <= inscribed_radius``; ``int(252 exp(-k (d res - inscribed_radius)))`` beyond; 0 once
    ``d > ceil(inflation_radius / res)`` (nav2's ``cellDistance``). Unknown cells cost
    ``unknown_cost`` unless the inflated cost is at least 253 (or, with ``inflate_unknown``, any
    non-zero cost), nav2's rule for writing onto NO_INFORMATION; ``unknown_cost=None`` treats
    unknown cells as free space.

    Args:
        grid: the map; obstacles are cells >= ``occupied_threshold``.
        inscribed_radius: robot's inscribed radius, metres (>= 0).
        inflation_radius: radius of inflation around obstacles, metres (>= 0).
        cost_scaling_factor: exponential decay rate ``k``, 1/metres (>= 0).
        unknown_cost: cost of unknown cells (0..255), or None.
        inflate_unknown: let any non-zero inflation cost overwrite unknown cells.
        occupied_threshold: value (0..100) from which a cell is an obstacle.
    """
    for name, value in (
        ("inscribed_radius", inscribed_radius),
        ("inflation_radius", inflation_radius),
        ("cost_scaling_factor", cost_scaling_factor),
    ):
        if not (isinstance(value, float | int) and math.isfinite(value) and value >= 0):
            raise ParameterError(f"{name} must be a finite number >= 0, got {value!r}")
    if unknown_cost is not None and not (
        isinstance(unknown_cost, int) and 0 <= unknown_cost <= 255
    ):
        raise ParameterError(
            f"unknown_cost must be an integer in 0..255 or None, got {unknown_cost!r}"
        )
    d = _distance_cells(obstacle_mask(grid, occupied_threshold=occupied_threshold))
    res = grid.resolution
    near = d <= max(0.0, math.ceil(inflation_radius / res))  # nav2's cell_inflation_radius_
    cost = np.zeros(d.shape, np.uint8)
    excess = d[near] * res - inscribed_radius
    decay = (INSCRIBED_INFLATED_OBSTACLE - 1) * np.exp(-cost_scaling_factor * np.maximum(excess, 0))
    values = decay.astype(np.uint8)  # C++'s truncating static_cast<unsigned char>
    values[excess <= 0] = INSCRIBED_INFLATED_OBSTACLE
    values[d[near] == 0] = LETHAL_OBSTACLE
    cost[near] = values
    if unknown_cost is not None:
        floor = 1 if inflate_unknown else INSCRIBED_INFLATED_OBSTACLE
        keep = (grid.data < 0) & (cost < floor)
        cost[keep] = np.maximum(cost[keep], unknown_cost)  # nav2: max(NO_INFORMATION, cost)
    return cost


def _check_cells(cells: int) -> None:
    if not (isinstance(cells, int | np.integer) and cells >= 0):
        raise ParameterError(f"cells must be an integer >= 0, got {cells!r}")
