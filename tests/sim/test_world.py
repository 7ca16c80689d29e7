"""World: agent timelines, presence, generated rooms, base-map painting, ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapyard.sim.config import MapConfig, PersonAgent
from mapyard.sim.scenario import load_scenario, room_grid
from mapyard.sim.shapes import points_in_polygon, polygon_area, polygon_centroid
from mapyard.sim.world import agent_path
from tests.sim.helpers import room_scenario


def person(**kw: object) -> PersonAgent:
    return PersonAgent.model_validate({"id": "p", "kind": "person", **kw})


def test_pingpong_with_pauses_by_hand() -> None:
    """(0,0) <-> (4,0) at 2 m/s, pausing 1 s at (0,0) and 0.5 s at (4,0), from t = 2 s.

    Timeline after the start: pause 0-1 s, walk 1-3 s, pause 3-3.5 s, back 3.5-5.5 s; period 5.5.
    """
    path = agent_path(
        person(path=[[0, 0], [4, 0]], speed=2.0, pauses=[1.0, 0.5], mode="pingpong", start_time=2)
    )
    expect = {
        0.0: (0, 0),
        2.5: (0, 0),
        4.0: (2, 0),
        5.0: (4, 0),
        5.4: (4, 0),
        6.5: (2, 0),
        7.5: (0, 0),
        8.0: (0, 0),  # next cycle, pausing
        9.5: (2, 0),  # 7.5 + 1 + 1
    }
    poses = path.pose_at(list(expect))
    np.testing.assert_allclose(poses[:, :2], list(expect.values()), atol=1e-12)
    assert path.period == pytest.approx(5.5)
    assert poses[2, 2] == pytest.approx(0.0) and poses[5, 2] == pytest.approx(math.pi)
    assert poses[4, 2] == pytest.approx(0.0)  # pausing at the far end keeps the walk's heading


def test_loop_with_segment_speeds() -> None:
    """Triangle (0,0) -> (3,0) -> (3,4) -> back, at 1, 2 and 5 m/s: legs of 3, 2 and 1 s."""
    path = agent_path(person(path=[[0, 0], [3, 0], [3, 4]], speed=[1.0, 2.0, 5.0], mode="loop"))
    assert path.period == pytest.approx(6.0)
    np.testing.assert_allclose(
        path.pose_at([1.5, 3.0, 4.0, 5.5, 7.5])[:, :2],
        [[1.5, 0], [3, 0], [3, 2], [1.5, 2.0], [1.5, 0]],
        atol=1e-12,
    )


def test_once_stays_at_the_end() -> None:
    path = agent_path(person(path=[[1, 1], [1, 3]], speed=0.5, mode="once"))
    np.testing.assert_allclose(path.pose_at([2.0, 4.0, 100.0])[:, :2], [[1, 2], [1, 3], [1, 3]])


def test_scalar_and_vector_poses_agree() -> None:
    path = agent_path(
        person(path=[[0, 0], [5, 1], [2, 4]], speed=[1.2, 0.7], pauses=[2, 0, 3], mode="pingpong")
    )
    times = np.random.default_rng(0).uniform(-5, 60, 300)
    want = path.pose_at(times)
    got = np.array([path.pose_one(float(t)) for t in times])
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_presence_interval() -> None:
    doc = room_scenario(
        objects=[
            {"id": "door", "kind": "box", "center": [5, 3], "size": [0.1, 1], "present_until": 5},
            {"id": "late", "kind": "cylinder", "center": [6, 3], "radius": 0.2, "present_from": 2},
        ],
        agents=[{"id": "p", "kind": "person", "path": [[1, 1]], "present_from": 1}],
    )
    world = load_scenario(doc).world()
    counts = {t: world.shapes_at(t) for t in (0.0, 1.0, 2.0, 4.99, 5.0)}
    assert [len(s.segments) for s in counts.values()] == [4, 4, 4, 4, 0]
    assert [len(s.circles) for s in counts.values()] == [0, 1, 2, 2, 2]


def test_room_grid_by_hand() -> None:
    """8 x 6 m inside, 0.1 m walls at 0.05 m: 164 x 124 cells, 164*124 - 160*120 wall cells; a
    1 m opening in the 2-cell east wall clears 20 rows x 2 columns."""
    cfg = MapConfig(kind="room", size=(8, 6), resolution=0.05, wall_thickness=0.1)
    grid = room_grid(cfg)
    assert (grid.width, grid.height) == (164, 124) and grid.origin == (-0.1, -0.1, 0.0)
    assert grid.counts()["occupied"] == 164 * 124 - 160 * 120
    door = MapConfig.model_validate(
        {**cfg.model_dump(), "openings": [{"lo": [7.9, 2], "hi": [8.2, 3]}]}
    )
    assert room_grid(door).counts()["occupied"] == 164 * 124 - 160 * 120 - 40
    empty = room_grid(MapConfig(kind="empty", size=(2, 1), resolution=0.1))
    assert empty.data.shape == (10, 20) and empty.counts()["occupied"] == 0


def test_static_in_base_map_objects_are_painted() -> None:
    doc = room_scenario(
        objects=[
            {
                "id": "rack",
                "kind": "box",
                "center": [2, 2],
                "size": [1, 1],
                "static_in_base_map": True,
            },
            {"id": "new", "kind": "box", "center": [6, 2], "size": [1, 1]},
        ]
    )
    sc = load_scenario(doc)
    added = sc.base_map.counts()["occupied"] - sc.structure.counts()["occupied"]
    assert added == 20 * 20  # cell centres 1.525 .. 2.475 in x and y
    col, row = sc.base_map.world_to_cell([2.0, 2.0])[0]
    assert sc.base_map.data[row, col] == 100 and sc.structure.data[row, col] == 0


def test_ground_truth_of_the_thesis_objects() -> None:
    doc = room_scenario(
        objects=[
            {"id": "box", "kind": "box", "center": [4, 3], "size": [0.314, 0.222], "yaw": 0.5},
            {"id": "cyl", "kind": "cylinder", "center": [5, 2], "radius": 0.128},
            {"id": "pal", "kind": "pallet", "center": [1, 1], "present_until": 9.5},
            {"id": "tri", "kind": "polygon", "points": [[0, 0], [0, 3], [4, 0]]},  # clockwise
        ]
    )
    truth = {o.id: o for o in load_scenario(doc).ground_truth()}
    assert truth["box"].area == pytest.approx(0.314 * 0.222)
    np.testing.assert_allclose(truth["box"].centroid, [4, 3], atol=1e-12)
    edges = np.diff(np.vstack([truth["box"].polygon, truth["box"].polygon[:1]]), axis=0)
    np.testing.assert_allclose(sorted(np.hypot(*edges.T)), [0.222, 0.222, 0.314, 0.314])
    assert truth["cyl"].area == pytest.approx(math.pi * 0.128**2)
    assert np.hypot(*(truth["cyl"].polygon - [5, 2]).T) == pytest.approx(0.128)
    assert truth["pal"].area == pytest.approx(0.96) and truth["pal"].present_until == 9.5
    assert truth["tri"].area == pytest.approx(6.0)  # stored counter-clockwise
    np.testing.assert_allclose(truth["tri"].centroid, [4 / 3, 1.0])
    assert not any(o.static_in_base_map for o in truth.values())


def test_shape_helpers() -> None:
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    assert polygon_area(square) == 4.0 and polygon_area(square[::-1]) == -4.0
    np.testing.assert_allclose(polygon_centroid(square), [1, 1])
    inside = points_in_polygon([[1, 1], [3, 1], [-0.1, 1], [1.9, 1.9]], square)
    assert inside.tolist() == [True, False, False, True]
