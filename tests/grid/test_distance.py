"""Distance fields, dilation and nav2 inflation: hand-computed grids and brute-force references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapyard.errors import ParameterError
from mapyard.grid import OccupancyGrid
from mapyard.grid.distance import (
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    dilate,
    dilate_mask,
    distance_field,
    inflation_costmap,
    obstacle_mask,
    structuring_element,
)


def _grid(data: list[list[int]] | np.ndarray, resolution: float = 1.0) -> OccupancyGrid:
    return OccupancyGrid(data=np.asarray(data, np.int8), resolution=resolution, origin=(0, 0, 0))


def _random_grid(seed: int, shape: tuple[int, int], resolution: float) -> OccupancyGrid:
    rng = np.random.default_rng(seed)
    values = rng.choice(
        np.array([-1, 0, 30, 65, 100], np.int8), size=shape, p=[0.1, 0.6, 0.1, 0.1, 0.1]
    )
    return _grid(values, resolution)


# --- slow references ----------------------------------------------------------------------------
def brute_distance_cells(obstacles: np.ndarray) -> np.ndarray:
    """Distance in cells from each cell centre to the nearest obstacle centre, by full search."""
    out = np.full(obstacles.shape, np.inf)
    sources = list(zip(*np.nonzero(obstacles), strict=True))
    for r in range(obstacles.shape[0]):
        for c in range(obstacles.shape[1]):
            for sr, sc in sources:
                out[r, c] = min(out[r, c], math.sqrt((r - sr) ** 2 + (c - sc) ** 2))
    return out


def nav2_cost(
    distance_cells: float, res: float, inscribed: float, inflation: float, k: float
) -> int:
    """nav2_costmap_2d InflationLayer::computeCost plus its cell_inflation_radius_ cut-off."""
    if distance_cells > max(0.0, math.ceil(inflation / res)):
        return 0
    if distance_cells == 0:
        return LETHAL_OBSTACLE
    if distance_cells * res <= inscribed:
        return INSCRIBED_INFLATED_OBSTACLE
    return int(
        (INSCRIBED_INFLATED_OBSTACLE - 1) * math.exp(-1.0 * k * (distance_cells * res - inscribed))
    )


# --- distance field -----------------------------------------------------------------------------
def test_distance_field_hand_computed() -> None:
    grid = _grid([[0, 0, 0, 0], [0, 100, 0, 0], [0, 0, 0, -1]], resolution=0.5)
    expected = 0.5 * np.array(
        [
            [math.sqrt(2), 1, math.sqrt(2), math.sqrt(5)],
            [1, 0, 1, 2],
            [math.sqrt(2), 1, math.sqrt(2), math.sqrt(5)],
        ]
    )
    np.testing.assert_allclose(distance_field(grid), expected, rtol=1e-12)
    as_obstacle = distance_field(grid, unknown="occupied")
    assert as_obstacle[2, 3] == 0.0 and as_obstacle[1, 3] == 0.5 and as_obstacle[0, 3] == 1.0
    masked = distance_field(grid, unknown="nan")
    assert np.isnan(masked[2, 3]) and np.count_nonzero(np.isnan(masked)) == 1
    np.testing.assert_allclose(np.nan_to_num(masked), np.where(np.isnan(masked), 0, expected))


def test_distance_field_without_obstacles_is_infinite() -> None:
    assert np.all(np.isinf(distance_field(_grid([[0, -1], [0, 0]]))))


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    h=st.integers(1, 9),
    w=st.integers(1, 9),
    res=st.sampled_from([0.05, 0.1, 1.0]),
    unknown=st.sampled_from(["free", "occupied"]),
)
def test_distance_field_matches_brute_force(
    seed: int, h: int, w: int, res: float, unknown: str
) -> None:
    grid = _random_grid(seed, (h, w), res)
    obstacles = (grid.data >= 65) | ((grid.data < 0) if unknown == "occupied" else False)
    np.testing.assert_allclose(
        distance_field(grid, unknown=unknown),  # type: ignore[arg-type]
        brute_distance_cells(obstacles) * res,
        rtol=1e-12,
    )


def test_occupied_threshold() -> None:
    grid = _grid([[50, 0, 0]])
    assert distance_field(grid)[0, 2] == math.inf
    assert distance_field(grid, occupied_threshold=50)[0, 2] == 2.0
    with pytest.raises(ParameterError, match="occupied_threshold"):
        obstacle_mask(grid, occupied_threshold=101)
    with pytest.raises(ParameterError, match="unknown"):
        distance_field(grid, unknown="maybe")  # type: ignore[arg-type]


# --- dilation -----------------------------------------------------------------------------------
def test_structuring_elements_hand_computed() -> None:
    np.testing.assert_array_equal(structuring_element(1, "disk"), [[0, 1, 0], [1, 1, 1], [0, 1, 0]])
    np.testing.assert_array_equal(structuring_element(1, "square"), np.ones((3, 3)))
    disk2 = structuring_element(2, "disk")
    # offsets with dx² + dy² <= 4: the centre, 4 at distance 1, 4 at √2, 4 at 2
    assert disk2.sum() == 13 and disk2[0, 2] and not disk2[0, 0] and not disk2[1, 0]
    with pytest.raises(ParameterError):
        structuring_element(-1)
    with pytest.raises(ParameterError):
        structuring_element(1, "hexagon")  # type: ignore[arg-type]


def brute_dilate(mask: np.ndarray, element: np.ndarray) -> np.ndarray:
    k = element.shape[0] // 2
    out = np.zeros_like(mask)
    for r, c in zip(*np.nonzero(mask), strict=True):
        for dr in range(-k, k + 1):
            for dc in range(-k, k + 1):
                rr, cc = r + dr, c + dc
                if element[dr + k, dc + k] and 0 <= rr < mask.shape[0] and 0 <= cc < mask.shape[1]:
                    out[rr, cc] = True
    return out


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    h=st.integers(1, 12),
    w=st.integers(1, 12),
    k=st.integers(0, 5),
    shape=st.sampled_from(["square", "disk"]),
)
def test_dilate_mask_matches_brute_force(seed: int, h: int, w: int, k: int, shape: str) -> None:
    mask = np.random.default_rng(seed).random((h, w)) < 0.08
    expected = brute_dilate(mask, structuring_element(k, shape))  # type: ignore[arg-type]
    np.testing.assert_array_equal(dilate_mask(mask, k, shape), expected)  # type: ignore[arg-type]


def test_dilate_grid_keeps_other_cells() -> None:
    grid = _grid([[0, 0, 0, 0, -1], [0, 100, 0, 0, 0], [0, 0, 0, 30, 0]])
    out = dilate(grid, 1, shape="disk")
    np.testing.assert_array_equal(
        out.data, [[0, 100, 0, 0, -1], [100, 100, 100, 0, 0], [0, 100, 0, 30, 0]]
    )
    square = dilate(grid, 1, shape="square")
    assert square.data[0, 0] == 100 and square.data[2, 3] == 30 and square.data[0, 4] == -1
    conservative = dilate(grid, 1, shape="square", unknown="occupied")
    assert conservative.data[1, 3] == 100 and conservative.data[0, 3] == 100
    assert out.resolution == grid.resolution and out.origin == grid.origin


# --- inflation ----------------------------------------------------------------------------------
def test_inflation_hand_computed() -> None:
    # one obstacle at column 0; res 0.1 m; inscribed 0.1 m; inflation 0.35 m -> ceil(3.5) = 4 cells
    grid = _grid([[100, 0, 0, 0, 0, 0, 0]], resolution=0.1)
    cost = inflation_costmap(
        grid, inscribed_radius=0.1, inflation_radius=0.35, cost_scaling_factor=10.0
    )
    e1, e2, e3 = (int(252 * math.exp(-10.0 * (d * 0.1 - 0.1))) for d in (2, 3, 4))
    assert (e1, e2, e3) == (92, 34, 12)  # 252 e^-1, 252 e^-2, 252 e^-3, truncated
    np.testing.assert_array_equal(cost, [[254, 253, 92, 34, 12, 0, 0]])


def test_inflation_unknown_cells() -> None:
    grid = _grid([[100, -1, -1, -1, 0]], resolution=0.1)
    kwargs = {"inscribed_radius": 0.1, "inflation_radius": 0.5, "cost_scaling_factor": 10.0}
    # the inscribed cost overwrites NO_INFORMATION, lower costs do not (nav2's rule)
    np.testing.assert_array_equal(inflation_costmap(grid, **kwargs), [[254, 253, 255, 255, 12]])
    with_unknown = inflation_costmap(grid, inflate_unknown=True, **kwargs)
    np.testing.assert_array_equal(with_unknown, [[254, 253, 92, 34, 12]])
    as_free = inflation_costmap(grid, unknown_cost=None, **kwargs)
    np.testing.assert_array_equal(as_free, with_unknown)
    lonely = inflation_costmap(_grid([[-1, 0]]), inscribed_radius=0.5)
    np.testing.assert_array_equal(lonely, [[NO_INFORMATION, 0]])


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    h=st.integers(1, 10),
    w=st.integers(1, 10),
    res=st.sampled_from([0.05, 0.1]),
    inscribed=st.floats(0.0, 0.4),
    extra=st.floats(0.0, 0.5),
    k=st.floats(0.0, 20.0),
    inflate_unknown=st.booleans(),
)
def test_inflation_matches_brute_force(
    seed: int,
    h: int,
    w: int,
    res: float,
    inscribed: float,
    extra: float,
    k: float,
    inflate_unknown: bool,
) -> None:
    grid = _random_grid(seed, (h, w), res)
    inflation = inscribed + extra
    cost = inflation_costmap(
        grid,
        inscribed_radius=inscribed,
        inflation_radius=inflation,
        cost_scaling_factor=k,
        inflate_unknown=inflate_unknown,
    )
    d = brute_distance_cells(grid.data >= 65)
    for (r, c), dist in np.ndenumerate(d):
        value = nav2_cost(dist, res, inscribed, inflation, k)
        if grid.data[r, c] < 0 and not (value > 0 if inflate_unknown else value >= 253):
            value = max(value, NO_INFORMATION)
        assert cost[r, c] == value, (r, c, dist)


def test_inflation_rejects_bad_parameters() -> None:
    grid = _grid([[0]])
    with pytest.raises(ParameterError, match="inscribed_radius"):
        inflation_costmap(grid, inscribed_radius=-0.1)
    with pytest.raises(ParameterError, match="cost_scaling_factor"):
        inflation_costmap(grid, inscribed_radius=0.1, cost_scaling_factor=math.nan)
    with pytest.raises(ParameterError, match="unknown_cost"):
        inflation_costmap(grid, inscribed_radius=0.1, unknown_cost=300)
