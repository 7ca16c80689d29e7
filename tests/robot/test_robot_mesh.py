"""Mesh files written by the tests themselves: STL (binary, ASCII), OBJ, Collada; lookup rules."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mapyard.errors import RobotModelError
from mapyard.robot import parse_urdf, read_mesh_vertices, resolve_mesh_path
from tests.robot.helpers import box, joint, link, mesh, robot

CUBE = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
# Twelve triangles over the cube's corners (indices into CUBE; x is the slowest-varying axis).
FACES = np.array(
    [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
     [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
)  # fmt: skip


def write_binary_stl(path: Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    record = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    data = np.zeros(len(faces), dtype=record)
    data["v"] = vertices[faces]
    path.parent.mkdir(parents=True, exist_ok=True)
    # A header starting with "solid" is legal in binary STL and must not fool the reader.
    path.write_bytes(
        b"solid binary".ljust(80, b" ") + np.uint32(len(faces)).tobytes() + data.tobytes()
    )
    return path


def write_ascii_stl(path: Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    lines = ["solid cube"]
    for face in faces:
        lines += ["  facet normal 0 0 0", "    outer loop"]
        lines += [f"      vertex {x:e} {y:e} {z:e}" for x, y, z in vertices[face]]
        lines += ["    endloop", "  endfacet"]
    path.write_text("\n".join([*lines, "endsolid cube", ""]))
    return path


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    lines = ["# cube", "o cube"] + [f"v {x} {y} {z}" for x, y, z in vertices]
    lines += ["vn 0 0 1"] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_dae(path: Path, vertices_cm: np.ndarray, node_transforms: str) -> Path:
    floats = " ".join(str(v) for v in vertices_cm.ravel())
    path.write_text(f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="0.01" name="centimeter"/><up_axis>Y_UP</up_axis></asset>
  <library_geometries>
    <geometry id="cube-mesh" name="cube"><mesh>
      <source id="cube-positions">
        <float_array id="cube-positions-array" count="{vertices_cm.size}">{floats}</float_array>
        <technique_common>
          <accessor source="#cube-positions-array" count="{len(vertices_cm)}" stride="3">
            <param name="X" type="float"/><param name="Y" type="float"/>
            <param name="Z" type="float"/>
          </accessor>
        </technique_common>
      </source>
      <vertices id="cube-vertices"><input semantic="POSITION" source="#cube-positions"/></vertices>
      <triangles count="1"><input semantic="VERTEX" source="#cube-vertices" offset="0"/>
        <p>0 1 2</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene">
      <node id="outer">{node_transforms}
        <node id="inner"><instance_geometry url="#cube-mesh"/></node></node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
""")
    return path


def _bounds(points: np.ndarray) -> tuple[list[float], list[float]]:
    return points.min(axis=0).tolist(), points.max(axis=0).tolist()


def test_binary_ascii_stl_and_obj_give_the_cube(tmp_path: Path) -> None:
    for path in (
        write_binary_stl(tmp_path / "b.stl", CUBE, FACES),
        write_ascii_stl(tmp_path / "a.STL", CUBE * 2 - 1, FACES),
        write_obj(tmp_path / "c.obj", CUBE + 5, FACES),
    ):
        vertices = read_mesh_vertices(path)
        assert len(np.unique(vertices, axis=0)) == 8
    assert _bounds(read_mesh_vertices(tmp_path / "a.STL")) == ([-1, -1, -1], [1, 1, 1])
    assert _bounds(read_mesh_vertices(tmp_path / "c.obj")) == ([5, 5, 5], [6, 6, 6])


def test_collada_applies_units_and_node_transforms_but_not_up_axis(tmp_path: Path) -> None:
    # 50 cm cube; rotate 90 degrees about z, then move 100 cm along x (outer node).
    path = write_dae(
        tmp_path / "cube.dae", CUBE * 50, "<translate>100 0 0</translate><rotate>0 0 1 90</rotate>"
    )
    lower, upper = _bounds(read_mesh_vertices(path))
    np.testing.assert_allclose(lower, [0.5, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(upper, [1.0, 0.5, 0.5], atol=1e-12)


def test_package_mesh_with_scale_and_origin_enters_the_band(tmp_path: Path) -> None:
    write_binary_stl(tmp_path / "pkgs" / "mybot" / "meshes" / "cube.stl", CUBE, FACES)
    urdf = robot(
        link("base_link", mesh("package://mybot/meshes/cube.stl", scale=(2, 1, 1), xyz=(0, 0, 1))),
    )
    for root in (tmp_path / "pkgs", tmp_path / "pkgs" / "mybot"):
        model = parse_urdf(urdf, package_paths=[root])
        assert model.unresolved_meshes == []
        assert model.height_band() == pytest.approx((1.0, 2.0))
        np.testing.assert_allclose(model.footprint_polygon.max(axis=0), [2, 1])
        assert model.footprint_radius == pytest.approx(np.hypot(2, 1))


def test_missing_mesh_is_reported_not_treated_as_empty(tmp_path: Path) -> None:
    urdf = robot(
        link("base_link", box((1, 1, 1))),
        link("arm", mesh("package://nowhere/arm.stl")),
        joint("j", "fixed", "base_link", "arm", xyz=(0, 0, 5)),
    )
    model = parse_urdf(urdf, package_paths=[tmp_path])
    assert model.unresolved_meshes == [("arm", "package://nowhere/arm.stl")]
    assert model.height_band() == (-0.5, 0.5)
    only_mesh = parse_urdf(robot(link("base_link", mesh("package://nowhere/arm.stl"))))
    with pytest.raises(RobotModelError, match="1 meshes unresolved"):
        only_mesh.height_band()


def test_lookup_never_leaves_the_search_roots(tmp_path: Path) -> None:
    secret = write_binary_stl(tmp_path / "secret.stl", CUBE, FACES)
    root = tmp_path / "pkgs"
    write_binary_stl(root / "bot" / "inside.stl", CUBE, FACES)
    assert resolve_mesh_path("package://bot/../../secret.stl", [root]) is None
    assert resolve_mesh_path(f"file://{secret}", [root]) is None
    assert resolve_mesh_path(f"file://{root}/bot/inside.stl", [root]) == root / "bot" / "inside.stl"
    assert resolve_mesh_path("http://example.com/bot/inside.stl", [root]) is None
    assert resolve_mesh_path("inside.stl", [], base_dir=root / "bot") == root / "bot" / "inside.stl"
    assert resolve_mesh_path("../secret.stl", [], base_dir=root) is None


def test_unsupported_format_stays_unresolved(tmp_path: Path) -> None:
    (tmp_path / "bot").mkdir()
    (tmp_path / "bot" / "part.mesh").write_bytes(b"\x00" * 100)
    model = parse_urdf(
        robot(link("base_link", mesh("package://bot/part.mesh"))), package_paths=[tmp_path]
    )
    assert model.unresolved_meshes == [("base_link", "package://bot/part.mesh")]


def test_flat_mesh_keeps_its_points(tmp_path: Path) -> None:
    triangle = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    write_binary_stl(tmp_path / "bot" / "flat.stl", triangle, np.array([[0, 1, 2]]))
    model = parse_urdf(
        robot(link("base_link", mesh("package://bot/flat.stl"))), package_paths=[tmp_path]
    )
    assert model.height_band() == (0.0, 0.0)
    assert len(model.footprint_polygon) == 3


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("short.stl", b"\x00" * 90, "not an STL file"),
        ("nan.stl", b"solid x\nfacet normal 0 0 0\nouter loop\nvertex nan 0 0\n", "no vertices"),
        ("empty.stl", b"solid x\nendsolid x\n", "no vertices"),
        ("bad.obj", b"v 1 2 x\n", "bad vertex"),
        ("two.obj", b"v 1 2\n", "3 coordinates"),
        ("broken.dae", b"<COLLADA><library_geometries>", "malformed XML"),
        ("bomb.dae", b'<!DOCTYPE c [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;">]><c>&b;</c>', "nested"),
    ],
)
def test_malformed_mesh_files_raise_naming_the_file(
    tmp_path: Path, name: str, content: bytes, message: str
) -> None:
    path = tmp_path / "bot" / name
    path.parent.mkdir()
    path.write_bytes(content)
    with pytest.raises(RobotModelError, match=message) as info:
        parse_urdf(
            robot(link("base_link", mesh(f"package://bot/{name}"))), package_paths=[tmp_path]
        )
    assert name in str(info.value)


def test_mesh_size_limit(tmp_path: Path) -> None:
    write_binary_stl(tmp_path / "bot" / "cube.stl", CUBE, FACES)
    with pytest.raises(RobotModelError, match="limit"):
        parse_urdf(
            robot(link("base_link", mesh("package://bot/cube.stl"))),
            package_paths=[tmp_path],
            max_bytes=500,
        )
