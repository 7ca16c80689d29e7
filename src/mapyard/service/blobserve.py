"""Serving stored files fast: signed, immutable, content-addressed links on a raw ASGI route.

A link reads ``/blobs/<sha256>/<signature>/<name>``: the signature is an HMAC-SHA256 of the digest
under the service's link secret, so links are capabilities that cannot be guessed from a file's
content and need no database lookup; ``name`` only sets the download's file name and content type.
Responses carry the digest as a strong ETag and ``Cache-Control: immutable``; ``If-None-Match``
answers 304. Small files are kept in memory (an LRU bounded in bytes). The route bypasses FastAPI's
routing and middleware (:class:`BlobServer` is called first by the app), because map downloads are
the service's hottest path.
"""

from __future__ import annotations

import hashlib
import hmac
import threading
from collections import OrderedDict
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

import anyio

from mapyard.store.blobs import SHA256, BlobStore

Scope = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[MutableMapping[str, Any]]]
Send = Callable[[MutableMapping[str, Any]], Awaitable[None]]

PREFIX = "/blobs/"
CACHE_BYTES = 64 * 1024 * 1024
CACHE_ONE = 2 * 1024 * 1024
CHUNK = 1 << 20
TYPES = {
    "pgm": b"image/x-portable-graymap",
    "png": b"image/png",
    "yaml": b"application/yaml",
    "json": b"application/json",
    "owl": b"application/rdf+xml",
    "urdf": b"application/xml",
    "xacro": b"application/xml",
}
IMMUTABLE = b"public, max-age=31536000, immutable"


class Links:
    """Signed links to blobs."""

    def __init__(self, secret: bytes, base_url: str) -> None:
        self._secret = secret
        self.base_url = base_url.rstrip("/")

    def signature(self, sha: str) -> str:
        return hmac.new(self._secret, sha.encode(), hashlib.sha256).hexdigest()[:32]

    def path(self, sha: str, name: str) -> str:
        return f"{PREFIX}{sha}/{self.signature(sha)}/{name}"

    def url(self, sha: str, name: str) -> str:
        return self.base_url + self.path(sha, name)

    def verify(self, sha: str, signature: str) -> bool:
        return hmac.compare_digest(self.signature(sha), signature)


class MemoryCache:
    """Small immutable blobs by digest, bounded in bytes, least recently used out first."""

    def __init__(self, capacity: int) -> None:
        self._capacity = capacity
        self._size = 0
        self._items: OrderedDict[str, bytes] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, sha: str) -> bytes | None:
        with self._lock:
            data = self._items.get(sha)
            if data is not None:
                self._items.move_to_end(sha)
            return data

    def put(self, sha: str, data: bytes) -> None:
        with self._lock:
            if sha in self._items:
                return
            self._items[sha] = data
            self._size += len(data)
            while self._size > self._capacity:
                _, old = self._items.popitem(last=False)
                self._size -= len(old)


async def _plain(send: Send, status: int, text: str, extra: list[tuple[bytes, bytes]]) -> None:
    body = text.encode()
    headers = [(b"content-type", b"text/plain; charset=utf-8"), *extra]
    headers.append((b"content-length", str(len(body)).encode()))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


class BlobServer:
    """The raw ASGI handler of ``/blobs/...``."""

    def __init__(self, blobs: BlobStore, links: Links) -> None:
        self._blobs = blobs
        self._links = links
        self._cache = MemoryCache(CACHE_BYTES)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        parts = scope["path"][len(PREFIX) :].split("/")
        if scope["method"] not in ("GET", "HEAD"):
            return await _plain(send, 405, "blobs are read-only", [(b"allow", b"GET, HEAD")])
        if len(parts) != 3 or not SHA256.match(parts[0]) or not parts[2]:
            return await _plain(send, 404, "no such blob link", [])
        sha, signature, name = parts
        if not self._links.verify(sha, signature):
            return await _plain(send, 404, "no such blob link (bad signature)", [])
        etag = f'"{sha}"'.encode()
        headers = [
            (b"etag", etag),
            (b"cache-control", IMMUTABLE),
            (
                b"content-type",
                TYPES.get(name.rsplit(".", 1)[-1].lower(), b"application/octet-stream"),
            ),
        ]
        for key, value in scope["headers"]:
            if key == b"if-none-match" and etag in value:
                await send({"type": "http.response.start", "status": 304, "headers": headers})
                return await send({"type": "http.response.body", "body": b""})
        await self._send_blob(scope, send, sha, headers)

    async def _send_blob(
        self, scope: Scope, send: Send, sha: str, headers: list[tuple[bytes, bytes]]
    ) -> None:
        data = self._cache.get(sha)
        path = self._blobs.path(sha)
        if data is None:
            try:
                size = path.stat().st_size
            except FileNotFoundError:
                return await _plain(send, 404, "blob not found", [])
            if size > CACHE_ONE:
                return await self._stream(scope, send, path, size, headers)
            data = await anyio.to_thread.run_sync(path.read_bytes)
            self._cache.put(sha, data)
        headers.append((b"content-length", str(len(data)).encode()))
        await send({"type": "http.response.start", "status": 200, "headers": headers})
        body = b"" if scope["method"] == "HEAD" else data
        await send({"type": "http.response.body", "body": body})

    async def _stream(
        self, scope: Scope, send: Send, path: Any, size: int, headers: list[tuple[bytes, bytes]]
    ) -> None:
        headers.append((b"content-length", str(size).encode()))
        await send({"type": "http.response.start", "status": 200, "headers": headers})
        if scope["method"] == "HEAD":
            return await send({"type": "http.response.body", "body": b""})
        handle = await anyio.to_thread.run_sync(path.open, "rb")
        try:
            while True:
                chunk = await anyio.to_thread.run_sync(handle.read, CHUNK)
                more = len(chunk) == CHUNK
                await send({"type": "http.response.body", "body": chunk, "more_body": more})
                if not more:
                    break
        finally:
            handle.close()
