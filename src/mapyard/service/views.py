"""Rows to JSON-able answers, with signed download links and VDA 5050 map fields."""

from __future__ import annotations

from typing import Any

from mapyard.service.blobserve import Links
from mapyard.store.db import Environment, Map2D, MapVersion, Robot
from mapyard.store.rdf import environment_iri, map2d_iri, map_iri, robot_iri

API = "/api/v1"


def environment_view(env: Environment, latest: MapVersion | None, links: Links) -> dict[str, Any]:
    return {
        "uid": env.uid,
        "iri": environment_iri(env.uid),
        "name": env.name,
        "description": env.description,
        "floor": env.floor,
        "has_semantic_description": env.semantic_sha is not None,
        "semantic_description": None
        if env.semantic_sha is None
        else links.url(env.semantic_sha, f"{env.uid}.owl"),
        "created_at": env.created_at.isoformat(),
        "latest_map_version": None if latest is None else latest.version,
        "url": f"{links.base_url}{API}/environments/{env.uid}",
    }


def _ext(filename: str) -> str:
    lower = filename.lower()
    for ext in (".bt.gz", ".ot.gz", ".bt", ".ot"):
        if lower.endswith(ext):
            return ext
    return ".bt"


def version_view(version: MapVersion, links: Links) -> dict[str, Any]:
    download = links.url(
        version.sha256, f"{version.env_uid}-v{version.version}{_ext(version.filename)}"
    )
    return {
        "environment": version.env_uid,
        "version": version.version,
        "iri": map_iri(version.env_uid, version.version),
        "sha256": version.sha256,
        "size": version.size,
        "filename": version.filename,
        "resolution": version.resolution,
        "created_at": version.created_at.isoformat(),
        "download": download,
        "statistics": version.stats,
        "vda5050": {
            "mapId": version.env_uid,
            "mapVersion": str(version.version),
            "mapDownloadLink": download,
            "mapHash": version.sha256,
        },
    }


def map2d_links(row: Map2D, links: Links) -> dict[str, str]:
    return {
        "yaml": links.url(row.yaml_sha, f"{row.kind}.yaml"),
        "pgm": links.url(row.pgm_sha, f"{row.kind}.pgm"),
        "png": links.url(row.png_sha, f"{row.kind}.png"),
        "json": links.url(row.json_sha, f"{row.kind}.json"),
    }


def map2d_view(
    row: Map2D, version: MapVersion, links: Links, source: str | None = None
) -> dict[str, Any]:
    files = map2d_links(row, links)
    view: dict[str, Any] = {
        "key": row.key,
        "iri": map2d_iri(row.key),
        "kind": row.kind,
        "environment": version.env_uid,
        "map_version": version.version,
        "width": row.width,
        "height": row.height,
        "resolution": row.resolution,
        "origin": row.origin,
        "counts": row.counts,
        "params": row.params,
        "created_at": row.created_at.isoformat(),
        "links": files,
        "vda5050": {
            "mapId": f"{version.env_uid}-{row.kind}-{row.key[:12]}",
            "mapVersion": str(version.version),
            "mapDownloadLink": files["yaml"],
            "mapHash": row.pgm_sha,
        },
    }
    if source is not None:
        view["source"] = source
    return view


def robot_view(robot: Robot, links: Links) -> dict[str, Any]:
    summary = robot.summary
    return {
        "id": robot.id,
        "iri": robot_iri(robot.id),
        "name": robot.name,
        "kind": robot.kind,
        "created_at": robot.created_at.isoformat(),
        "srdl": links.url(robot.srdl_sha, f"{robot.id}.owl"),
        "source": links.url(robot.source_sha, f"{robot.id}.{robot.kind}"),
        "laser": summary.get("laser"),
        "laser_links": summary.get("laser_candidates", []),
        "height_band": summary.get("height_band"),
        "footprint": summary.get("footprint"),
        "floor_height": summary.get("floor_height"),
        "unresolved_meshes": summary.get("unresolved_meshes", []),
        "url": f"{links.base_url}{API}/robots/{robot.id}",
    }
