"""``/api/v1/robots``: upload URDF, xacro (with a mesh archive) or SRDL; list, get, SRDL, delete."""

from __future__ import annotations

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response
from starlette.datastructures import UploadFile

from mapyard.errors import ParameterError
from mapyard.service import robot_catalog
from mapyard.service.routers.deps import READ, WRITE, context, json_response, limited, page
from mapyard.service.views import robot_view

router = APIRouter(prefix="/api/v1/robots", tags=["robots"])
MULTIPART = {
    "requestBody": {
        "required": True,
        "content": {
            "multipart/form-data": {
                "schema": {
                    "type": "object",
                    "required": ["file"],
                    "properties": {
                        "file": {"type": "string", "format": "binary"},
                        "meshes": {"type": "string", "format": "binary"},
                        "id": {"type": "string"},
                    },
                }
            },
            "application/xml": {"schema": {"type": "string"}},
        },
    }
}


async def _parts(request: Request, limit: int) -> tuple[bytes, str, bytes | None, str | None]:
    body = limited(request, limit)
    if not request.headers.get("content-type", "").startswith("multipart/form-data"):
        return await body.body(), request.query_params.get("filename", "robot.urdf"), None, None
    async with body.form(max_files=2, max_fields=8) as form:
        file, meshes, rid = form.get("file"), form.get("meshes"), form.get("id")
        if not isinstance(file, UploadFile):
            raise ParameterError("the form needs a 'file' part holding the URDF, xacro or SRDL")
        data = await file.read()
        mesh_data = await meshes.read() if isinstance(meshes, UploadFile) else None
        return data, file.filename or "robot.urdf", mesh_data, rid if isinstance(rid, str) else None


@router.post("", status_code=201, dependencies=WRITE, openapi_extra=MULTIPART)
async def create_robot(request: Request, id: str | None = Query(default=None)) -> Response:
    """Upload a robot: multipart ``file`` (+ optional ``meshes`` zip/tar, ``id``), or raw XML."""
    ctx = context(request)
    data, filename, meshes, form_id = await _parts(request, ctx.settings.max_upload_bytes)
    view = await robot_catalog.create_robot(ctx, data, filename, meshes, form_id or id)
    return json_response(view, 201)


@router.get("", dependencies=READ)
async def list_robots(
    request: Request, limit: int = 50, offset: int = 0, name: str | None = None
) -> Response:
    ctx = context(request)
    limit, offset = page(limit, offset)
    return json_response(await ctx.run(robot_catalog.list_robots, ctx, limit, offset, name))


@router.get("/{robot_id}", dependencies=READ)
async def get_robot(robot_id: str, request: Request) -> Response:
    """Laser links, height band, footprint (as ``mapyard robot``), links to source and SRDL."""
    ctx = context(request)
    return json_response(
        robot_view(await ctx.run(robot_catalog.get_robot, ctx, robot_id), ctx.links)
    )


@router.get("/{robot_id}/srdl", dependencies=READ)
async def robot_srdl(robot_id: str, request: Request) -> Response:
    ctx = context(request)
    data = await ctx.run(robot_catalog.robot_srdl, ctx, robot_id)
    return Response(data, media_type="application/rdf+xml")


@router.delete("/{robot_id}", status_code=204, dependencies=WRITE)
async def delete_robot(robot_id: str, request: Request) -> Response:
    ctx = context(request)
    await ctx.run(robot_catalog.delete_robot, ctx, robot_id)
    return Response(status_code=204)
