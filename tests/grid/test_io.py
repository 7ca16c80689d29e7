"""map_server codec: round trips, map_server's three modes, real maps, hostile YAML."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from mapyard.errors import MapFormatError, ParameterError
from mapyard.grid import OccupancyGrid, read_map, save_map
from tests.conftest import data_file


def _grid(rng: np.random.Generator, h: int = 7, w: int = 5) -> OccupancyGrid:
    data = rng.choice(np.array([-1, 0, 100], np.int8), size=(h, w))
    return OccupancyGrid(data=data, resolution=0.05, origin=(-1.25, 3.5, 0.0))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), fmt=st.sampled_from(["pgm", "png"]))
def test_trinary_round_trip_is_exact(tmp_path_factory, seed: int, fmt: str) -> None:  # type: ignore[no-untyped-def]
    grid = _grid(np.random.default_rng(seed))
    path = tmp_path_factory.mktemp("m") / "map.yaml"
    save_map(grid, path, image_format=fmt)
    back = read_map(path)
    np.testing.assert_array_equal(back.data, grid.data)
    assert back.resolution == grid.resolution and back.origin == grid.origin


def test_image_rows_run_from_highest_y(tmp_path) -> None:  # type: ignore[no-untyped-def]
    data = np.full((3, 2), 0, np.int8)
    data[0, 0] = 100  # lowest y, lowest x
    OccupancyGrid(data=data, resolution=1.0).save(tmp_path / "m.yaml")
    pixels = np.asarray(Image.open(tmp_path / "m.pgm"))
    assert pixels[2, 0] == 0 and pixels[0, 0] == 254  # bottom-left of the image is occupied
    text = (tmp_path / "m.yaml").read_text()
    assert "free_thresh: 0.196" in text and "mode: trinary" in text and "negate: 0" in text


def test_unknown_pixel_205_reloads_as_unknown(tmp_path) -> None:  # type: ignore[no-untyped-def]
    grid = OccupancyGrid(data=np.array([[-1, 0, 100]], np.int8), resolution=0.1)
    grid.save(tmp_path / "m.yaml")
    assert list(np.asarray(Image.open(tmp_path / "m.pgm"))[0]) == [205, 254, 0]
    assert list(read_map(tmp_path / "m.yaml").data[0]) == [-1, 0, 100]


def _write(tmp_path, pixels, **yaml):  # type: ignore[no-untyped-def]
    Image.fromarray(np.asarray(pixels, np.uint8)).save(tmp_path / "i.png")
    lines = {"image": "i.png", "resolution": 0.1, "origin": [0, 0, 0], **yaml}
    (tmp_path / "m.yaml").write_text("\n".join(f"{k}: {v}" for k, v in lines.items()))
    return tmp_path / "m.yaml"


def test_map_server_modes_and_negate(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # occ = (255 - p) / 255: 0 -> 1.0, 100 -> 0.608, 200 -> 0.216, 254 -> 0.004
    row = [[0, 100, 200, 254]]
    trinary = read_map(_write(tmp_path, row, occupied_thresh=0.65, free_thresh=0.196))
    assert list(trinary.data[0]) == [100, -1, -1, 0]
    scale = read_map(_write(tmp_path, row, mode="scale", occupied_thresh=0.65, free_thresh=0.196))

    def ratio(p: int) -> float:
        return ((255 - p) / 255 - 0.196) / (0.65 - 0.196)

    assert list(scale.data[0]) == [100, int(1 + 98 * ratio(100)), int(1 + 98 * ratio(200)), 0]
    # negate: 0 -> 255 (free), 100 -> 155 (occ 0.39: unknown), 200 -> 55 (occ 0.78: occupied)
    negated = read_map(_write(tmp_path, row, negate=1))
    assert list(negated.data[0]) == [0, -1, 100, 100]
    raw = read_map(_write(tmp_path, [[0, 42, 100, 254]], mode="raw"))
    assert list(raw.data[0]) == [0, 42, 100, -1]


def test_scale_map_keeps_unknown_through_alpha(tmp_path) -> None:  # type: ignore[no-untyped-def]
    grid = OccupancyGrid(data=np.array([[-1, 0, 40, 100]], np.int8), resolution=0.1)
    grid.save(tmp_path / "s.yaml", mode="scale")
    back = read_map(tmp_path / "s.yaml")
    assert back.data[0, 0] == -1 and back.data[0, 1] == 0 and back.data[0, 3] == 100
    assert 1 <= back.data[0, 2] <= 99


@pytest.mark.realdata
@pytest.mark.parametrize(
    "name", ["willow-2010-02-18-0.10", "4_26_15", "lgfloor", "lab_slam", "i-108_10mm"]
)
def test_real_maps_survive_a_round_trip(tmp_path, name: str) -> None:  # type: ignore[no-untyped-def]
    grid = read_map(data_file(f"maps/{name}.yaml"))
    assert grid.data.size > 1000
    assert np.count_nonzero(grid.data == 100) > 0 and np.count_nonzero(grid.data == 0) > 0
    save_map(grid, tmp_path / "again.yaml")
    back = read_map(tmp_path / "again.yaml")
    np.testing.assert_array_equal(back.data, grid.data)
    assert back.origin == grid.origin and back.resolution == grid.resolution


@pytest.mark.parametrize(
    ("yaml", "message"),
    [
        ({"image": "/etc/passwd"}, "relative path"),
        ({"image": "../../i.png"}, "relative path"),
        ({"resolution": 0}, "resolution"),
        ({"resolution": ".nan"}, "resolution"),
        ({"origin": [0, 0]}, "origin"),
        ({"mode": "fancy"}, "mode"),
        ({"occupied_thresh": 0.1}, "free_thresh"),
        ({"image": "missing.png"}, "cannot read"),
    ],
)
def test_bad_yaml(tmp_path, yaml, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(MapFormatError, match=message):
        read_map(_write(tmp_path, [[0, 254]], **yaml))


def test_not_yaml_and_not_an_image(tmp_path) -> None:  # type: ignore[no-untyped-def]
    (tmp_path / "m.yaml").write_text("image: [unclosed")
    with pytest.raises(MapFormatError, match="YAML"):
        read_map(tmp_path / "m.yaml")
    (tmp_path / "i.pgm").write_bytes(b"P5\n10 10\n255\n\x00\x00")
    (tmp_path / "m.yaml").write_text("image: i.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(MapFormatError, match="image"):
        read_map(tmp_path / "m.yaml")


def test_grid_validates_its_data() -> None:
    with pytest.raises(ParameterError):
        OccupancyGrid(data=np.array([[101]], np.int8), resolution=0.1)
    with pytest.raises(ParameterError):
        OccupancyGrid(data=np.zeros((2, 2), np.int16), resolution=0.1)  # type: ignore[arg-type]
    with pytest.raises(ParameterError):
        OccupancyGrid(data=np.zeros((2, 2), np.int8), resolution=-1.0)


@settings(max_examples=100, deadline=None)
@given(
    x=st.floats(-50, 50, allow_nan=False),
    y=st.floats(-50, 50, allow_nan=False),
    res=st.sampled_from([0.01, 0.05, 0.08, 0.1, 0.25]),
)
def test_world_to_cell_within_half_a_cell(x: float, y: float, res: float) -> None:
    grid = OccupancyGrid(data=np.zeros((1, 1), np.int8), resolution=res, origin=(-3.3, 1.7, 0.0))
    cell = grid.world_to_cell([[x, y]])
    centre = grid.cell_to_world(cell)[0]
    assert abs(centre[0] - x) <= res / 2 + 1e-9 and abs(centre[1] - y) <= res / 2 + 1e-9
