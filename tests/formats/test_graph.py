"""OctoMap scan graphs: files written here with OctoMap's layout, hostile files, the real graph."""

from __future__ import annotations

import gzip
import shutil
import struct
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from mapyard.errors import MapFormatError
from mapyard.formats.graph import decode_scan_graph, quaternion_matrix, read_scan_graph
from mapyard.geometry.transforms import transform_points
from mapyard.octree.insert import finest_voxels, insert_scans
from mapyard.octree.io import read_octree
from tests.conftest import data_file, need


# --- a writer with OctoMap's layout (ScanGraph::writeBinary) -----------------------------------
def _vector(v: np.ndarray) -> bytes:
    return struct.pack("<i3d", 3, *v)


def _pose(t: np.ndarray, q: np.ndarray) -> bytes:
    return _vector(t) + struct.pack("<i4d", 4, *q)


def _graph_bytes(nodes: list[tuple], edges: list[tuple] = ()) -> bytes:
    """``nodes``: (id, points, translation, quaternion wxyz); ``edges``: (a, b, t, q, weight)."""
    out = [struct.pack("<I", len(nodes))]
    for node_id, points, t, q in nodes:
        out.append(struct.pack("<I", len(points)))
        out.extend(_vector(p) for p in points)
        out.append(_pose(t, q) + struct.pack("<I", node_id))
    out.append(struct.pack("<I", len(edges)))
    for a, b, t, q, w in edges:
        out.append(struct.pack("<II", a, b) + _pose(t, q) + struct.pack("<d", w))
    return b"".join(out)


def _random_node(rng: np.random.Generator, node_id: int, n: int = 50) -> tuple:
    q = rng.normal(size=4)
    points = rng.normal(0, 3, (n, 3)).astype(np.float32).astype(np.float64)
    return node_id, points, rng.normal(0, 1, 3), q / np.linalg.norm(q)


def test_round_trip_of_nodes_and_edges(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    nodes = [_random_node(rng, 7), _random_node(rng, 3, 0), _random_node(rng, 9, 5)]
    edges = [
        (7, 3, np.array([1.0, 2, 3]), np.array([1.0, 0, 0, 0]), 0.5),
        (3, 9, *nodes[2][2:], 2.0),
    ]
    path = tmp_path / "g.graph.gz"
    path.write_bytes(gzip.compress(_graph_bytes(nodes, edges)))
    graph = read_scan_graph(path)
    assert [n.id for n in graph.nodes] == [7, 3, 9]
    assert graph.num_points == 55 and len(graph) == 3
    for node, (_, points, t, q) in zip(graph.nodes, nodes, strict=True):
        np.testing.assert_array_equal(node.points, points)
        np.testing.assert_array_equal(node.translation, t)
        np.testing.assert_array_equal(node.rotation, q)
    assert [(e.first, e.second, e.weight) for e in graph.edges] == [(7, 3, 0.5), (3, 9, 2.0)]
    np.testing.assert_array_equal(graph.edges[0].translation, [1.0, 2, 3])


def test_world_points_follow_the_pose() -> None:
    rng = np.random.default_rng(1)
    node_id, points, t, q = _random_node(rng, 0, 200)
    node = decode_scan_graph(_graph_bytes([(node_id, points, t, q)])).nodes[0]
    expected = points @ quaternion_matrix(q).T + t
    np.testing.assert_allclose(node.world_points(), expected, atol=1e-5)
    np.testing.assert_allclose(
        transform_points(node.T_world_sensor(), points), expected, atol=1e-12
    )
    np.testing.assert_array_equal(node.origin, t)
    # a quarter turn about z, by hand: x -> y
    h = np.sqrt(0.5)
    turned = decode_scan_graph(_graph_bytes([(0, np.eye(3), np.zeros(3), np.array([h, 0, 0, h]))]))
    np.testing.assert_allclose(
        turned.nodes[0].world_points(), [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-6
    )


def test_matches_graph2tree_with_rotated_poses(tmp_path: Path) -> None:
    exe = shutil.which("graph2tree")
    if exe is None:
        need("graph2tree is not installed (apt-get install octomap-tools)")
    rng = np.random.default_rng(2)
    path = tmp_path / "rotated.graph"
    path.write_bytes(_graph_bytes([_random_node(rng, i, 400) for i in range(3)]))
    out = tmp_path / "ref.bt"
    cmd = [exe, "-i", str(path), "-o", str(out), "-res", "0.05"]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    ref_keys, ref_values = finest_voxels(read_octree(f"{out}.ot"))
    keys, values = finest_voxels(insert_scans(read_scan_graph(path).scans(), 0.05))
    np.testing.assert_array_equal(keys, ref_keys)
    np.testing.assert_array_equal(values, ref_values)


# --- hostile files ------------------------------------------------------------------------------
def _valid() -> bytes:
    rng = np.random.default_rng(3)
    nodes = [_random_node(rng, 0, 4), _random_node(rng, 1, 3)]
    return _graph_bytes(nodes, [(0, 1, np.zeros(3), np.array([1.0, 0, 0, 0]), 1.0)])


def test_every_truncation_is_a_format_error() -> None:
    data = _valid()
    for cut in range(len(data)):
        with pytest.raises(MapFormatError):
            decode_scan_graph(data[:cut])


def test_a_node_claiming_billions_of_points_fails_fast() -> None:
    data = bytearray(_valid())
    data[4:8] = struct.pack("<I", 0xFFFFFFFF)
    with pytest.raises(MapFormatError, match="4294967295 points") as info:
        decode_scan_graph(bytes(data), path="lying.graph")
    assert info.value.offset == 4 and "lying.graph" in str(info.value)


@pytest.mark.parametrize(
    ("patch", "match"),
    [
        (lambda d: struct.pack("<I", 10**9) + d[4:], "nodes"),
        (lambda d: d[:8] + struct.pack("<i", 2) + d[12:], "size tag"),
        (lambda d: d[:12] + struct.pack("<d", float("nan")) + d[20:], "NaN"),
        (lambda d: d + b"\0", "trailing"),
        (lambda d: d[: -80 - 4] + struct.pack("<I", 5) + d[-80:], "edges"),
        (lambda d: d[:-80] + struct.pack("<II", 0, 42) + d[-72:], "no node has id 42"),
    ],
)
def test_corrupt_files_are_format_errors(patch: Callable[[bytes], bytes], match: str) -> None:
    with pytest.raises(MapFormatError, match=match):
        decode_scan_graph(patch(_valid()))


def test_non_unit_quaternion_is_refused() -> None:
    data = _graph_bytes([(0, np.zeros((1, 3)), np.zeros(3), np.array([2.0, 0, 0, 0]))])
    with pytest.raises(MapFormatError, match="unit quaternion"):
        decode_scan_graph(data)


def test_empty_graph_and_missing_file(tmp_path: Path) -> None:
    graph = decode_scan_graph(struct.pack("<II", 0, 0))
    assert graph.nodes == () and graph.edges == ()
    with pytest.raises(MapFormatError, match="cannot read"):
        read_scan_graph(tmp_path / "absent.graph")


# --- the real graph -----------------------------------------------------------------------------
@pytest.mark.realdata
def test_reads_the_real_spherical_scan() -> None:
    path = data_file("octomap/spherical_scan.graph")
    graph = read_scan_graph(path)
    raw = path.read_bytes()
    assert len(graph.nodes) == struct.unpack_from("<I", raw, 0)[0] == 1
    node = graph.nodes[0]
    assert len(node.points) == struct.unpack_from("<I", raw, 4)[0]
    np.testing.assert_array_equal(node.points[0], struct.unpack_from("<3d", raw, 12))
    assert graph.edges == ()
    world = node.world_points()
    ranges = np.linalg.norm(world - node.origin, axis=1)
    # a spherical scan from one position: every return lies some metres from the sensor
    assert ranges.min() > 1.0 and ranges.max() < 10.0
    np.testing.assert_allclose(
        world, node.points @ quaternion_matrix(node.rotation).T + node.origin, atol=1e-5
    )
