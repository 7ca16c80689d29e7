"""Stored robots: create (from an upload), list, get, SRDL, delete."""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError

from mapyard.service import robots
from mapyard.service.catalog import Conflict, NotFound, check_uid
from mapyard.service.context import Context
from mapyard.service.views import robot_view
from mapyard.store.db import Robot
from mapyard.store.rdf import KNOWROB, MYR, RDF_TYPE, RDFS, Iri, graph, robot_iri, screened_rdf_xml


def describe_robot(ctx: Context, row: Robot, srdl: bytes) -> None:
    """The robot's SRDL, plus who it is, as the robot's graph."""
    r = robot_iri(row.id)
    extra = [
        (r, RDF_TYPE, Iri(KNOWROB + "Robot")),
        (r, RDFS + "label", row.name),
        (r, MYR + "robotId", row.id),
    ]
    ctx.rdf.replace_quads(graph("robots", row.id), screened_rdf_xml(srdl, row.id), extra)


def _store(
    ctx: Context,
    robot_id: str | None,
    upload: robots.IngestedRobot,
    source: bytes,
    meshes: bytes | None,
) -> Robot:
    rid = check_uid(robot_id, "robot id") if robot_id else robots.new_id(upload.model.name)
    srdl = upload.srdl.encode("utf-8")
    row = Robot(
        id=rid,
        name=upload.model.name,
        kind=upload.kind,
        source_sha=ctx.blobs.put(source).sha256,
        srdl_sha=ctx.blobs.put(srdl).sha256,
        meshes_sha=None if meshes is None else ctx.blobs.put(meshes).sha256,
        summary=upload.summary,
    )
    try:
        with ctx.db.session() as session:
            session.add(row)
    except IntegrityError:
        raise Conflict(f"robot {rid!r} exists already") from None
    describe_robot(ctx, row, srdl)
    ctx.robots.put(rid, (upload.model, srdl))
    return row


async def create_robot(
    ctx: Context, data: bytes, filename: str, meshes: bytes | None, robot_id: str | None
) -> dict[str, Any]:
    """Parse (in the executor) and store an uploaded robot description."""
    limit = ctx.settings.max_upload_bytes
    upload = await ctx.executor.run(robots.ingest, data, filename, meshes, limit)
    row = await ctx.run(_store, ctx, robot_id, upload, data, meshes)
    ctx.changed()
    await ctx.events.publish("robot.created", {"id": row.id, "name": row.name})
    return robot_view(row, ctx.links)


def list_robots(ctx: Context, limit: int, offset: int, name: str | None) -> dict[str, Any]:
    with ctx.db.session() as session:
        query = select(Robot)
        if name:
            query = query.where(Robot.name.ilike(f"%{name}%"))
        total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
        rows = session.scalars(query.order_by(Robot.id).offset(offset).limit(limit)).all()
    items = [robot_view(r, ctx.links) for r in rows]
    return {"items": items, "total": total, "limit": limit, "offset": offset}


def get_robot(ctx: Context, robot_id: str) -> Robot:
    with ctx.db.session() as session:
        row = session.get(Robot, robot_id)
    if row is None:
        raise NotFound(f"no robot {robot_id!r}")
    return row


def robot_srdl(ctx: Context, robot_id: str) -> bytes:
    return ctx.blobs.read(get_robot(ctx, robot_id).srdl_sha)


def delete_robot(ctx: Context, robot_id: str) -> None:
    with ctx.db.session() as session:
        row = session.get(Robot, robot_id)
        if row is None:
            raise NotFound(f"no robot {robot_id!r}")
        session.delete(row)
    ctx.rdf.drop(graph("robots", robot_id))
    ctx.robots.put(robot_id, None)
    ctx.changed()
