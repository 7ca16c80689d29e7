"""The paper's query: the 3D, localization and navigation maps of environments for one robot.

For each selected environment the robot's heights are resolved against the environment's floor
(``mapyard.extraction.map_parameters``), turned into canonical keys (``keys``), and looked up;
missing maps are generated through the executor, once for identical concurrent requests (single
flight). The request waits ``sync_wait_s`` for generation, then answers 202 with jobs to poll.
Every set of heights generated for an environment is kept as a recipe, so that a new 3D map
version regenerates them (``regenerate``) and subscribers are told.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

from sqlalchemy import select

from mapyard.extraction import MapParameters
from mapyard.robot import RobotModel
from mapyard.service import keys, robots
from mapyard.service.catalog import NotFound, latest_version
from mapyard.service.context import Context
from mapyard.service.generation import GenerationTask, MapSpec, generate
from mapyard.service.jobs import JobState
from mapyard.service.schemas import MapRequest
from mapyard.service.sparql import run_query, selected_values
from mapyard.service.views import map2d_links, map2d_view, version_view
from mapyard.store.db import Environment, Map2D, MapVersion, Recipe, Robot
from mapyard.store.rdf import RESOURCE_BASE, graph, grid_triples

ENV_PREFIX = RESOURCE_BASE + "environments/"
OTHER_MAPS_LIMIT = 50


@dataclass(frozen=True, slots=True)
class Heights:
    """What generation needs of a request, robot-free: slice height and band, map frame."""

    slice_z: float
    z_min: float
    z_max: float
    threshold: float | None
    max_depth: int

    @classmethod
    def of(cls, p: MapParameters) -> Heights:
        return cls(p.slice_z, p.z_min, p.z_max, p.threshold, p.max_depth)

    def as_dict(self) -> dict[str, Any]:
        return {
            "slice_z": self.slice_z,
            "z_min": self.z_min,
            "z_max": self.z_max,
            "threshold": self.threshold,
            "max_depth": self.max_depth,
        }


def specs_for(version: MapVersion, h: Heights) -> tuple[MapSpec, MapSpec]:
    res, sha = version.resolution, version.sha256
    loc = keys.map_key(keys.slice_fields(sha, res, h.slice_z, h.threshold, h.max_depth))
    nav = keys.map_key(keys.band_fields(sha, res, h.z_min, h.z_max, h.threshold, h.max_depth))
    return (
        MapSpec(loc, "localization", h.slice_z, None, None, h.threshold, h.max_depth),
        MapSpec(nav, "navigation", None, h.z_min, h.z_max, h.threshold, h.max_depth),
    )


# --- resolving the request (worker threads) ---------------------------------------------------
def _environments(ctx: Context, req: MapRequest) -> list[tuple[Environment, MapVersion | None]]:
    if req.environment is not None:
        uids = [req.environment]
    else:
        assert req.sparql is not None  # the schema requires one of the two
        s = ctx.settings
        result = run_query(
            ctx.rdf, req.sparql, timeout_s=s.sparql_timeout_s, max_results=s.sparql_max_results
        )
        values = selected_values(result)
        uids = list(dict.fromkeys(v.removeprefix(ENV_PREFIX) for v in values))
    found = []
    with ctx.db.session() as session:
        for uid in uids:
            env = session.get(Environment, uid)
            if env is not None:
                found.append((env, latest_version(session, uid)))
    if not found:
        what = f"environment {req.environment!r}" if req.environment else "the query"
        raise NotFound(f"no environment found for {what}")
    return found


def _stored_model(ctx: Context, robot_id: str) -> tuple[RobotModel, bytes]:
    cached = ctx.robots.get(robot_id)
    if cached is not None:
        return cached
    with ctx.db.session() as session:
        row = session.get(Robot, robot_id)
        if row is None:
            raise NotFound(f"no robot {robot_id!r}")
        sha = row.srdl_sha
    srdl = ctx.blobs.read(sha)
    entry = (robots.model_from_srdl(srdl, f"robot {robot_id}"), srdl)
    ctx.robots.put(robot_id, entry)
    return entry


def _robot(ctx: Context, req: MapRequest) -> tuple[RobotModel, str, str]:
    """The robot model at the requested joint state, the laser link and a label."""
    srdl: bytes | str | None
    if req.robot is not None:
        model, srdl = _stored_model(ctx, req.robot)
        label = f"robot:{req.robot}"
    else:
        kind, text = ("srdl", req.srdl) if req.srdl is not None else ("urdf", req.urdf)
        assert text is not None  # the schema requires one of robot, srdl, urdf
        digest = hashlib.sha256(text.encode()).hexdigest()
        model = ctx.robots.get(("inline", digest)) or robots.inline_model(text, kind)
        ctx.robots.put(("inline", digest), model)
        srdl, label = (text if kind == "srdl" else None), f"inline:{digest[:16]}"
    if req.joints:
        model = model.with_joints(req.joints)
    laser = robots.laser_link(model, req.laser, srdl) or model.base_laser()
    return model, laser, label


def _stored(ctx: Context, wanted: list[str]) -> dict[str, Map2D]:
    with ctx.db.session() as session:
        rows = session.scalars(select(Map2D).where(Map2D.key.in_(wanted))).all()
    return {row.key: row for row in rows}


def _entry(
    ctx: Context,
    env: Environment,
    version: MapVersion,
    params: dict[str, Any],
    specs: tuple[MapSpec, ...],
    generated: set[str],
) -> dict[str, Any]:
    with ctx.db.session() as session:
        rows = {
            r.key: r
            for r in session.scalars(select(Map2D).where(Map2D.key.in_([s.key for s in specs])))
        }
        others = session.scalars(
            select(Map2D)
            .join(MapVersion, Map2D.map_version_id == MapVersion.id)
            .where(MapVersion.env_uid == env.uid, Map2D.key.not_in([s.key for s in specs]))
            .order_by(Map2D.created_at.desc())
            .limit(OTHER_MAPS_LIMIT)
        ).all()
        versions = {
            v.id: v
            for v in session.scalars(select(MapVersion).where(MapVersion.env_uid == env.uid))
        }
    entry: dict[str, Any] = {
        "environment": {"uid": env.uid, "name": env.name, "floor": env.floor},
        "map3d": {k: v for k, v in version_view(version, ctx.links).items() if k != "statistics"},
        "parameters": params,
    }
    for spec in specs:
        source = "generated" if spec.key in generated else "store"
        entry[spec.kind] = map2d_view(rows[spec.key], version, ctx.links, source)
    entry["other_maps"] = [map2d_view(r, versions[r.map_version_id], ctx.links) for r in others]
    return entry


def _row(made: Any, spec: MapSpec, version: MapVersion) -> Map2D:
    params = {"z": spec.z, "z_min": spec.z_min, "z_max": spec.z_max}
    return Map2D(
        key=made.key,
        map_version_id=version.id,
        kind=made.kind,
        params=params | {"threshold": spec.threshold, "max_depth": spec.max_depth},
        yaml_sha=made.blobs["yaml"],
        pgm_sha=made.blobs["pgm"],
        png_sha=made.blobs["png"],
        json_sha=made.blobs["json"],
        width=made.width,
        height=made.height,
        resolution=made.resolution,
        origin=list(made.origin),
        counts=made.counts,
    )


def _save(
    ctx: Context,
    version: MapVersion,
    made: list[Any],
    specs: tuple[MapSpec, ...],
    recipe: Recipe | None,
) -> None:
    """Commit the rows of maps whose files the worker wrote, then describe them in RDF."""
    by_key = {s.key: s for s in specs}
    with ctx.db.session() as session:
        for m in made:
            if session.get(Map2D, m.key) is None:
                session.add(_row(m, by_key[m.key], version))
        if recipe is not None and session.get(Recipe, recipe.id) is None:
            session.add(recipe)
    for row in _stored(ctx, [m.key for m in made]).values():
        links = map2d_links(row, ctx.links)
        triples = grid_triples(row, version.env_uid, version.version, links)
        ctx.rdf.replace(graph("maps2d", row.key), triples)


async def _generate(
    ctx: Context,
    job: JobState,
    version: MapVersion,
    specs: tuple[MapSpec, ...],
    recipe: Recipe | None,
) -> list[str]:
    s = ctx.settings
    task = GenerationTask(
        str(ctx.blobs.root),
        str(ctx.blobs.path(version.sha256)),
        version.sha256,
        s.max_upload_bytes,
        specs,
        s.generation_delay_s,
    )
    job.progress = 0.1
    made = await ctx.executor.run(generate, task, heavy=version.size > s.inline_max_bytes)
    job.progress = 0.8
    await ctx.run(_save, ctx, version, made, specs, recipe)
    ctx.changed()
    return [m.key for m in made]


@dataclass(frozen=True, slots=True)
class Plan:
    """One environment of a request: its latest map, the heights, the two maps' specs."""

    env: Environment
    version: MapVersion
    params: dict[str, Any]
    heights: Heights
    specs: tuple[MapSpec, ...]


def start_generation(
    ctx: Context,
    plan: Plan,
    missing: tuple[MapSpec, ...],
    robot_label: str | None,
    event_type: str = "maps.generated",
) -> JobState:
    """The job making ``missing`` (joined if the same maps are being made already)."""
    env, version, params = plan.env, plan.version, plan.params
    heights = plan.heights.as_dict()
    recipe = None
    if robot_label is not None:
        recipe = Recipe(
            id=keys.recipe_key(env.uid, heights), env_uid=env.uid, robot=robot_label, params=heights
        )

    async def work(job: JobState) -> dict[str, Any]:
        made = await _generate(ctx, job, version, missing, recipe)
        entry = await ctx.run(_entry, ctx, env, version, params, plan.specs, set(made))
        await ctx.events.publish(event_type, _event(env, version, entry))
        return entry

    return ctx.jobs.start("gen:" + "+".join(sorted(s.key for s in missing)), "maps", work)


def _event(env: Environment, version: MapVersion, entry: dict[str, Any]) -> dict[str, Any]:
    return {
        "environment": env.uid,
        "map_version": version.version,
        "maps": {
            k: entry[k]["links"] | {"key": entry[k]["key"], "vda5050": entry[k]["vda5050"]}
            for k in ("localization", "navigation")
            if k in entry
        },
    }
