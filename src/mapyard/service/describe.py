"""Keeping the RDF store in step with the metadata database (run at startup).

A server killed between a row's commit and its description leaves the description missing; one
killed during a delete may leave a description without a row. Both are repaired here from the rows
(and the blobs holding semantic descriptions and SRDL).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

from pyoxigraph import NamedNode
from sqlalchemy import select

from mapyard.service.catalog import describe_environment, describe_version
from mapyard.service.context import Context
from mapyard.service.robot_catalog import describe_robot
from mapyard.service.views import map2d_links
from mapyard.store.db import Environment, Map2D, MapVersion, Robot
from mapyard.store.rdf import graph, grid_triples

log = logging.getLogger("mapyard.service")


def sync_descriptions(ctx: Context) -> int:
    """Describe rows that lack a graph, drop graphs without a row; returns the repairs made."""
    present = ctx.rdf.graphs()
    wanted: set[str] = set()
    repairs = 0
    with ctx.db.session() as session:
        envs = session.scalars(select(Environment)).all()
        versions = {v.id: v for v in session.scalars(select(MapVersion))}
        robots = session.scalars(select(Robot)).all()
        grids = session.scalars(select(Map2D)).all()
    for env in envs:
        name = graph("environments", env.uid)
        wanted.add(name.value)
        if name.value not in present:
            describe_environment(ctx, env)
            repairs += 1
    for version in versions.values():
        name = graph("maps", version.env_uid, version.version)
        wanted.add(name.value)
        if name.value not in present:
            describe_version(ctx, version)
            repairs += 1
    for robot in robots:
        name = graph("robots", robot.id)
        wanted.add(name.value)
        if name.value not in present:
            describe_robot(ctx, robot, ctx.blobs.read(robot.srdl_sha))
            repairs += 1
    repairs += _sync_grids(ctx, grids, versions, present, wanted)
    for stale in present - wanted:
        ctx.rdf.drop(NamedNode(stale))
        repairs += 1
    if repairs:
        log.warning("RDF store: %d descriptions repaired", repairs)
    return repairs


def _sync_grids(
    ctx: Context,
    grids: Sequence[Map2D],
    versions: dict[int, MapVersion],
    present: set[str],
    wanted: set[str],
) -> int:
    repairs = 0
    for row in grids:
        name = graph("maps2d", row.key)
        wanted.add(name.value)
        if name.value not in present:
            v = versions[row.map_version_id]
            triples = grid_triples(row, v.env_uid, v.version, map2d_links(row, ctx.links))
            ctx.rdf.replace(name, triples)
            repairs += 1
    return repairs
