"""Downloads without the rest of the service: the signed blob links on lean apps of their own.

Both apps serve only ``/blobs/<sha256>/<signature>/<name>`` over the blob store of
``settings.data_dir``, with the service's signature check
(:class:`~mapyard.service.blobserve.Links`), strong ETag, ``If-None-Match`` (304) and
``Cache-Control: immutable``. They open neither the metadata database nor the RDF store, so they
run as many worker processes as wanted beside the one service process (whose RDF store allows one
process), e.g. behind a reverse proxy that sends ``/blobs/`` to them. They read the link secret
the service keeps (``link_secret`` or ``data_dir/link.key``), so the links in the service's
answers work unchanged.

- :func:`create_blob_app`: ASGI (uvicorn, granian ``--interface asgi``, hypercorn), the service's
  own :class:`~mapyard.service.blobserve.BlobServer`.
- :func:`create_blob_rsgi_app`: granian's RSGI, the fast one (``bench/serve_downloads.py``): the
  body goes to granian's Rust side in one call, from memory for small files, from the file itself
  (``response_file``) for large ones::

    MAPYARD_DATA_DIR=store granian --interface rsgi --factory --workers 2 \\
        mapyard.web.blobs:create_blob_rsgi_app
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from mapyard.service.blobserve import (
    CACHE_BYTES,
    CACHE_ONE,
    IMMUTABLE,
    PREFIX,
    TYPES,
    BlobServer,
    Links,
    MemoryCache,
)
from mapyard.service.settings import Settings
from mapyard.store.blobs import SHA256, BlobStore

Scope = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[MutableMapping[str, Any]]]
Send = Callable[[MutableMapping[str, Any]], Awaitable[None]]
App = Callable[[Scope, Receive, Send], Awaitable[None]]
RsgiApp = Callable[[Any, Any], Awaitable[None]]

NOT_FOUND = "not found: this server only serves /blobs/<sha256>/<signature>/<name>"
TEXT = "text/plain; charset=utf-8"


def create_blob_app(settings: Settings | None = None) -> App:
    """The ASGI app serving the blob links of the store under ``settings`` (default: env)."""
    settings = settings or Settings()
    blobs = BlobStore(settings.data_dir / "blobs")
    server = BlobServer(blobs, Links(settings.resolved_link_secret(), settings.base_url))
    body = NOT_FOUND.encode()

    async def app(scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "lifespan":
            while (message := await receive())["type"] != "lifespan.shutdown":
                await send({"type": message["type"] + ".complete"})
            await send({"type": "lifespan.shutdown.complete"})
            return
        if scope["type"] != "http":
            return
        if scope["path"].startswith(PREFIX):
            await server(scope, receive, send)
            return
        headers = [(b"content-type", TEXT.encode()), (b"content-length", b"%d" % len(body))]
        await send({"type": "http.response.start", "status": 404, "headers": headers})
        await send({"type": "http.response.body", "body": body})

    return app


class BlobRsgi:
    """The RSGI handler of ``/blobs/...`` (granian): same answers as ``BlobServer``."""

    def __init__(self, blobs: BlobStore, links: Links) -> None:
        self._blobs = blobs
        self._links = links
        self._cache = MemoryCache(CACHE_BYTES)
        self._types = {ext: kind.decode() for ext, kind in TYPES.items()}
        self._immutable = IMMUTABLE.decode()

    async def __call__(self, scope: Any, protocol: Any) -> None:
        if scope.proto != "http":
            return
        if scope.method not in ("GET", "HEAD"):
            protocol.response_str(
                405, [("content-type", TEXT), ("allow", "GET, HEAD")], "blobs are read-only"
            )
            return
        parts = scope.path[len(PREFIX) :].split("/") if scope.path.startswith(PREFIX) else []
        if len(parts) != 3 or not SHA256.match(parts[0]) or not parts[2]:
            protocol.response_str(404, [("content-type", TEXT)], NOT_FOUND)
            return
        sha, signature, name = parts
        if not self._links.verify(sha, signature):
            protocol.response_str(
                404, [("content-type", TEXT)], "no such blob link (bad signature)"
            )
            return
        etag = f'"{sha}"'
        kind = self._types.get(name.rsplit(".", 1)[-1].lower(), "application/octet-stream")
        headers = [("etag", etag), ("cache-control", self._immutable), ("content-type", kind)]
        if etag in scope.headers.get("if-none-match", ""):
            protocol.response_empty(304, headers)
            return
        self._send(scope, protocol, sha, headers)

    def _send(self, scope: Any, protocol: Any, sha: str, headers: list[tuple[str, str]]) -> None:
        data = self._cache.get(sha)
        if data is None:
            path = self._blobs.path(sha)
            try:
                size = path.stat().st_size
            except FileNotFoundError:
                protocol.response_str(404, [("content-type", TEXT)], "blob not found")
                return
            if size > CACHE_ONE:
                if scope.method == "HEAD":
                    protocol.response_empty(200, [*headers, ("content-length", str(size))])
                else:
                    protocol.response_file(200, headers, str(path))
                return
            # Small immutable files: one read per worker, then from memory (a blocking read
            # of at most CACHE_ONE bytes, once).
            data = path.read_bytes()
            self._cache.put(sha, data)
        if scope.method == "HEAD":
            protocol.response_empty(200, [*headers, ("content-length", str(len(data)))])
        else:
            protocol.response_bytes(200, headers, data)


def create_blob_rsgi_app(settings: Settings | None = None) -> RsgiApp:
    """The RSGI app (granian ``--interface rsgi``) serving the blob links of ``settings``' store."""
    settings = settings or Settings()
    blobs = BlobStore(settings.data_dir / "blobs")
    return BlobRsgi(blobs, Links(settings.resolved_link_secret(), settings.base_url))
