"""Change notification: events persisted in the database, pushed as SSE and signed webhooks.

Every event gets a sequence number and a unique id (uuid4) and is committed together with one
delivery row per matching webhook, so none is lost when the server stops: the dispatcher picks up
pending deliveries at the next start. Deliveries are POSTed as JSON with the headers
``X-Mapyard-Event-Id``, ``X-Mapyard-Event-Type`` and ``X-Mapyard-Signature: t=<unix time>,v1=<hex>``
where ``v1 = HMAC-SHA256(secret, "<t>.<body>")``; a receiver checks it, and that ``t`` is recent,
and deduplicates by event id. Failures (non-2xx, timeouts) are retried after ``backoff * 2**n``
seconds, up to ``max_attempts`` tries; the body stays byte-identical across tries.

The SSE stream (``GET /api/v1/events``) sends ``id: <seq>`` so that ``Last-Event-ID`` resumes it.
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime as dt
import hashlib
import hmac
import json
import logging
import time
import uuid
from collections.abc import AsyncIterator, Awaitable, Callable
from typing import Any

import httpx
from sqlalchemy import select

from mapyard.store.db import Database, Delivery, Event, Webhook, utcnow

log = logging.getLogger("mapyard.events")
HEARTBEAT_S = 15.0
REPLAY_LIMIT = 1000


def event_body(row: Event) -> bytes:
    """The JSON of an event, identical every time it is sent."""
    doc = {
        "id": row.id,
        "seq": row.seq,
        "type": row.type,
        "created_at": row.created_at.isoformat(),
        "data": row.data,
    }
    return json.dumps(doc, sort_keys=True, separators=(",", ":")).encode()


def signature(secret: str, timestamp: int, body: bytes) -> str:
    """The ``X-Mapyard-Signature`` value of ``body`` sent at ``timestamp``."""
    mac = hmac.new(secret.encode(), f"{timestamp}.".encode() + body, hashlib.sha256).hexdigest()
    return f"t={timestamp},v1={mac}"


def _wants(hook: Webhook, kind: str) -> bool:
    return "*" in hook.events or kind in hook.events


class EventBus:
    """Publishes events; feeds SSE subscribers; delivers webhooks in the background."""

    def __init__(
        self,
        db: Database,
        run_sync: Callable[..., Awaitable[Any]],
        *,
        max_attempts: int,
        backoff_s: float,
        timeout_s: float,
    ) -> None:
        self._db = db
        self._run_sync = run_sync
        self._max_attempts = max_attempts
        self._backoff = backoff_s
        self._timeout = timeout_s
        self._subscribers: set[asyncio.Queue[tuple[int, bytes]]] = set()
        self._wake = asyncio.Event()
        self._task: asyncio.Task[None] | None = None

    def _insert(self, kind: str, data: dict[str, Any]) -> tuple[int, bytes, int]:
        with self._db.session() as session:
            row = Event(id=str(uuid.uuid4()), type=kind, data=data, created_at=utcnow())
            session.add(row)
            session.flush()
            hooks = [h for h in session.scalars(select(Webhook)) if _wants(h, kind)]
            for hook in hooks:
                session.add(Delivery(event_seq=row.seq, webhook_id=hook.id))
            return row.seq, event_body(row), len(hooks)

    async def publish(self, kind: str, data: dict[str, Any]) -> None:
        seq, body, hooks = await self._run_sync(self._insert, kind, data)
        for queue in list(self._subscribers):
            with contextlib.suppress(asyncio.QueueFull):
                queue.put_nowait((seq, body))
        if hooks:
            self._wake.set()

    def _replay(self, after: int) -> list[tuple[int, bytes]]:
        with self._db.session() as session:
            rows = session.scalars(
                select(Event).where(Event.seq > after).order_by(Event.seq).limit(REPLAY_LIMIT)
            )
            return [(row.seq, event_body(row)) for row in rows]

    async def stream(self, last_seq: int | None) -> AsyncIterator[bytes]:
        """SSE frames: events after ``last_seq`` (if given) from the database, then live ones."""
        queue: asyncio.Queue[tuple[int, bytes]] = asyncio.Queue(maxsize=1000)
        self._subscribers.add(queue)
        try:
            yield b": mapyard events\nretry: 2000\n\n"
            sent = -1
            if last_seq is not None:
                for seq, body in await self._run_sync(self._replay, last_seq):
                    sent = seq
                    yield _frame(seq, body)
            while True:
                try:
                    seq, body = await asyncio.wait_for(queue.get(), HEARTBEAT_S)
                except TimeoutError:
                    yield b": keep-alive\n\n"
                    continue
                if seq > sent:
                    yield _frame(seq, body)
        finally:
            self._subscribers.discard(queue)

    # --- webhooks ---------------------------------------------------------------------------
    def start(self) -> None:
        self._task = asyncio.create_task(self._dispatch_forever())

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task

    def _due(self) -> tuple[list[tuple[int, str, str, bytes]], float]:
        now = utcnow()
        with self._db.session() as session:
            rows = session.execute(
                select(Delivery, Webhook, Event)
                .join(Webhook, Delivery.webhook_id == Webhook.id)
                .join(Event, Delivery.event_seq == Event.seq)
                .where(Delivery.status == "pending")
                .order_by(Delivery.next_attempt_at)
                .limit(50)
            ).all()
        due, wait = [], 5.0
        for delivery, hook, event in rows:
            at = delivery.next_attempt_at
            at = at if at.tzinfo else at.replace(tzinfo=dt.UTC)
            if at <= now:
                due.append((delivery.id, hook.url, hook.secret, event_body(event)))
            else:
                wait = min(wait, (at - now).total_seconds())
        return due, wait

    def _record(self, delivery_id: int, error: str | None) -> None:
        with self._db.session() as session:
            row = session.get(Delivery, delivery_id)
            if row is None:
                return
            row.attempts += 1
            if error is None:
                row.status, row.last_error = "delivered", None
                return
            row.last_error = error[:2000]
            if row.attempts >= self._max_attempts:
                row.status = "failed"
            else:
                delay = self._backoff * 2 ** (row.attempts - 1)
                row.next_attempt_at = utcnow() + dt.timedelta(seconds=delay)

    async def _send(self, client: httpx.AsyncClient, item: tuple[int, str, str, bytes]) -> None:
        delivery_id, url, secret, body = item
        event = json.loads(body)
        headers = {
            "content-type": "application/json",
            "x-mapyard-event-id": event["id"],
            "x-mapyard-event-type": event["type"],
            "x-mapyard-signature": signature(secret, int(time.time()), body),
        }
        error: str | None = None
        try:
            response = await client.post(url, content=body, headers=headers)
            if not 200 <= response.status_code < 300:
                error = f"HTTP {response.status_code}"
        except httpx.HTTPError as exc:
            error = f"{type(exc).__name__}: {exc}"
        await self._run_sync(self._record, delivery_id, error)

    async def _dispatch_forever(self) -> None:
        async with httpx.AsyncClient(timeout=self._timeout, follow_redirects=False) as client:
            while True:
                try:
                    due, wait = await self._run_sync(self._due)
                    await asyncio.gather(*(self._send(client, item) for item in due))
                except Exception:  # keep dispatching whatever one round did
                    log.exception("webhook dispatch round failed")
                    due, wait = [], 1.0
                if due:
                    continue
                self._wake.clear()
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._wake.wait(), timeout=max(wait, 0.05))


def _frame(seq: int, body: bytes) -> bytes:
    kind = json.loads(body)["type"]
    return f"id: {seq}\nevent: {kind}\n".encode() + b"data: " + body + b"\n\n"
