"""PCD and PLY readers: files made by the tests' own writers, hostile files, the real PCD."""

from __future__ import annotations

import gzip
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from mapyard.errors import MapFormatError, ParameterError
from mapyard.formats.pointcloud import decode_pcd, decode_ply, read_pcd, read_point_cloud
from mapyard.octree.insert import finest_voxels, insert_scans
from tests.conftest import data_file


def _cloud(n: int = 25, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0, 5, (n, 3)).astype(np.float32).astype(np.float64)


# --- writers ------------------------------------------------------------------------------------
def _pcd(points: np.ndarray, mode: str = "binary", header: dict | None = None) -> bytes:
    """x y z (F4), rgb (U4), a 3-value field and intensity (F8) before z, as PCL orders freely."""
    n = len(points)
    fields = {
        "FIELDS": "x y normal intensity z rgb",
        "SIZE": "4 4 4 8 4 4",
        "TYPE": "F F F F F U",
        "COUNT": "1 1 3 1 1 1",
        "WIDTH": str(n),
        "HEIGHT": "1",
        "VIEWPOINT": "0 0 0 1 0 0 0",
        "POINTS": str(n),
        "DATA": mode,
    }
    fields.update(header or {})
    text = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
    text += "".join(f"{k} {v}\n" for k, v in fields.items() if v is not None)
    dtype = np.dtype(
        [("x", "<f4"), ("y", "<f4"), ("n", "<f4", (3,)), ("i", "<f8"), ("z", "<f4"), ("rgb", "<u4")]
    )
    rec = np.zeros(n, dtype)
    rec["x"], rec["y"], rec["z"] = points.T
    rec["n"], rec["i"], rec["rgb"] = 0.5, 7.25, 0xFF8800
    if mode == "ascii":
        rows = [f"{x!r} {y!r} 0.5 0.5 0.5 7.25 {z!r} {0xFF8800}" for x, y, z in points.tolist()]
        return (text + "\n".join(rows) + "\n").encode()
    return text.encode() + rec.tobytes()


def _ply(points: np.ndarray, fmt: str = "binary_little_endian") -> bytes:
    """A camera element before the vertices, vertices with colour and a double x, faces after."""
    n = len(points)
    head = (
        f"ply\nformat {fmt} 1.0\ncomment written by the tests\nelement camera 2\n"
        "property float fov\nproperty uchar id\n"
        f"element vertex {n}\nproperty double x\nproperty float y\nproperty uchar red\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
    )
    if fmt == "ascii":
        rows = ["60.0 1", "45.5 2"]
        rows += [f"{x!r} {y!r} 200 {z!r}" for x, y, z in points.tolist()]
        rows.append("3 0 1 2")
        return (head + "\n".join(rows) + "\n").encode()
    order = "<" if fmt == "binary_little_endian" else ">"
    cam = np.zeros(2, [("fov", order + "f4"), ("id", "u1")])
    vert = np.zeros(n, [("x", order + "f8"), ("y", order + "f4"), ("r", "u1"), ("z", order + "f4")])
    vert["x"], vert["y"], vert["z"] = points.T
    face = bytes([3]) + np.array([0, 1, 2], order + "i4").tobytes()
    return head.encode() + cam.tobytes() + vert.tobytes() + face


# --- round trips --------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["ascii", "binary"])
def test_pcd_round_trip(mode: str) -> None:
    points = _cloud()
    np.testing.assert_array_equal(decode_pcd(_pcd(points, mode)), points)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_round_trip(fmt: str) -> None:
    points = _cloud(seed=1)
    np.testing.assert_array_equal(decode_ply(_ply(points, fmt)), points)


def test_invalid_points_are_dropped_unless_kept(tmp_path: Path) -> None:
    points = _cloud(6)
    points[[1, 4], 2] = np.nan
    points[3, 0] = np.inf
    path = tmp_path / "organised.pcd.gz"
    path.write_bytes(gzip.compress(_pcd(points)))
    np.testing.assert_array_equal(read_point_cloud(path), points[[0, 2, 5]])
    assert read_point_cloud(path, keep_invalid=True).shape == (6, 3)


def test_dispatch_by_suffix(tmp_path: Path) -> None:
    points = _cloud(4)
    (tmp_path / "a.PLY").write_bytes(_ply(points))
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "a.PLY"), points)
    with pytest.raises(ParameterError, match=r"\.pcd or \.ply"):
        read_point_cloud(tmp_path / "a.xyz")


def test_empty_clouds() -> None:
    assert decode_pcd(_pcd(np.zeros((0, 3)))).shape == (0, 3)
    assert decode_ply(_ply(np.zeros((0, 3)), "ascii")).shape == (0, 3)


# --- hostile files ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("header", "match"),
    [
        ({"POINTS": "1000000000", "WIDTH": "1000000000"}, "only"),
        ({"POINTS": "3"}, "WIDTH x HEIGHT"),
        ({"FIELDS": "a b normal intensity z rgb"}, "no 'x' field"),
        ({"SIZE": "4 4 4 8 4"}, "SIZE"),
        ({"TYPE": "F F F X F U"}, "unsupported TYPE"),
        ({"COUNT": "1 1 3 1 1 x"}, "integers"),
        ({"DATA": "binary_compressed"}, "not supported"),
        ({"DATA": "zip"}, "unknown DATA"),
    ],
)
def test_bad_pcd_headers(header: dict, match: str) -> None:
    with pytest.raises(MapFormatError, match=match):
        decode_pcd(_pcd(_cloud(5), header=header), path="bad.pcd")


def test_pcd_header_without_data_line_or_with_unknown_keyword() -> None:
    with pytest.raises(MapFormatError, match="no DATA line"):
        decode_pcd(b"VERSION 0.7\nFIELDS x y z\n")
    with pytest.raises(MapFormatError, match="unknown header keyword 'BOGUS'") as info:
        decode_pcd(b"VERSION 0.7\nBOGUS 1\nDATA ascii\n")
    assert info.value.offset == 12


def test_truncated_pcd_data() -> None:
    for mode in ("ascii", "binary"):
        data = _pcd(_cloud(5), mode)
        with pytest.raises(MapFormatError):
            decode_pcd(data[: len(data) - 20])


def test_non_numeric_ascii_pcd() -> None:
    data = _pcd(_cloud(3), "ascii").replace(b"7.25", b"seven", 1)
    with pytest.raises(MapFormatError, match="non-numeric"):
        decode_pcd(data)


def test_a_huge_ascii_value_is_refused_before_allocating() -> None:
    data = _pcd(_cloud(3), "ascii").replace(b"7.25", b"7" * 10_000_000, 1)
    with pytest.raises(MapFormatError, match="characters long"):
        decode_pcd(data)


def test_not_a_pcd_or_ply() -> None:
    with pytest.raises(MapFormatError):
        decode_pcd(b"\x89PNG\r\n\x1a\n" + bytes(100))
    with pytest.raises(MapFormatError, match="start with 'ply'"):
        decode_ply(b"solid cube\n")


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d.replace(b"end_header", b"end_headr"), "end_header"),
        (lambda d: d.replace(b"property float z", b"property quad z"), "unknown property type"),
        (lambda d: d.replace(b"binary_little_endian", b"binary_middle_endian"), "unknown PLY"),
        (lambda d: d.replace(b"element vertex 5", b"element vertex 500000000"), "only"),
        (lambda d: d.replace(b"element vertex", b"element points"), "no vertex"),
        (lambda d: d.replace(b"property uchar red", b"property list uchar int red"), "list"),
        (lambda d: d.replace(b"comment", b"remark"), "malformed header"),
    ],
)
def test_bad_ply_files(edit: Callable[[bytes], bytes], match: str) -> None:
    with pytest.raises(MapFormatError, match=match):
        decode_ply(edit(_ply(_cloud(5))))


def test_truncated_ascii_ply() -> None:
    data = _ply(_cloud(5), "ascii")
    with pytest.raises(MapFormatError):
        decode_ply(data[: data.rindex(b"3 0 1 2") - 30])


# --- the real cloud -----------------------------------------------------------------------------
@pytest.mark.realdata
def test_reads_the_real_slam_cloud() -> None:
    path = data_file("clouds/ship_interior_corner_slam.pcd")
    points = read_pcd(path)
    lines = path.read_bytes().split(b"\n")
    header = {line.split()[0]: line.split()[1:] for line in lines[:11] if line[:1] != b"#"}
    assert len(points) == int(header[b"POINTS"][0])
    assert header[b"FIELDS"][:3] == [b"x", b"y", b"z"]
    first = [float(v) for v in lines[11].split()[:3]]
    last = [float(v) for v in lines[10 + len(points)].split()[:3]]
    np.testing.assert_array_equal(points[0], first)
    np.testing.assert_array_equal(points[-1], last)
    assert np.all(np.isfinite(points))


@pytest.mark.realdata
def test_the_real_cloud_builds_a_map_with_every_point_occupied() -> None:
    points = read_pcd(data_file("clouds/ship_interior_corner_slam.pcd"))
    origin = np.median(points, axis=0)  # the cloud has no sensor origin: the caller picks one
    keys, values = finest_voxels(insert_scans([(points, origin)], 0.1))
    scaled = np.floor(points.astype(np.float32).astype(np.float64) * (1.0 / 0.1)).astype(np.int64)
    k = scaled + 32768
    packed = (k[:, 0] << 32) | (k[:, 1] << 16) | k[:, 2]
    at = np.searchsorted(keys, packed)
    assert np.all(keys[at] == packed) and np.all(values[at] > 0)
    assert np.sum(values < 0) > len(np.unique(packed))  # the rays cleared more than they hit
