"""The lean download apps (``mapyard.web.blobs``): the service's answers to its signed links.

The ASGI app is driven in-process; the RSGI app through a recording stand-in for granian's
protocol object, and once for real in a granian process beside the test server.
"""

from __future__ import annotations

import asyncio
import hashlib
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Coroutine
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import httpx
import pytest

from mapyard.service.blobserve import CACHE_ONE, Links
from mapyard.service.settings import Settings
from mapyard.store.blobs import BlobStore
from mapyard.web.blobs import create_blob_app, create_blob_rsgi_app
from tests.conftest import need
from tests.service.conftest import ROOT, Server

SECRET = "a test secret that signs the links"
PGM = b"P5\n2 1\n255\n\x00\xfe"
T = TypeVar("T")


@pytest.fixture
def store(tmp_path: Path) -> tuple[Settings, Links, dict[str, str]]:
    """A blob store with a small PGM and a file too large for the memory cache."""
    settings = Settings(data_dir=tmp_path, link_secret=SECRET)
    blobs = BlobStore(tmp_path / "blobs")
    links = Links(SECRET.encode(), settings.base_url)
    small = blobs.put(PGM).sha256
    large = blobs.put(b"\x01" * (CACHE_ONE + 1)).sha256
    return settings, links, {"small": small, "large": large}


def _run(coroutine: Callable[[], Coroutine[Any, Any, T]]) -> T:
    # A thread of its own: Playwright's sync API may hold an event loop in this one.
    with ThreadPoolExecutor(1) as pool:
        return pool.submit(lambda: asyncio.run(coroutine())).result()


def _asgi(app: Any, requests: list[tuple[str, str, dict[str, str]]]) -> list[httpx.Response]:
    async def run() -> list[httpx.Response]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://blobs") as c:
            return [await c.request(m, path, headers=h) for m, path, h in requests]

    return _run(run)


def test_asgi_app_answers_as_the_service(store: tuple[Settings, Links, dict[str, str]]) -> None:
    settings, links, sha = store
    path = links.path(sha["small"], "navigation.pgm")
    forged = path.replace(links.signature(sha["small"]), "0" * 32)
    ok, again, head, bad, other, post = _asgi(
        create_blob_app(settings),
        [
            ("GET", path, {}),
            ("GET", path, {"if-none-match": f'"{sha["small"]}"'}),
            ("HEAD", path, {}),
            ("GET", forged, {}),
            ("GET", "/api/v1/health", {}),
            ("POST", path, {}),
        ],
    )
    assert ok.status_code == 200 and ok.content == PGM
    assert ok.headers["content-type"] == "image/x-portable-graymap"
    assert ok.headers["etag"] == f'"{sha["small"]}"'
    assert "immutable" in ok.headers["cache-control"]
    assert again.status_code == 304
    assert head.status_code == 200 and head.content == b""
    assert (bad.status_code, other.status_code, post.status_code) == (404, 404, 405)


@dataclass
class Scope:
    path: str
    method: str = "GET"
    headers: dict[str, str] = field(default_factory=dict)
    proto: str = "http"


class Protocol:
    """Records the one response an RSGI handler gives."""

    def __init__(self) -> None:
        self.status = 0
        self.headers: dict[str, str] = {}
        self.body: bytes | None = None
        self.file: str | None = None

    def _start(self, status: int, headers: list[tuple[str, str]]) -> None:
        assert self.status == 0, "two responses"
        self.status, self.headers = status, dict(headers)

    def response_empty(self, status: int, headers: list[tuple[str, str]]) -> None:
        self._start(status, headers)
        self.body = b""

    def response_str(self, status: int, headers: list[tuple[str, str]], body: str) -> None:
        self._start(status, headers)
        self.body = body.encode()

    def response_bytes(self, status: int, headers: list[tuple[str, str]], body: bytes) -> None:
        self._start(status, headers)
        self.body = body

    def response_file(self, status: int, headers: list[tuple[str, str]], file: str) -> None:
        self._start(status, headers)
        self.file = file


def _rsgi(app: Any, scope: Scope) -> Protocol:
    protocol = Protocol()
    _run(lambda: app(scope, protocol))
    return protocol


def test_rsgi_app_answers_as_the_service(store: tuple[Settings, Links, dict[str, str]]) -> None:
    settings, links, sha = store
    app = create_blob_rsgi_app(settings)
    path = links.path(sha["small"], "navigation.pgm")
    for _ in range(2):  # from the file, then from memory
        ok = _rsgi(app, Scope(path))
        assert (ok.status, ok.body) == (200, PGM)
        assert ok.headers["content-type"] == "image/x-portable-graymap"
        assert ok.headers["etag"] == f'"{sha["small"]}"'
    etag = {"if-none-match": f'"{sha["small"]}"'}
    assert _rsgi(app, Scope(path, headers=etag)).status == 304
    head = _rsgi(app, Scope(path, method="HEAD"))
    assert (head.status, head.body, head.headers["content-length"]) == (200, b"", str(len(PGM)))
    forged = path.replace(links.signature(sha["small"]), "f" * 32)
    assert _rsgi(app, Scope(forged)).status == 404
    assert _rsgi(app, Scope("/blobs/not-a-digest/x/y")).status == 404
    assert _rsgi(app, Scope("/elsewhere")).status == 404
    assert _rsgi(app, Scope(path, method="DELETE")).status == 405
    large = _rsgi(app, Scope(links.path(sha["large"], "big.json")))
    assert large.status == 200 and large.body is None
    assert large.file is not None
    assert hashlib.sha256(Path(large.file).read_bytes()).hexdigest() == sha["large"]


@pytest.mark.service
def test_granian_serves_the_links_of_a_running_service(web_server: Server) -> None:
    try:
        import granian  # noqa: F401
    except ImportError:
        need("granian is not installed (pip install -e '.[dev]')")
    from mapyard.sim.sample import sample_robot_urdf

    with web_server.client() as c:
        files = {"file": ("blobbot.urdf", sample_robot_urdf("blobbot").encode())}
        robot = c.post("/api/v1/robots", files=files, data={"id": "blobbot"}).json()
        expected = c.get(robot["srdl"]).content
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    cmd = [sys.executable, "-m", "granian", "--interface", "rsgi", "--factory"]
    cmd += ["--host", "127.0.0.1", "--port", str(port), "--workers", "1", "--no-ws"]
    cmd += ["mapyard.web.blobs:create_blob_rsgi_app"]
    env = {**os.environ, "MAPYARD_DATA_DIR": str(web_server.data_dir)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
    try:
        url = f"http://127.0.0.1:{port}" + httpx.URL(robot["srdl"]).path
        deadline = time.monotonic() + 60
        while True:
            try:
                r = httpx.get(url, timeout=2)
                break
            except httpx.HTTPError:
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise
                time.sleep(0.2)
        assert r.status_code == 200 and r.content == expected
        assert r.headers["cache-control"] == "public, max-age=31536000, immutable"
    finally:
        proc.terminate()
        proc.wait(15)
