"""The hot path of map requests, answered before FastAPI when the answer is cached.

Answers made only of stored maps are cached by ``routers.maps`` under the sha256 of the request's
Host header and body, with the store's write count (``Context.generation``) they were made at.
:func:`cached_answer` serves such a request straight from the ASGI scope (the API key checked
against the authenticator's cache) and otherwise replays the body it read to the full app. This
keeps repeated requests for stored maps at the cost of a hash and a lookup.
"""

from __future__ import annotations

import hashlib
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from mapyard.service.context import Context

PATH = "/api/v1/map-requests"
MAX_CACHED_BODY = 1 << 20
Message = MutableMapping[str, Any]


def answer_key(host: bytes, body: bytes) -> bytes:
    return hashlib.sha256(host + body).digest()


def _headers(scope: MutableMapping[str, Any]) -> dict[bytes, bytes]:
    return {k: v for k, v in scope["headers"] if k in (b"host", b"authorization", b"x-api-key")}


def _api_key(headers: dict[bytes, bytes]) -> str | None:
    value = headers.get(b"authorization", b"").decode("latin-1")
    if value.lower().startswith("bearer "):
        return value[7:].strip()
    key = headers.get(b"x-api-key")
    return key.decode("latin-1") if key is not None else None


async def _read_body(receive: Callable[[], Awaitable[Message]]) -> tuple[bytes, list[Message]]:
    """Up to ``MAX_CACHED_BODY`` bytes of the body, and the messages read (for the replay)."""
    messages: list[Message] = []
    size = 0
    while True:
        message = await receive()
        messages.append(message)
        if message["type"] != "http.request":
            break
        size += len(message.get("body", b""))
        if not message.get("more_body") or size > MAX_CACHED_BODY:
            break
    return b"".join(m.get("body", b"") for m in messages), messages


async def cached_answer(
    ctx: Context,
    scope: MutableMapping[str, Any],
    receive: Callable[[], Awaitable[Message]],
    send: Callable[[Message], Awaitable[None]],
    app: Callable[..., Awaitable[None]],
) -> None:
    """Send the cached answer of this map request, or hand it to ``app`` with its body intact."""
    body, messages = await _read_body(receive)
    headers = _headers(scope)
    hit = ctx.answers.get(answer_key(headers.get(b"host", b""), body))
    fresh = hit is not None and hit[0] == ctx.generation
    if fresh and "read" in await ctx.auth.scopes(_api_key(headers)):
        length = str(len(hit[1])).encode()
        start: Message = {"type": "http.response.start", "status": 200}
        start["headers"] = [(b"content-type", b"application/json"), (b"content-length", length)]
        await send(start)
        await send({"type": "http.response.body", "body": hit[1]})
        return

    async def replay() -> Message:
        return messages.pop(0) if messages else await receive()

    await app(scope, replay, send)
