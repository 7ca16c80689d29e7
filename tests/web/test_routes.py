"""The routes the pages are served by, without a browser: shells, headers, assets, mounting."""

from __future__ import annotations

import asyncio
import re
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest
import xstatic.pkg.leaflet as leaflet
from fastapi import FastAPI

from mapyard.service.settings import Settings
from mapyard.web import create_web_app, mount_web
from tests.service.conftest import Server

PAGES = ["/", "/environments/sample-room", "/robots", "/robots/yardbot", "/request"]


@pytest.mark.service
@pytest.mark.parametrize("path", PAGES)
def test_pages_are_served_without_a_key_and_load_only_local_assets(
    web_server: Server, path: str
) -> None:
    with web_server.client(key=None) as c:
        r = c.get(path)
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/html")
        assert "default-src 'self'" in r.headers["content-security-policy"]
        assert r.headers["referrer-policy"] == "no-referrer"
        assets = re.findall(r'(?:src|href)="([^"]+)"', r.text)
        local = [a for a in assets if a.startswith(("/", "#")) and not a.startswith("//")]
        assert assets and local == assets, assets
        for asset in assets:
            if asset.startswith("/static/"):
                assert c.get(asset).status_code == 200, asset


@pytest.mark.service
def test_leaflet_is_served_from_the_package(web_server: Server) -> None:
    with web_server.client(key=None) as c:
        for name in ("leaflet.js", "leaflet.css"):
            r = c.get(f"/static/leaflet/{name}")
            assert r.status_code == 200
            assert r.content == (Path(leaflet.BASE_DIR) / name).read_bytes()


@pytest.mark.service
def test_the_id_in_the_path_is_checked_and_escaped(web_server: Server) -> None:
    with web_server.client(key=None) as c:
        assert c.get("/environments/..%2F..%2Fetc").status_code == 404
        assert c.get("/robots/%3Cscript%3E").status_code == 404
        page = c.get("/environments/a.b-c_1")
        assert 'data-id="a.b-c_1"' in page.text


def test_mounting_twice_adds_nothing() -> None:
    app = FastAPI()
    mount_web(app)
    routes = len(app.routes)
    mount_web(app)
    assert len(app.routes) == routes

    async def fetch() -> dict[str, int]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://web") as c:
            paths = [*PAGES, "/static/leaflet/leaflet.js", "/static/common.js"]
            return {p: (await c.get(p)).status_code for p in paths}

    # In a thread of its own: Playwright's sync API keeps an event loop running in this one.
    with ThreadPoolExecutor(1) as pool:
        statuses = pool.submit(lambda: asyncio.run(fetch())).result()
    assert set(statuses.values()) == {200}, statuses


def test_the_web_app_factory_serves_pages_and_the_api(tmp_path: Path) -> None:
    app = create_web_app(Settings(data_dir=tmp_path, executor="thread"))

    async def fetch() -> dict[str, int]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://web") as c:
            paths = ["/", "/request", "/api/v1/health", "/api/v1/environments"]
            return {p: (await c.get(p)).status_code for p in paths}

    try:
        with ThreadPoolExecutor(1) as pool:
            statuses = pool.submit(lambda: asyncio.run(fetch())).result()
    finally:
        app.ctx.executor.close()
        app.ctx.db.close()
    # Reads need a key on this store: the API refuses, the pages (shells) do not.
    assert statuses == {
        "/": 200,
        "/request": 200,
        "/api/v1/health": 200,
        "/api/v1/environments": 401,
    }
