"""API keys with scopes (read < write < admin), stored as sha256 digests of their secrets.

A key reads ``myd_<id>_<secret>``; clients send it as ``Authorization: Bearer <key>`` or
``X-API-Key: <key>``. Requests without a key may read when ``anonymous_read`` is set. Verified keys
are remembered for ``CACHE_SECONDS`` so the hot paths do not hit the database; revocation through
this process takes effect at once, elsewhere within that time.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import time
from collections.abc import Awaitable, Callable

from fastapi import HTTPException, Request
from starlette.concurrency import run_in_threadpool

from mapyard.errors import ParameterError
from mapyard.store.db import ApiKey, Database

SCOPES = ("read", "write", "admin")
CACHE_SECONDS = 30.0
PREFIX = "myd"


def _digest(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def implied(scope: str) -> set[str]:
    """The scopes a key with ``scope`` holds (admin holds write and read)."""
    if scope not in SCOPES:
        raise ParameterError(f"scope must be one of {', '.join(SCOPES)}, got {scope!r}")
    return set(SCOPES[: SCOPES.index(scope) + 1])


def create_key(db: Database, scope: str, name: str = "") -> str:
    """Store a new key holding ``scope`` (and the scopes below it); returns the key, shown once."""
    scopes = implied(scope)
    key_id, secret = secrets.token_hex(6), secrets.token_urlsafe(32)
    with db.session() as session:
        session.add(
            ApiKey(
                id=key_id, secret_hash=_digest(secret), scopes=",".join(sorted(scopes)), name=name
            )
        )
    return f"{PREFIX}_{key_id}_{secret}"


def revoke_key(db: Database, key_id: str) -> bool:
    with db.session() as session:
        row = session.get(ApiKey, key_id)
        if row is None:
            return False
        row.revoked = True
        return True


class Authenticator:
    """Checks keys against the database, remembering good ones for a short while."""

    def __init__(self, db: Database, anonymous_read: bool) -> None:
        self._db = db
        self.anonymous_read = anonymous_read
        self._cache: dict[str, tuple[frozenset[str], float]] = {}

    def _lookup(self, key: str) -> frozenset[str]:
        parts = key.split("_", 2)
        if len(parts) != 3 or parts[0] != PREFIX:
            return frozenset()
        with self._db.session() as session:
            row = session.get(ApiKey, parts[1])
            if row is None or row.revoked:
                return frozenset()
            if not hmac.compare_digest(row.secret_hash, _digest(parts[2])):
                return frozenset()
            return frozenset(row.scopes.split(","))

    async def scopes(self, key: str | None) -> frozenset[str]:
        if not key:
            return frozenset({"read"}) if self.anonymous_read else frozenset()
        cached = self._cache.get(key)
        now = time.monotonic()
        if cached is not None and cached[1] > now:
            return cached[0]
        scopes = await run_in_threadpool(self._lookup, key)
        if len(self._cache) > 10000:
            self._cache.clear()
        self._cache[key] = (scopes, now + CACHE_SECONDS)
        return scopes

    def forget(self) -> None:
        self._cache.clear()


def request_key(request: Request) -> str | None:
    header = request.headers.get("authorization", "")
    if header.lower().startswith("bearer "):
        return header[7:].strip()
    return request.headers.get("x-api-key")


def require(scope: str) -> Callable[[Request], Awaitable[None]]:
    """A FastAPI dependency refusing requests whose key lacks ``scope`` (401 or 403)."""

    async def check(request: Request) -> None:
        key = request_key(request)
        scopes = await request.app.state.ctx.auth.scopes(key)
        if scope in scopes:
            return
        if not key or not scopes:
            raise HTTPException(
                401,
                "an API key is needed (Authorization: Bearer <key>; make one with "
                "'mapyard admin create-key')"
                if not key
                else "unknown or revoked API key",
                headers={"WWW-Authenticate": "Bearer"},
            )
        raise HTTPException(403, f"this API key lacks the {scope!r} scope")

    return check
