"""Environments and their 3D map versions: the store operations behind their routes.

Uploads are streamed to a temporary blob (size-limited, hashed on the fly), decoded and validated
in the executor, and only then renamed into place and given a row; the RDF description and the
``map.created`` event follow the commit. A failed upload leaves nothing behind.
"""

from __future__ import annotations

import re
import secrets
from collections.abc import AsyncIterator
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError

from mapyard.errors import ParameterError
from mapyard.service.context import Context
from mapyard.service.generation import inspect_octree
from mapyard.service.views import environment_view, map2d_view, version_view
from mapyard.store.blobs import Staged
from mapyard.store.db import Environment, Map2D, MapVersion
from mapyard.store.rdf import (
    environment_triples,
    graph,
    octomap_triples,
    screened_rdf_xml,
    semantic_maps,
)

UID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


class NotFound(LookupError):
    """A named thing does not exist (404)."""


class Conflict(ValueError):
    """The request clashes with what is stored (409)."""


def check_uid(uid: str, what: str = "uid") -> str:
    if not UID.match(uid):
        raise ParameterError(
            f"{what} {uid!r} must be 1-64 letters, digits, '_', '.', '-' (starting alphanumeric)"
        )
    return uid


def _new_uid(name: str) -> str:
    slug = re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-.").lower()[:48] or "env"
    return f"{slug}-{secrets.token_hex(3)}"


def latest_version(session: Any, uid: str) -> MapVersion | None:
    return session.scalars(
        select(MapVersion)
        .where(MapVersion.env_uid == uid)
        .order_by(MapVersion.version.desc())
        .limit(1)
    ).first()


def create_environment(ctx: Context, body: dict[str, Any]) -> dict[str, Any]:
    """Store an environment (and its semantic description); runs in a worker thread."""
    uid = check_uid(body["uid"]) if body.get("uid") else _new_uid(body["name"])
    semantic = body.get("semantic_owl")
    quads, semantic_sha = [], None
    if semantic:
        data = semantic.encode("utf-8")
        quads = screened_rdf_xml(data, f"semantic description of {uid}")
        semantic_sha = ctx.blobs.put(data).sha256
    row = Environment(
        uid=uid,
        name=body["name"],
        description=body.get("description") or "",
        floor=float(body.get("floor", 0.0)),
        semantic_sha=semantic_sha,
    )
    try:
        with ctx.db.session() as session:
            session.add(row)
    except IntegrityError:
        raise Conflict(f"environment {uid!r} exists already") from None
    describe_environment(ctx, row, quads)
    ctx.changed()
    return environment_view(row, None, ctx.links)


def describe_environment(ctx: Context, row: Environment, quads: list[Any] | None = None) -> None:
    if quads is None and row.semantic_sha is not None:
        quads = screened_rdf_xml(ctx.blobs.read(row.semantic_sha), row.uid)
    quads = quads or []
    ctx.rdf.replace_quads(
        graph("environments", row.uid), quads, environment_triples(row, semantic_maps(quads))
    )


def list_environments(
    ctx: Context, limit: int, offset: int, name: str | None, has_map: bool | None
) -> dict[str, Any]:
    with ctx.db.session() as session:
        query = select(Environment)
        if name:
            query = query.where(Environment.name.ilike(f"%{name}%"))
        if has_map is not None:
            mapped = select(MapVersion.env_uid).distinct()
            query = query.where(
                Environment.uid.in_(mapped) if has_map else Environment.uid.not_in(mapped)
            )
        total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
        rows = session.scalars(query.order_by(Environment.uid).offset(offset).limit(limit)).all()
        items = [environment_view(r, latest_version(session, r.uid), ctx.links) for r in rows]
    return {"items": items, "total": total, "limit": limit, "offset": offset}


def get_environment(ctx: Context, uid: str) -> dict[str, Any]:
    with ctx.db.session() as session:
        row = session.get(Environment, uid)
        if row is None:
            raise NotFound(f"no environment {uid!r}")
        return environment_view(row, latest_version(session, uid), ctx.links)


def semantic_description(ctx: Context, uid: str) -> bytes:
    with ctx.db.session() as session:
        row = session.get(Environment, uid)
        if row is None or row.semantic_sha is None:
            raise NotFound(f"environment {uid!r} has no semantic description")
        return ctx.blobs.read(row.semantic_sha)


def delete_environment(ctx: Context, uid: str) -> None:
    """Delete an environment, its map versions and 2D maps (blobs go at the next start's GC)."""
    with ctx.db.session() as session:
        row = session.get(Environment, uid)
        if row is None:
            raise NotFound(f"no environment {uid!r}")
        versions = session.scalars(select(MapVersion).where(MapVersion.env_uid == uid)).all()
        keys = session.scalars(
            select(Map2D.key).where(Map2D.map_version_id.in_([v.id for v in versions]))
        ).all()
        session.delete(row)
    ctx.rdf.drop(graph("environments", uid))
    for version in versions:
        ctx.rdf.drop(graph("maps", uid, version.version))
    for key in keys:
        ctx.rdf.drop(graph("maps2d", key))
    ctx.changed()


def environment_exists(ctx: Context, uid: str) -> None:
    with ctx.db.session() as session:
        if session.get(Environment, uid) is None:
            raise NotFound(f"no environment {uid!r}")


def _safe_filename(filename: str | None) -> str:
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", (filename or "map.bt").rsplit("/", 1)[-1])
    return name.strip("._")[:200] or "map.bt"


def _insert_version(
    ctx: Context, uid: str, staged: Staged, filename: str, stats: dict[str, Any]
) -> MapVersion:
    info = staged.commit()
    for _ in range(5):  # concurrent uploads race for the next version number
        try:
            with ctx.db.session() as session:
                if session.get(Environment, uid) is None:
                    raise NotFound(f"environment {uid!r} was deleted during the upload")
                last = session.scalar(
                    select(func.max(MapVersion.version)).where(MapVersion.env_uid == uid)
                )
                row = MapVersion(
                    env_uid=uid,
                    version=(last or 0) + 1,
                    sha256=info.sha256,
                    size=info.size,
                    filename=filename,
                    resolution=float(stats["resolution"]),
                    stats=stats,
                )
                session.add(row)
            return row
        except IntegrityError:
            continue
    raise Conflict(f"could not number the new map version of {uid!r}; try again")


def describe_version(ctx: Context, row: MapVersion) -> None:
    link = version_view(row, ctx.links)["download"]
    ctx.rdf.replace(graph("maps", row.env_uid, row.version), octomap_triples(row, link))


async def upload_map(
    ctx: Context, uid: str, chunks: AsyncIterator[bytes], filename: str | None
) -> tuple[MapVersion, dict[str, Any]]:
    """Stream, validate and store a new 3D map version of ``uid``."""
    await ctx.run(environment_exists, ctx, uid)
    settings = ctx.settings
    staged = await ctx.blobs.put_stream(chunks, settings.max_upload_bytes)
    name = _safe_filename(filename)
    try:
        stats = await ctx.executor.run(
            inspect_octree,
            str(staged.path),
            staged.sha256,
            settings.max_upload_bytes,
            name,
            heavy=staged.size > settings.inline_max_bytes,
        )
        row = await ctx.run(_insert_version, ctx, uid, staged, name, stats)
    finally:
        staged.discard()
    await ctx.run(describe_version, ctx, row)
    ctx.changed()
    view = version_view(row, ctx.links)
    fields = ("environment", "version", "sha256", "download", "vda5050")
    await ctx.events.publish("map.created", {k: view[k] for k in fields})
    return row, view


def list_versions(ctx: Context, uid: str) -> list[dict[str, Any]]:
    with ctx.db.session() as session:
        if session.get(Environment, uid) is None:
            raise NotFound(f"no environment {uid!r}")
        rows = session.scalars(
            select(MapVersion).where(MapVersion.env_uid == uid).order_by(MapVersion.version)
        ).all()
    return [version_view(r, ctx.links) for r in rows]


def get_version(ctx: Context, uid: str, version: str) -> MapVersion:
    with ctx.db.session() as session:
        if version == "latest":
            row = latest_version(session, uid)
        elif version.isdigit():
            row = session.scalars(
                select(MapVersion).where(
                    MapVersion.env_uid == uid, MapVersion.version == int(version)
                )
            ).first()
        else:
            raise ParameterError(f"version must be a number or 'latest', got {version!r}")
    if row is None:
        raise NotFound(f"environment {uid!r} has no map version {version!r}")
    return row


def get_map2d(ctx: Context, key: str) -> dict[str, Any]:
    with ctx.db.session() as session:
        row = session.get(Map2D, key)
        version = session.get(MapVersion, row.map_version_id) if row is not None else None
    if row is None or version is None:
        raise NotFound(f"no 2D map {key!r}")
    return map2d_view(row, version, ctx.links)
