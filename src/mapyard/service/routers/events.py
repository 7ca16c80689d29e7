"""Change notification: the SSE stream and webhook subscriptions."""

from __future__ import annotations

import secrets

from fastapi import APIRouter, Header, HTTPException, Request
from fastapi.responses import Response, StreamingResponse
from sqlalchemy import select

from mapyard.service.context import Context
from mapyard.service.routers.deps import READ, WRITE, context, json_response
from mapyard.service.schemas import WebhookCreate
from mapyard.store.db import Webhook

router = APIRouter(prefix="/api/v1", tags=["events"])


@router.get("/events", dependencies=READ)
async def events(
    request: Request, after: int | None = None, last_event_id: str | None = Header(default=None)
) -> StreamingResponse:
    """Server-sent events (``map.created``, ``maps.generated``, ``maps.regenerated``, ...).

    ``Last-Event-ID`` (or ``?after=SEQ``) replays the events after that sequence number first.
    """
    ctx = context(request)
    last = (
        after
        if after is not None
        else (int(last_event_id) if last_event_id and last_event_id.isdigit() else None)
    )
    headers = {"cache-control": "no-cache", "x-accel-buffering": "no"}
    return StreamingResponse(
        ctx.events.stream(last), media_type="text/event-stream", headers=headers
    )


def _create(ctx: Context, body: WebhookCreate) -> dict[str, object]:
    hook = Webhook(
        id=secrets.token_hex(8),
        url=body.url,
        secret=body.secret or secrets.token_urlsafe(32),
        events=list(body.events),
    )
    with ctx.db.session() as session:
        session.add(hook)
    return {"id": hook.id, "url": hook.url, "events": hook.events, "secret": hook.secret}


def _list(ctx: Context) -> list[dict[str, object]]:
    with ctx.db.session() as session:
        hooks = session.scalars(select(Webhook).order_by(Webhook.created_at)).all()
    return [{"id": h.id, "url": h.url, "events": h.events} for h in hooks]


def _delete(ctx: Context, hook_id: str) -> bool:
    with ctx.db.session() as session:
        hook = session.get(Webhook, hook_id)
        if hook is None:
            return False
        session.delete(hook)
        return True


@router.post("/webhooks", status_code=201, dependencies=WRITE)
async def create_webhook(body: WebhookCreate, request: Request) -> Response:
    """Subscribe ``url``; the answer holds the HMAC secret (shown here only)."""
    ctx = context(request)
    return json_response(await ctx.run(_create, ctx, body), 201)


@router.get("/webhooks", dependencies=WRITE)
async def list_webhooks(request: Request) -> Response:
    ctx = context(request)
    return json_response({"items": await ctx.run(_list, ctx)})


@router.delete("/webhooks/{hook_id}", status_code=204, dependencies=WRITE)
async def delete_webhook(hook_id: str, request: Request) -> Response:
    ctx = context(request)
    if not await ctx.run(_delete, ctx, hook_id):
        raise HTTPException(404, f"no webhook {hook_id!r}")
    return Response(status_code=204)
