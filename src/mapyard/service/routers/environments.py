"""``/api/v1/environments``: environments, their 3D map versions and their 2D maps."""

from __future__ import annotations

from fastapi import APIRouter, Query, Request
from fastapi.responses import RedirectResponse, Response

from mapyard.service import answers, catalog
from mapyard.service.routers.deps import READ, WRITE, check_length, context, json_response, page
from mapyard.service.schemas import EnvironmentCreate
from mapyard.service.views import version_view

router = APIRouter(prefix="/api/v1/environments", tags=["environments"])


@router.post("", status_code=201, dependencies=WRITE)
async def create_environment(body: EnvironmentCreate, request: Request) -> Response:
    """Create an environment; ``semantic_owl`` (OWL/RDF-XML) goes into the RDF store."""
    ctx = context(request)
    view = await ctx.run(catalog.create_environment, ctx, body.model_dump())
    await ctx.events.publish("environment.created", {"uid": view["uid"], "name": view["name"]})
    return json_response(view, 201)


@router.get("", dependencies=READ)
async def list_environments(
    request: Request,
    limit: int = 50,
    offset: int = 0,
    name: str | None = Query(default=None, max_length=200, description="substring of the name"),
    has_map: bool | None = Query(default=None, description="only those with (or without) maps"),
) -> Response:
    ctx = context(request)
    limit, offset = page(limit, offset)
    return json_response(
        await ctx.run(catalog.list_environments, ctx, limit, offset, name, has_map)
    )


@router.get("/{uid}", dependencies=READ)
async def get_environment(uid: str, request: Request) -> Response:
    ctx = context(request)
    return json_response(await ctx.run(catalog.get_environment, ctx, uid))


@router.delete("/{uid}", status_code=204, dependencies=WRITE)
async def delete_environment(uid: str, request: Request) -> Response:
    ctx = context(request)
    await ctx.run(catalog.delete_environment, ctx, uid)
    await ctx.events.publish("environment.deleted", {"uid": uid})
    return Response(status_code=204)


@router.get("/{uid}/semantic", dependencies=READ)
async def semantic_description(uid: str, request: Request) -> Response:
    ctx = context(request)
    data = await ctx.run(catalog.semantic_description, ctx, uid)
    return Response(data, media_type="application/rdf+xml")


@router.post(
    "/{uid}/maps",
    status_code=201,
    dependencies=WRITE,
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/octet-stream": {"schema": {"type": "string", "format": "binary"}}
            },
        }
    },
)
async def upload_map(
    uid: str,
    request: Request,
    filename: str | None = Query(default=None, max_length=255, description="e.g. geb079.bt"),
) -> Response:
    """Upload a 3D map (``.bt``/``.ot``, gzip too) as the raw body: a new immutable version."""
    ctx = context(request)
    check_length(request, ctx.settings.max_upload_bytes)
    row, view = await catalog.upload_map(ctx, uid, request.stream(), filename)
    view["regeneration_jobs"] = await answers.regenerate(ctx, uid, row)
    return json_response(view, 201)


@router.get("/{uid}/maps", dependencies=READ)
async def list_maps(uid: str, request: Request) -> Response:
    ctx = context(request)
    return json_response({"items": await ctx.run(catalog.list_versions, ctx, uid)})


@router.get("/{uid}/maps/{version}", dependencies=READ)
async def get_map(uid: str, version: str, request: Request) -> Response:
    """A map version (or ``latest``): sha256, statistics, download link, VDA 5050 fields."""
    ctx = context(request)
    row = await ctx.run(catalog.get_version, ctx, uid, version)
    return json_response(version_view(row, ctx.links))


@router.get("/{uid}/maps/{version}/file", dependencies=READ)
async def download_map(uid: str, version: str, request: Request) -> Response:
    """Redirects to the immutable signed link of the file."""
    ctx = context(request)
    row = await ctx.run(catalog.get_version, ctx, uid, version)
    return RedirectResponse(version_view(row, ctx.links)["download"], status_code=307)
