"""Reader of OctoMap scan graphs (``.graph``): point clouds with the poses they were taken at.

The binary layout is that of OctoMap's ``ScanGraph::writeBinary`` (all little-endian)::

    uint32 n_nodes
    n_nodes x node:  uint32 n_points
                     n_points x vector       vector     = int32 3, float64 x, y, z    (28 bytes)
                     pose                    pose       = vector translation,
                                                          int32 4, float64 w, x, y, z (64 bytes)
                     uint32 id
    uint32 n_edges
    n_edges x edge:  uint32 first_id, uint32 second_id, pose constraint, float64 weight (80 bytes)

Points are in the sensor frame; the pose maps them into the world frame. OctoMap reads every
double into a ``float``; :meth:`ScanNode.world_points` repeats its float32 quaternion arithmetic so
that insertion reproduces ``graph2tree`` voxel for voxel.

Every count is checked against the bytes that remain before anything is allocated, so a lying
header costs no memory; errors name the byte offset.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mapyard.errors import MapFormatError, ParameterError
from mapyard.geometry.transforms import make_transform
from mapyard.octree.io import DEFAULT_MAX_BYTES, read_bytes

F64 = NDArray[np.float64]
Quaternion = tuple[Any, Any, Any, Any]  # (w, x, y, z): float32 scalars or arrays

VECTOR = np.dtype([("size", "<i4"), ("xyz", "<f8", (3,))])
POSE = np.dtype([("tsize", "<i4"), ("t", "<f8", (3,)), ("qsize", "<i4"), ("q", "<f8", (4,))])
EDGE = np.dtype([("first", "<u4"), ("second", "<u4"), ("pose", POSE), ("weight", "<f8")])
NODE_OVERHEAD = 4 + POSE.itemsize + 4  # point count, pose, id
QUATERNION_TOLERANCE = 1e-3


@dataclass(frozen=True, slots=True)
class ScanNode:
    """One scan of the graph.

    Attributes:
        id: the node's id (edges refer to it).
        points: (N, 3) float64 end points in the sensor frame, metres.
        translation: (3,) float64 sensor position in the world frame, metres.
        rotation: (4,) float64 unit quaternion ``(w, x, y, z)`` rotating sensor into world axes.
    """

    id: int
    points: F64
    translation: F64
    rotation: F64

    def __post_init__(self) -> None:
        if self.points.ndim != 2 or self.points.shape[1] != 3 or self.points.dtype != np.float64:
            raise ParameterError(f"points must be (N, 3) float64, got {self.points.shape}")
        if self.translation.shape != (3,) or self.rotation.shape != (4,):
            raise ParameterError("translation must be (3,) and rotation (4,)")

    def T_world_sensor(self) -> F64:
        """(4, 4) float64 transform from the sensor frame into the world frame."""
        return make_transform(quaternion_matrix(self.rotation), self.translation)

    @property
    def origin(self) -> F64:
        """(3,) sensor origin in the world frame, metres (``graph2tree`` inserts from here)."""
        return self.translation.copy()

    def world_points(self) -> F64:
        """(N, 3) end points in the world frame, computed as OctoMap's ``Pointcloud::transform``.

        OctoMap rotates with ``q * (0, v) * q⁻¹`` in float32; this does the same operations in
        the same order, so the result equals OctoMap's bit for bit (a float64 rotation would differ
        by float32 rounding and move a few end points across voxel borders).
        """
        r = self.rotation.astype(np.float32)
        q = (r[0], r[1], r[2], r[3])
        v = self.points.astype(np.float32)
        zero = np.zeros(len(v), np.float32)
        rotated = _qmul(_qmul(q, (zero, v[:, 0], v[:, 1], v[:, 2])), (q[0], -q[1], -q[2], -q[3]))
        t = self.translation.astype(np.float32)
        out = np.stack([rotated[1] + t[0], rotated[2] + t[1], rotated[3] + t[2]], axis=1)
        return out.astype(np.float64)


@dataclass(frozen=True, slots=True)
class ScanEdge:
    """A constraint between two nodes: the pose of ``second`` in the frame of ``first``.

    Attributes:
        first: id of the first node.
        second: id of the second node.
        translation: (3,) float64, metres.
        rotation: (4,) float64 quaternion ``(w, x, y, z)``.
        weight: the edge's weight.
    """

    first: int
    second: int
    translation: F64
    rotation: F64
    weight: float


@dataclass(frozen=True, slots=True)
class ScanGraph:
    """Scans with poses, as OctoMap's ``ScanGraph``.

    Attributes:
        nodes: the scans in file order.
        edges: the constraints in file order.
    """

    nodes: tuple[ScanNode, ...]
    edges: tuple[ScanEdge, ...]

    @property
    def num_points(self) -> int:
        return sum(len(n.points) for n in self.nodes)

    def __len__(self) -> int:
        return len(self.nodes)

    def scans(self) -> Iterator[tuple[F64, F64]]:
        """``(points, origin)`` per node in the world frame, ready for ``insert_scans``."""
        for node in self.nodes:
            yield node.world_points(), node.origin


def quaternion_matrix(q: F64) -> F64:
    """(3, 3) rotation matrix of a quaternion ``(w, x, y, z)`` (normalised first)."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _qmul(a: Quaternion, b: Quaternion) -> Quaternion:
    """OctoMap's ``Quaternion::operator*`` term by term (operands float32 scalars or arrays)."""
    au, ax, ay, az = a
    bu, bx, by, bz = b
    return (
        au * bu - ax * bx - ay * by - az * bz,
        ay * bz - by * az + au * bx + bu * ax,
        az * bx - bz * ax + au * by + bu * ay,
        ax * by - bx * ay + au * bz + bu * az,
    )


def read_scan_graph(
    path: str | os.PathLike[str], *, max_bytes: int = DEFAULT_MAX_BYTES
) -> ScanGraph:
    """Read an OctoMap ``.graph`` file (gzip too).

    Raises:
        MapFormatError: naming the file and the byte offset of a truncated, inconsistent or
            non-finite record.
    """
    return decode_scan_graph(read_bytes(path, max_bytes), path=str(path))


def decode_scan_graph(data: bytes, *, path: str = "<bytes>") -> ScanGraph:
    """Decode the bytes of a ``.graph`` file. See :func:`read_scan_graph`."""
    n_nodes, pos = _read_u32(data, 0, "node count", path)
    if n_nodes * NODE_OVERHEAD > len(data) - pos:
        raise MapFormatError(
            f"file claims {n_nodes} nodes but its {len(data)} bytes hold at most "
            f"{(len(data) - pos) // NODE_OVERHEAD}",
            path=path,
            offset=0,
        )
    nodes = []
    for i in range(n_nodes):
        node, pos = _read_node(data, pos, i, path)
        nodes.append(node)
    edges, pos = _read_edges(data, pos, {n.id for n in nodes}, path)
    if pos != len(data):
        raise MapFormatError(
            f"{len(data) - pos} trailing bytes after the edges", path=path, offset=pos
        )
    return ScanGraph(nodes=tuple(nodes), edges=edges)


def _read_u32(data: bytes, pos: int, what: str, path: str) -> tuple[int, int]:
    if pos + 4 > len(data):
        raise MapFormatError(f"file ends before the {what}", path=path, offset=pos)
    return int.from_bytes(data[pos : pos + 4], "little"), pos + 4


def _read_node(data: bytes, pos: int, index: int, path: str) -> tuple[ScanNode, int]:
    start = pos
    n_points, pos = _read_u32(data, pos, f"point count of node {index}", path)
    room = (len(data) - pos - POSE.itemsize - 4) // VECTOR.itemsize
    if n_points > room:
        raise MapFormatError(
            f"node {index} claims {n_points} points but the file has room for at most "
            f"{max(room, 0)}",
            path=path,
            offset=start,
        )
    records = np.frombuffer(data, VECTOR, n_points, pos)
    _check_records(records["size"], 3, records["xyz"], pos, VECTOR.itemsize, "point", path)
    pos += n_points * VECTOR.itemsize
    pose = np.frombuffer(data, POSE, 1, pos)[0]
    translation, rotation = _check_pose(pose, pos, path)
    if abs(np.linalg.norm(rotation) - 1.0) > QUATERNION_TOLERANCE:
        raise MapFormatError(
            f"node {index} has rotation quaternion {rotation.tolist()} of norm "
            f"{np.linalg.norm(rotation):.6g}, not a unit quaternion",
            path=path,
            offset=pos,
        )
    pos += POSE.itemsize
    node_id, pos = _read_u32(data, pos, f"id of node {index}", path)
    points = records["xyz"].astype(np.float64)
    return ScanNode(node_id, points, translation, rotation), pos


def _check_pose(pose: np.void, pos: int, path: str) -> tuple[F64, F64]:
    """Translation and quaternion of one pose record, checked for size tags and finiteness."""
    if pose["tsize"] != 3 or pose["qsize"] != 4:
        raise MapFormatError(
            f"pose record has size tags {int(pose['tsize'])}, {int(pose['qsize'])} (expected 3, 4)",
            path=path,
            offset=pos,
        )
    translation = np.array(pose["t"], dtype=np.float64)
    rotation = np.array(pose["q"], dtype=np.float64)
    if not (np.all(np.isfinite(translation)) and np.all(np.isfinite(rotation))):
        raise MapFormatError("pose holds a NaN or infinite value", path=path, offset=pos)
    return translation, rotation


def _check_records(
    sizes: NDArray[np.int32],
    expected: int,
    values: F64,
    pos: int,
    record: int,
    what: str,
    path: str,
) -> None:
    bad = np.flatnonzero(sizes != expected)
    if len(bad):
        raise MapFormatError(
            f"{what} record has size tag {int(sizes[bad[0]])}, expected {expected}",
            path=path,
            offset=pos + int(bad[0]) * record,
        )
    bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
    if len(bad):
        raise MapFormatError(
            f"{what} holds a NaN or infinite value", path=path, offset=pos + int(bad[0]) * record
        )


def _read_edges(
    data: bytes, pos: int, ids: set[int], path: str
) -> tuple[tuple[ScanEdge, ...], int]:
    n_edges, pos = _read_u32(data, pos, "edge count", path)
    if n_edges * EDGE.itemsize > len(data) - pos:
        raise MapFormatError(
            f"file claims {n_edges} edges but only {len(data) - pos} bytes remain "
            f"({EDGE.itemsize} per edge)",
            path=path,
            offset=pos - 4,
        )
    edges = []
    for i, rec in enumerate(np.frombuffer(data, EDGE, n_edges, pos)):
        at = pos + i * EDGE.itemsize
        translation, rotation = _check_pose(rec["pose"], at + 8, path)
        first, second = int(rec["first"]), int(rec["second"])
        if first not in ids or second not in ids:
            raise MapFormatError(
                f"edge {i} joins nodes {first} and {second}, but no node has id "
                f"{first if first not in ids else second}",
                path=path,
                offset=at,
            )
        edges.append(ScanEdge(first, second, translation, rotation, float(rec["weight"])))
    return tuple(edges), pos + n_edges * EDGE.itemsize
