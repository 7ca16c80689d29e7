"""Mesh files of collision geometry: finding them and reading their vertices.

Only vertex positions matter here (bounds and footprints), so the readers are small:

- STL, binary (80-byte header, uint32 count, 50 bytes per triangle) and ASCII (``vertex x y z``
  lines);
- Wavefront OBJ (``v x y z`` lines);
- Collada ``.dae``: the ``POSITION`` float arrays of each ``<geometry>``, placed by the ``<node>``
  transforms (``matrix``, ``translate``, ``rotate``, ``scale``) of the visual scene and multiplied
  by ``<asset><unit meter=...>``. ``<up_axis>`` is ignored on purpose, as RViz and MoveIt do (their
  loaders drop Assimp's root transform, ros-visualization/rviz#1045, moveit/geometric_shapes#52), so
  a mesh lands where ROS tools draw it.

A mesh is looked up through ``package_paths``: ``package://pkg/sub/file.stl`` is tried as
``root/pkg/sub/file.stl`` and, when ``root`` itself is named ``pkg``, as ``root/sub/file.stl``.
Plain relative paths and ``file://`` URIs are read only when they resolve inside one of the search
roots (the package paths and the directory of the robot file), and nothing is ever fetched from the
network. A mesh that cannot be found, or whose format is not one of the three above, stays
unresolved and is reported.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from mapyard.errors import RobotModelError
from mapyard.geometry.transforms import F64, axis_angle_matrix, make_transform, transform_points
from mapyard.robot._xml import DEFAULT_MAX_BYTES, local_name, parse_xml, read_limited

SUPPORTED_SUFFIXES = (".stl", ".obj", ".dae")
_STL_RECORD = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])
_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_ASCII_VERTEX = re.compile(rf"^\s*vertex\s+({_FLOAT})\s+({_FLOAT})\s+({_FLOAT})", re.MULTILINE)
_MAX_NODE_DEPTH = 64


def _inside(path: Path, roots: Sequence[Path]) -> bool:
    real = path.resolve()
    return any(real.is_relative_to(root.resolve()) for root in roots)


def _candidates(
    filename: str, package_paths: Sequence[Path], base_dir: Path | None
) -> Iterator[Path]:
    url = urlparse(filename)
    if url.scheme == "package":
        rest = Path(unquote(url.path).lstrip("/"))
        for root in package_paths:
            yield root / url.netloc / rest
            if root.name == url.netloc:
                yield root / rest
    elif url.scheme == "file":
        yield Path(unquote(url.path))
    elif not url.scheme and base_dir is not None:
        yield base_dir / filename


def resolve_mesh_path(
    filename: str, package_paths: Sequence[str | Path] = (), base_dir: str | Path | None = None
) -> Path | None:
    """Find the file of a URDF mesh ``filename`` (see the module docstring for the search rules).

    Returns:
        The existing file inside one of the search roots, or ``None``.
    """
    roots = [Path(p) for p in package_paths]
    base = Path(base_dir) if base_dir is not None else None
    allowed = [*roots, base] if base is not None else roots
    for candidate in _candidates(filename, roots, base):
        if candidate.suffix.lower() not in SUPPORTED_SUFFIXES:
            continue
        if candidate.is_file() and _inside(candidate, allowed):
            return candidate
    return None


def _checked(points: F64, source: str) -> F64:
    if len(points) == 0:
        raise RobotModelError(f"{source}: mesh has no vertices")
    if not np.all(np.isfinite(points)):
        raise RobotModelError(f"{source}: mesh has non-finite vertex coordinates")
    return points


def read_stl(data: bytes, source: str) -> F64:
    """Vertices of a binary or ASCII STL file, (N, 3) float64 in file units."""
    if len(data) >= 84:
        count = int.from_bytes(data[80:84], "little")
        if len(data) == 84 + 50 * count:
            records = np.frombuffer(data, dtype=_STL_RECORD, count=count, offset=84)
            return _checked(records["vertices"].reshape(-1, 3).astype(np.float64), source)
    if data.lstrip()[:5].lower() != b"solid":
        raise RobotModelError(
            f"{source}: not an STL file (binary size {len(data)} does not match its triangle "
            "count, and it does not start with 'solid')"
        )
    text = data.decode("ascii", errors="replace")
    rows = _ASCII_VERTEX.findall(text)
    return _checked(np.array(rows, dtype=np.float64).reshape(-1, 3), source)


def read_obj(data: bytes, source: str) -> F64:
    """Vertices (``v`` lines) of a Wavefront OBJ file, (N, 3) float64 in file units."""
    rows = []
    for number, line in enumerate(data.decode("utf-8", errors="replace").splitlines(), start=1):
        parts = line.split()
        if not parts or parts[0] != "v":
            continue
        try:
            rows.append([float(v) for v in parts[1:4]])
        except ValueError:
            raise RobotModelError(f"{source}: line {number}: bad vertex {line.strip()!r}") from None
        if len(rows[-1]) != 3:
            raise RobotModelError(f"{source}: line {number}: vertex needs 3 coordinates")
    return _checked(np.array(rows, dtype=np.float64).reshape(-1, 3), source)


def _kids(element: ET.Element, name: str) -> list[ET.Element]:
    return [child for child in element if local_name(child.tag) == name]


def _floats(element: ET.Element, source: str) -> F64:
    try:
        return np.array((element.text or "").split(), dtype=np.float64)
    except ValueError:
        raise RobotModelError(f"{source}: <{local_name(element.tag)}> holds non-numbers") from None


def _geometry_positions(geometry: ET.Element, ids: dict[str, ET.Element], source: str) -> F64:
    chunks = []
    for mesh in _kids(geometry, "mesh"):
        for vertices in _kids(mesh, "vertices"):
            for inp in _kids(vertices, "input"):
                if inp.get("semantic") != "POSITION":
                    continue
                src = ids.get((inp.get("source") or "").lstrip("#"))
                arrays = _kids(src, "float_array") if src is not None else []
                if not arrays:
                    raise RobotModelError(
                        f"{source}: POSITION source {inp.get('source')!r} not found"
                    )
                values = _floats(arrays[0], source)
                accessor = src.find(".//{*}accessor") if src is not None else None
                stride = int(accessor.get("stride", "3")) if accessor is not None else 3
                if stride < 3 or len(values) % stride:
                    raise RobotModelError(f"{source}: POSITION array does not hold xyz triples")
                chunks.append(values.reshape(-1, stride)[:, :3])
    return np.vstack(chunks) if chunks else np.empty((0, 3))


def _node_transform(node: ET.Element, source: str) -> F64:
    t = np.eye(4)
    for child in node:
        kind = local_name(child.tag)
        if kind not in ("matrix", "translate", "rotate", "scale", "lookat", "skew"):
            continue
        v = _floats(child, source)
        expected = {"matrix": 16, "translate": 3, "rotate": 4, "scale": 3}.get(kind)
        if expected is None or len(v) != expected:
            raise RobotModelError(f"{source}: unsupported or malformed <{kind}> in a Collada node")
        if kind == "matrix":
            step = v.reshape(4, 4)
        elif kind == "translate":
            step = make_transform(translation=v)
        elif kind == "rotate":
            step = make_transform(axis_angle_matrix(v[:3], np.deg2rad(v[3])))
        else:
            step = np.diag([*v, 1.0])
        t = t @ step
    return t


def _scene_points(
    root: ET.Element, ids: dict[str, ET.Element], geometry: dict[str, F64], source: str
) -> list[F64]:
    scenes = [e for e in root.iter() if local_name(e.tag) == "visual_scene"]
    instance = next((e for e in root.iter() if local_name(e.tag) == "instance_visual_scene"), None)
    scene = ids.get((instance.get("url") or "").lstrip("#")) if instance is not None else None
    scene = scene if scene is not None else (scenes[0] if scenes else None)
    out: list[F64] = []
    stack = [(node, np.eye(4), 0) for node in _kids(scene, "node")] if scene is not None else []
    while stack:
        node, parent, depth = stack.pop()
        if depth > _MAX_NODE_DEPTH:
            raise RobotModelError(f"{source}: Collada nodes nested deeper than {_MAX_NODE_DEPTH}")
        t = parent @ _node_transform(node, source)
        for inst in _kids(node, "instance_geometry"):
            points = geometry.get((inst.get("url") or "").lstrip("#"))
            if points is not None and len(points):
                out.append(transform_points(t, points))
        for inst in _kids(node, "instance_node"):
            target = ids.get((inst.get("url") or "").lstrip("#"))
            if target is not None:
                stack.append((target, t, depth + 1))
        stack.extend((child, t, depth + 1) for child in _kids(node, "node"))
    return out


def read_dae(data: bytes, source: str, *, max_bytes: int = DEFAULT_MAX_BYTES) -> F64:
    """Vertices of a Collada file, (N, 3) float64 in metres (see the module docstring)."""
    root = parse_xml(data, source, max_bytes=max_bytes)
    ids = {e.get("id", ""): e for e in root.iter() if e.get("id")}
    geometry = {
        e.get("id", ""): _geometry_positions(e, ids, source)
        for e in root.iter()
        if local_name(e.tag) == "geometry"
    }
    placed = _scene_points(root, ids, geometry, source)
    points = np.vstack(placed) if placed else np.vstack([np.empty((0, 3)), *geometry.values()])
    unit = next((e for e in root.iter() if local_name(e.tag) == "unit"), None)
    text = unit.get("meter", "1") if unit is not None else "1"
    try:
        meter = float(text)
    except ValueError:
        raise RobotModelError(f"{source}: bad <unit meter={text!r}>") from None
    if not np.isfinite(meter) or meter <= 0.0:
        raise RobotModelError(f"{source}: <unit meter> must be positive, got {meter}")
    return _checked(points * meter, source)


def read_mesh_vertices(path: str | Path, *, max_bytes: int = DEFAULT_MAX_BYTES) -> F64:
    """Vertices of an STL, OBJ or Collada file, chosen by suffix; (N, 3) float64.

    Raises:
        RobotModelError: unreadable, oversized or malformed file, or an unsupported suffix.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise RobotModelError(f"{p}: unsupported mesh format {suffix!r} (use STL, OBJ or Collada)")
    data = read_limited(p, max_bytes)
    if suffix == ".stl":
        return read_stl(data, str(p))
    if suffix == ".obj":
        return read_obj(data, str(p))
    return read_dae(data, str(p), max_bytes=max_bytes)


def hull_vertices(points: F64) -> F64:
    """The convex-hull vertices of (N, 3) points (all distinct points when the set is flat)."""
    unique = np.unique(np.asarray(points, dtype=np.float64), axis=0)
    if len(unique) >= 4:
        try:
            return np.ascontiguousarray(unique[ConvexHull(unique).vertices])
        except QhullError:
            pass
    return unique


def load_mesh_points(
    filename: str,
    scale: F64,
    package_paths: Sequence[str | Path] = (),
    base_dir: str | Path | None = None,
    *,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> F64 | None:
    """Scaled hull vertices (K, 3) of a URDF mesh, or ``None`` when its file is not found."""
    path = resolve_mesh_path(filename, package_paths, base_dir)
    if path is None:
        return None
    return hull_vertices(read_mesh_vertices(path, max_bytes=max_bytes) * np.asarray(scale))
