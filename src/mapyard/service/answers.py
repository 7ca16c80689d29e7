"""Answering map requests, the legacy RoboEarth call, and regenerating after a new 3D map."""

from __future__ import annotations

import asyncio
from typing import Any

from sqlalchemy import select

from mapyard.errors import ExtractionError
from mapyard.extraction import map_parameters
from mapyard.service import keys
from mapyard.service.catalog import NotFound, latest_version
from mapyard.service.context import Context
from mapyard.service.generation import MapSpec
from mapyard.service.jobs import JobState
from mapyard.service.mapreq import (
    Heights,
    Plan,
    _entry,
    _environments,
    _robot,
    _stored,
    specs_for,
    start_generation,
)
from mapyard.service.schemas import MapRequest
from mapyard.store.db import Environment, MapVersion, Recipe

LEGACY_WAIT_S = 120.0


def _plans(
    ctx: Context, req: MapRequest
) -> tuple[list[Plan], list[dict[str, Any]], str, dict[str, Any]]:
    """Resolve environments, robot and heights; runs in a worker thread."""
    envs = _environments(ctx, req)
    model, laser, label = _robot(ctx, req)
    opts = req.options
    plans, unmapped = [], []
    for env, version in envs:
        if version is None:
            unmapped.append(
                {"environment": {"uid": env.uid, "name": env.name}, "error": "no 3D map yet"}
            )
            continue
        p = map_parameters(
            model,
            laser,
            floor=env.floor,
            clearance=opts.clearance,
            threshold=opts.threshold,
            max_depth=opts.max_depth,
        )
        heights = Heights.of(p)
        params = p.as_dict() | {"robot": model.name, "joint_state": dict(model.joint_state)}
        plans.append(Plan(env, version, params, heights, specs_for(version, heights)))
    robot = {"name": model.name, "laser": laser, "source": label}
    return plans, unmapped, label, robot


async def _finish(ctx: Context, jobs: dict[int, JobState]) -> bool:
    """Wait for ``jobs`` within the sync wait; whether all finished."""
    if not jobs:
        return True
    tasks = {j.task for j in jobs.values() if j.task is not None}
    _, pending = await asyncio.wait(tasks, timeout=ctx.settings.sync_wait_s)
    return not pending


async def answer(ctx: Context, req: MapRequest) -> tuple[int, dict[str, Any]]:
    """(200, maps per environment) or (202, jobs to poll)."""
    plans, unmapped, label, robot = await ctx.run(_plans, ctx, req)
    stored = await ctx.run(_stored, ctx, [s.key for p in plans for s in p.specs])
    jobs: dict[int, JobState] = {}
    for i, plan in enumerate(plans):
        missing = tuple(s for s in plan.specs if s.key not in stored)
        if missing:
            jobs[i] = start_generation(ctx, plan, missing, label)
    if not await _finish(ctx, jobs):
        for job in jobs.values():
            await ctx.jobs.persist(job)
        return 202, _accepted(ctx, plans, jobs)
    for job in jobs.values():
        if job.exception is not None:
            raise job.exception
    results = []
    for i, plan in enumerate(plans):
        made = {s.key for s in plan.specs if s.key not in stored} if i in jobs else set()
        results.append(
            await ctx.run(_entry, ctx, plan.env, plan.version, plan.params, plan.specs, made)
        )
    return 200, {"robot": robot, "results": results + unmapped}


def _accepted(ctx: Context, plans: list[Plan], jobs: dict[int, JobState]) -> dict[str, Any]:
    base = ctx.links.base_url
    return {
        "status": "accepted",
        "message": "the maps are being generated: poll the jobs, or send the request again",
        "jobs": [
            {"environment": plans[i].env.uid, "id": j.id, "url": f"{base}/api/v1/jobs/{j.id}"}
            for i, j in jobs.items()
        ],
    }


def _recipes(ctx: Context, uid: str) -> tuple[Environment, list[Recipe]]:
    with ctx.db.session() as session:
        env = session.get(Environment, uid)
        if env is None:
            raise NotFound(f"no environment {uid!r}")
        return env, list(session.scalars(select(Recipe).where(Recipe.env_uid == uid)))


async def regenerate(ctx: Context, uid: str, version: MapVersion) -> list[str]:
    """Start regenerating, for ``version``, every set of heights asked for ``uid`` before."""
    env, recipes = await ctx.run(_recipes, ctx, uid)
    started = []
    for recipe in recipes:
        heights = Heights(**recipe.params)
        plan = Plan(
            env,
            version,
            recipe.params | {"recipe": recipe.id},
            heights,
            specs_for(version, heights),
        )
        stored = await ctx.run(_stored, ctx, [s.key for s in plan.specs])
        missing = tuple(s for s in plan.specs if s.key not in stored)
        if missing:
            started.append(start_generation(ctx, plan, missing, None, "maps.regenerated").id)
    return started


def _legacy_plan(ctx: Context, uid: str, z_min: float, z_max: float) -> Plan:
    with ctx.db.session() as session:
        env = session.get(Environment, uid)
        version = latest_version(session, uid) if env is not None else None
    if env is None or version is None:
        raise NotFound(f"no environment {uid!r} with a 3D map")
    if z_max < z_min:
        raise ExtractionError(f"z_max {z_max} is below z_min {z_min}")
    heights = Heights(z_min, z_min, z_max, None, keys.default_max_depth())
    loc, nav = specs_for(version, heights)
    spec: MapSpec = loc if z_min == z_max else nav
    params = {"z_min": z_min, "z_max": z_max}
    return Plan(env, version, params, heights, (spec,))


async def legacy(ctx: Context, uid: str, z_min: float, z_max: float) -> list[dict[str, Any]]:
    """RoboEarth's ``3dto2dmap``: the band (or, for ``z_min == z_max``, the slice) as PGM + YAML."""
    plan = await ctx.run(_legacy_plan, ctx, uid, z_min, z_max)
    stored = await ctx.run(_stored, ctx, [plan.specs[0].key])
    if not stored:
        job = start_generation(ctx, plan, plan.specs, None)
        await ctx.jobs.wait(job, LEGACY_WAIT_S)
        if job.exception is not None:
            raise job.exception
    entry = await ctx.run(_entry, ctx, plan.env, plan.version, plan.params, plan.specs, set())
    links = entry[plan.specs[0].kind]["links"]
    return [{"2dmap": {"pgm": links["pgm"], "desc": links["yaml"]}}]
