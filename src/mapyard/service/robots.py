"""Robots: turning an uploaded URDF, xacro or SRDL (with an optional mesh archive) into a stored
robot, and loading stored robots back as models (cached per process).

For URDF and xacro uploads the SRDL is derived (``mapyard.robot.write_srdl``, with the convex hulls
of the meshes found in the archive), so later requests need only the SRDL. xacro is code: uploads
that include files by absolute or parent paths, read environment variables or load YAML are
refused before xacro sees them.
"""

from __future__ import annotations

import re
import secrets
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mapyard.errors import RobotModelError
from mapyard.robot import RobotModel, load_robot, parse_srdl, parse_urdf, robot_summary, write_srdl
from mapyard.robot._xml import DEFAULT_MAX_BYTES, parse_xml
from mapyard.robot.loader import _uses_xacro
from mapyard.robot.srdl_read import link_names, read_graph
from mapyard.service.archives import extract_archive

SAFE_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
_XACRO_REFUSED = re.compile(r"\$\(\s*env|load_yaml|\$\(\s*optenv")
_INCLUDE = re.compile(r"<\s*xacro:include[^>]*filename\s*=\s*[\"']([^\"']*)[\"']")


@dataclass(frozen=True, slots=True)
class IngestedRobot:
    kind: str
    srdl: str
    summary: dict[str, Any]
    model: RobotModel


def new_id(name: str) -> str:
    slug = re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-.")[:48] or "robot"
    return f"{slug}-{secrets.token_hex(3)}"


def _check_xacro(text: str, source: str) -> None:
    if _XACRO_REFUSED.search(text):
        raise RobotModelError(f"{source}: xacro uploads may not use $(env), $(optenv) or load_yaml")
    for target in _INCLUDE.findall(text):
        if target.startswith("/") or ".." in target.split("/") or "://" in target:
            raise RobotModelError(
                f"{source}: xacro include {target!r} must be a relative path inside the upload"
            )


def _kind(root_tag: str, text: str, filename: str, root: Any) -> str:
    if root_tag == "robot":
        return "xacro" if filename.lower().endswith(".xacro") or _uses_xacro(root) else "urdf"
    if root_tag.endswith("}RDF"):
        return "srdl"
    raise RobotModelError(
        f"{filename}: root element <{root_tag}> is neither a URDF <robot> nor an SRDL <rdf:RDF>"
    )


def _safe_filename(filename: str, kind: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(filename).name).strip("._") or "robot"
    return stem if stem.endswith((".urdf", ".xacro")) else f"{stem}.{kind}"


def _from_files(
    text: str, filename: str, kind: str, meshes: bytes | None, max_bytes: int
) -> RobotModel:
    folder = Path(tempfile.mkdtemp(prefix="mapyard-robot-"))
    try:
        if meshes is not None:
            extract_archive(meshes, folder / "meshes", max_bytes)
        path = folder / _safe_filename(filename, kind)
        path.write_text(text, encoding="utf-8")
        packages = [folder / "meshes", *(p for p in (folder / "meshes").glob("*") if p.is_dir())]
        return load_robot(path, package_paths=packages if meshes is not None else [])
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def ingest(data: bytes, filename: str, meshes: bytes | None, max_bytes: int) -> IngestedRobot:
    """Parse an upload; runs in a worker (XML screening, kinematics, meshes, SRDL writing).

    Raises:
        RobotModelError: hostile, malformed or inconsistent descriptions, refused xacro.
        ArchiveError: a bad mesh archive.
    """
    limit = min(max_bytes, DEFAULT_MAX_BYTES)
    root = parse_xml(data, filename, max_bytes=limit)
    text = data.decode("utf-8", errors="replace")
    kind = _kind(root.tag, text, filename, root)
    if kind == "srdl":
        model = parse_srdl(data, filename, max_bytes=limit)
        srdl = data.decode("utf-8-sig")
    else:
        if kind == "xacro":
            _check_xacro(text, filename)
        if kind == "xacro" or meshes is not None:
            model = _from_files(text, filename, kind, meshes, max_bytes)
        else:
            model = parse_urdf(data, filename, max_bytes=limit)
        srdl = write_srdl(model)
    return IngestedRobot(kind, srdl, robot_summary(model), model)


def model_from_srdl(srdl: bytes, source: str) -> RobotModel:
    return parse_srdl(srdl, source)


def inline_model(text: str, kind: str) -> RobotModel:
    """A robot attached to a map request: SRDL or plain URDF (no xacro, no meshes)."""
    data = text.encode("utf-8")
    if kind == "srdl":
        return parse_srdl(data, "<inline SRDL>")
    root = parse_xml(data, "<inline URDF>")
    if root.tag == "robot" and _uses_xacro(root):
        raise RobotModelError("<inline URDF>: xacro is not accepted inline; upload it as a robot")
    return parse_urdf(data, "<inline URDF>")


def laser_link(model: RobotModel, laser: str | None, srdl: bytes | str | None) -> str | None:
    """The link name of ``laser``: a link name, or the IRI of an SRDL link individual."""
    if laser is None or "://" not in laser:
        return laser
    text = srdl if srdl is not None else write_srdl(model)
    graph = read_graph(text, f"SRDL of {model.name}")
    for node, name in link_names(graph).items():
        if getattr(node, "value", None) == laser:
            return name
    fragment = laser.rsplit("#", 1)[-1]
    if fragment in model.links:
        return fragment
    raise RobotModelError(f"laser {laser!r} is not a link individual of robot {model.name!r}")
