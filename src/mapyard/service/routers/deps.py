"""Shared pieces of the routers: the context, scope checks, JSON answers, bounded bodies."""

from __future__ import annotations

import json
from typing import Any

from fastapi import Depends, Request
from fastapi.responses import Response

from mapyard.service.auth import require
from mapyard.service.context import Context
from mapyard.store.blobs import BlobTooLarge

READ = [Depends(require("read"))]
WRITE = [Depends(require("write"))]
ADMIN = [Depends(require("admin"))]


def context(request: Request) -> Context:
    ctx: Context = request.app.state.ctx
    return ctx


def json_response(doc: Any, status: int = 200) -> Response:
    body = json.dumps(doc, separators=(",", ":")).encode()
    return Response(body, status_code=status, media_type="application/json")


def check_length(request: Request, limit: int) -> None:
    """Refuse a body whose declared length is over ``limit`` before reading any of it."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise BlobTooLarge(
            f"upload of {declared} bytes is larger than the limit of {limit} bytes "
            "(raise MAPYARD_MAX_UPLOAD_BYTES if the file is genuine)"
        )


def limited(request: Request, limit: int) -> Request:
    """The same request, raising :class:`BlobTooLarge` once its body passes ``limit`` bytes."""
    check_length(request, limit)
    receive = request.receive
    seen = 0

    async def counting() -> Any:
        nonlocal seen
        message = await receive()
        if message["type"] == "http.request":
            seen += len(message.get("body", b""))
            if seen > limit:
                raise BlobTooLarge(f"upload is larger than the limit of {limit} bytes")
        return message

    return Request(request.scope, counting)


def page(limit: int, offset: int) -> tuple[int, int]:
    return max(1, min(limit, 500)), max(0, offset)
