"""URDF text builders and an independent forward-kinematics reference for the robot tests."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

Vec = Sequence[float]


def _v(values: Iterable[float]) -> str:
    return " ".join(repr(float(v)) for v in values)


def origin(xyz: Vec = (0, 0, 0), rpy: Vec = (0, 0, 0)) -> str:
    return f'<origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>'


def collision(geometry: str, xyz: Vec = (0, 0, 0), rpy: Vec = (0, 0, 0)) -> str:
    return f"<collision>{origin(xyz, rpy)}<geometry>{geometry}</geometry></collision>"


def box(size: Vec, xyz: Vec = (0, 0, 0), rpy: Vec = (0, 0, 0)) -> str:
    return collision(f'<box size="{_v(size)}"/>', xyz, rpy)


def cylinder(radius: float, length: float, xyz: Vec = (0, 0, 0), rpy: Vec = (0, 0, 0)) -> str:
    return collision(f'<cylinder radius="{radius!r}" length="{length!r}"/>', xyz, rpy)


def sphere(radius: float, xyz: Vec = (0, 0, 0), rpy: Vec = (0, 0, 0)) -> str:
    return collision(f'<sphere radius="{radius!r}"/>', xyz, rpy)


def mesh(filename: str, scale: Vec = (1, 1, 1), xyz: Vec = (0, 0, 0), rpy: Vec = (0, 0, 0)) -> str:
    return collision(f'<mesh filename="{filename}" scale="{_v(scale)}"/>', xyz, rpy)


def link(name: str, *collisions: str, kind: str | None = None) -> str:
    attr = f' type="{kind}"' if kind else ""
    return f'<link name="{name}"{attr}>{"".join(collisions)}</link>'


def joint(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: Vec = (0, 0, 0),
    rpy: Vec = (0, 0, 0),
    axis: Vec | None = None,
    limits: tuple[float, float] | None = None,
    mimic: tuple[str, float, float] | None = None,
) -> str:
    parts = [origin(xyz, rpy), f'<parent link="{parent}"/>', f'<child link="{child}"/>']
    if axis is not None:
        parts.append(f'<axis xyz="{_v(axis)}"/>')
    if limits is not None:
        parts.append(
            f'<limit lower="{limits[0]!r}" upper="{limits[1]!r}" effort="1" velocity="1"/>'
        )
    if mimic is not None:
        leader, multiplier, offset = mimic
        parts.append(f'<mimic joint="{leader}" multiplier="{multiplier!r}" offset="{offset!r}"/>')
    return f'<joint name="{name}" type="{kind}">{"".join(parts)}</joint>'


def robot(*elements: str, name: str = "testbot") -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(elements) + "\n</robot>\n"


def reference_transform(
    xyz: Vec, rpy: Vec, kind: str, axis: Vec | None, position: float
) -> np.ndarray:
    """T_parent_child written with scipy, independently of mapyard's transforms.

    scipy's extrinsic "xyz" Euler angles are R = Rz(yaw) Ry(pitch) Rx(roll), URDF's convention.
    """
    t = np.eye(4)
    t[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    t[:3, 3] = xyz
    motion = np.eye(4)
    if kind in ("revolute", "continuous") and axis is not None:
        unit = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        motion[:3, :3] = Rotation.from_rotvec(unit * position).as_matrix()
    elif kind == "prismatic" and axis is not None:
        motion[:3, 3] = np.asarray(axis, dtype=float) / np.linalg.norm(axis) * position
    return t @ motion


def reference_poses(
    root: str, joints: Sequence[Mapping[str, object]], state: Mapping[str, float]
) -> dict[str, np.ndarray]:
    """Slow recursive FK over joint dicts (name, kind, parent, child, xyz, rpy, axis)."""
    poses = {root: np.eye(4)}

    def visit(parent: str) -> None:
        for j in joints:
            if j["parent"] == parent:
                step = reference_transform(
                    j["xyz"],
                    j["rpy"],
                    j["kind"],
                    j.get("axis"),
                    state.get(j["name"], 0.0),  # type: ignore[arg-type]
                )
                poses[j["child"]] = poses[parent] @ step  # type: ignore[index]
                visit(j["child"])  # type: ignore[arg-type]

    visit(root)
    return poses


def random_robot_strategy(max_links: int = 7):  # type: ignore[no-untyped-def]
    """Hypothesis strategy: (URDF text, joint dicts, joint state) of a random tree of links.

    Every joint type occurs; origins, axes, limits and states are random; every link gets a random
    box, cylinder or sphere collision so that bounds can be compared too.
    """
    from hypothesis import strategies as st

    finite = {"allow_nan": False, "allow_infinity": False}
    coord = st.floats(-2.0, 2.0, **finite)
    angle = st.floats(-np.pi, np.pi, **finite)
    axis = st.tuples(coord, coord, coord).filter(lambda a: np.linalg.norm(a) > 0.1)
    kinds = st.sampled_from(["fixed", "revolute", "continuous", "prismatic", "floating", "planar"])
    size = st.floats(0.0, 1.0, **finite)

    @st.composite
    def build(draw):  # type: ignore[no-untyped-def]
        n = draw(st.integers(1, max_links))
        names = [f"l{i}" for i in range(n)]
        joints, state, parts = [], {}, []
        for i in range(1, n):
            j = {
                "name": f"j{i}",
                "kind": draw(kinds),
                "parent": names[draw(st.integers(0, i - 1))],
                "child": names[i],
                "xyz": draw(st.tuples(coord, coord, coord)),
                "rpy": draw(st.tuples(angle, angle, angle)),
                "axis": draw(axis),
            }
            limits = None
            if j["kind"] in ("revolute", "prismatic"):
                limits = (draw(st.floats(-2.0, 0.0, **finite)), draw(st.floats(0.0, 2.0, **finite)))
                state[j["name"]] = draw(st.floats(*limits, **finite))
            elif j["kind"] == "continuous":
                state[j["name"]] = draw(st.floats(-10.0, 10.0, **finite))
            joints.append(j)
            parts.append(
                joint(
                    j["name"],
                    j["kind"],
                    j["parent"],
                    j["child"],
                    j["xyz"],
                    j["rpy"],
                    j["axis"],
                    limits,
                )
            )
        for name in names:
            shape = draw(st.sampled_from(["box", "cylinder", "sphere"]))
            where = (draw(st.tuples(coord, coord, coord)), draw(st.tuples(angle, angle, angle)))
            if shape == "box":
                geometry = box(draw(st.tuples(size, size, size)), *where)
            elif shape == "cylinder":
                geometry = cylinder(draw(size), draw(size), *where)
            else:
                geometry = sphere(draw(size), *where)
            parts.insert(0, link(name, geometry))
        return robot(*parts), joints, state

    return build()
