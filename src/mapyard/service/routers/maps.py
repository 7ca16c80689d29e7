"""Map requests (the paper's query), jobs, stored 2D maps, and RoboEarth's legacy call."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response

from mapyard.errors import ParameterError
from mapyard.service import answers, catalog
from mapyard.service.fastpath import answer_key
from mapyard.service.routers.deps import READ, context, json_response
from mapyard.service.schemas import LegacyRequest, MapRequest

router = APIRouter(tags=["maps"])


@router.post("/api/v1/map-requests", dependencies=READ)
async def map_request(req: MapRequest, request: Request) -> Response:
    """The maps of the selected environments made for the robot (200), or jobs to poll (202).

    Answers made only of stored maps are kept in memory until anything stored changes, so
    repeated requests cost a hash and a lookup.
    """
    ctx = context(request)
    key = answer_key(request.headers.get("host", "").encode(), await request.body())
    generation = ctx.generation
    hit = ctx.answers.get(key)
    if hit is not None and hit[0] == generation:
        return Response(hit[1], media_type="application/json")
    status, doc = await answers.answer(ctx, req)
    response = json_response(doc, status)
    if status == 200:
        ctx.answers.put(key, (generation, response.body))
    return response


@router.get("/api/v1/jobs/{job_id}", dependencies=READ, tags=["jobs"])
async def get_job(job_id: str, request: Request) -> Response:
    """Status (running, done, failed), progress 0..1, and the result or the error."""
    ctx = context(request)
    job = await ctx.run(ctx.jobs.get, job_id)
    if job is None:
        raise HTTPException(404, f"no job {job_id!r}")
    return json_response(job)


@router.get("/api/v1/maps2d/{key}", dependencies=READ)
async def get_map2d(key: str, request: Request) -> Response:
    """A stored 2D map: size, origin, the heights it was made for, links, VDA 5050 fields."""
    ctx = context(request)
    return json_response(await ctx.run(catalog.get_map2d, ctx, key))


@router.post("/api/service/3dto2dmap", dependencies=READ, tags=["legacy"])
async def roboearth_3dto2dmap(body: LegacyRequest, request: Request) -> Response:
    """RoboEarth's call: ``{"env", "z_min", "z_max"}`` -> ``[{"2dmap": {"pgm", "desc"}}]``."""
    ctx = context(request)
    try:
        z_min, z_max = body.heights()
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    return json_response(await answers.legacy(ctx, body.env, z_min, z_max))
