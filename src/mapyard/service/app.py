"""The FastAPI application: ``create_app(settings)``.

Routes live in ``routers/`` (one module per resource); the store is opened, migrated and recovered
when the app is created; background work (webhook delivery, warming the executor) starts with the
ASGI lifespan. ``/blobs/...`` (signed, immutable downloads) is answered before FastAPI's routing by
:class:`~mapyard.service.blobserve.BlobServer`. OpenAPI docs are at ``/docs``.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import AsyncIterator
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from mapyard import __version__
from mapyard.errors import MapyardError
from mapyard.service import fastpath
from mapyard.service.blobserve import PREFIX
from mapyard.service.catalog import Conflict, NotFound
from mapyard.service.context import Context, build_context
from mapyard.service.describe import sync_descriptions
from mapyard.service.generation import warm_up
from mapyard.service.jobs import Executor
from mapyard.service.routers import environments, events, maps, robots, sparql
from mapyard.service.settings import Settings
from mapyard.service.sparql import QueryRefused, QueryTimeout
from mapyard.store.blobs import BlobTooLarge

log = logging.getLogger("mapyard.service")

STATUS: list[tuple[type[Exception], int]] = [
    (NotFound, 404),
    (Conflict, 409),
    (BlobTooLarge, 413),
    (QueryRefused, 400),
    (QueryTimeout, 503),
    (MapyardError, 422),
    (ValueError, 422),
]

DESCRIPTION = """Robot-specific 2D maps from shared 3D maps (the RoboEarth map service).

Authenticate with `Authorization: Bearer <API key>` (`mapyard admin create-key`). Downloads are
signed immutable links `/blobs/<sha256>/<signature>/<name>` found in the answers; they need no key.
"""


class MapyardApp(FastAPI):
    """FastAPI, with the blob route answered before routing and middleware."""

    ctx: Context

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            if scope["path"].startswith(PREFIX):
                await self.ctx.blob_server(scope, receive, send)
                return
            if scope["path"] == fastpath.PATH and scope["method"] == "POST":
                await fastpath.cached_answer(self.ctx, scope, receive, send, super().__call__)
                return
        await super().__call__(scope, receive, send)


def _handler(status: int) -> Any:
    async def handle(_request: Request, exc: Exception) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=status)

    return handle


@contextlib.asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    ctx: Context = app.state.ctx
    await ctx.run(sync_descriptions, ctx)
    ctx.events.start()
    warming = [
        asyncio.create_task(ctx.executor.run(warm_up)),
        asyncio.create_task(ctx.executor.run(warm_up, heavy=True)),
    ]
    try:
        yield
    finally:
        for task in warming:
            task.cancel()
        await ctx.events.stop()
        ctx.executor.close()
        ctx.rdf.flush()
        ctx.db.close()


def create_app(settings: Settings | None = None, *, executor: Executor | None = None) -> MapyardApp:
    """The map service over the store that ``settings`` names (opened, migrated, recovered)."""
    settings = settings or Settings()
    ctx = build_context(settings, executor)
    app = MapyardApp(
        title="mapyard map service",
        version=__version__,
        description=DESCRIPTION,
        lifespan=_lifespan,
    )
    app.ctx = ctx
    app.state.ctx = ctx
    for kind, status in STATUS:
        app.add_exception_handler(kind, _handler(status))
    for module in (environments, robots, maps, sparql, events):
        app.include_router(module.router)

    @app.get("/api/v1/health", tags=["system"])
    async def health() -> dict[str, Any]:
        report = ctx.recovery
        return {
            "status": "ok",
            "version": __version__,
            "database": ctx.db.engine.dialect.name,
            "recovery": None if report is None else report.__dict__,
        }

    return app
