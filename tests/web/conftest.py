"""Browser tests of the web pages: Playwright driving Debian's Chromium against a real server.

The server is a ``python -m mapyard serve`` process on 127.0.0.1 with its own temporary store
(``tests.service.conftest.Server``), and reads need an API key, so the pages' key field is used.
Each test gets a fresh browser profile; every request the browser makes is recorded and must stay
on the server's origin. Screenshots go to ``test-artifacts/web/`` (git-ignored).
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import data_file, need
from tests.service.conftest import ROOT, Server

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
ARTIFACTS = ROOT / "test-artifacts" / "web"
VIEWPORT = {"width": 1280, "height": 900}


@pytest.fixture(scope="session")
def web_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """One server for the web tests: SQLite store, thread executor, keys needed for reads."""
    env = {"MAPYARD_EXECUTOR": "thread", "MAPYARD_SYNC_WAIT_S": "30"}
    server = Server(tmp_path_factory.mktemp("web-store"), None, env)
    server.start()
    yield server
    server.stop()


@pytest.fixture(scope="session")
def playwright() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        need("playwright is not installed (pip install -e '.[dev]')")
    if not CHROMIUM.exists():
        need(f"Debian's Chromium is not at {CHROMIUM} (apt-get install chromium)")
    with sync_playwright() as p:
        yield p


@dataclass
class Browser:
    """A fresh Chromium profile, with the requests and script errors of its pages."""

    context: Any
    server: Server
    requests: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)

    def open(self, path: str, key: str | None = "admin") -> Any:
        """A new page at ``path``, the API key (``admin``: the server's) saved beforehand."""
        page = self.context.new_page()
        page.on("pageerror", lambda exc: self.errors.append(f"{path}: {exc}"))
        page.on("console", lambda m: self._console(path, m))
        if key is not None:
            value = self.server.key if key == "admin" else key
            page.goto(self.server.url + "/static/favicon.svg")
            page.evaluate("k => localStorage.setItem('mapyard.apiKey', k)", value)
        page.goto(self.server.url + path)
        return page

    def _console(self, path: str, message: Any) -> None:
        # Chromium logs every refused fetch ("Failed to load resource: 401"); pages handle those.
        if message.type == "error" and "Failed to load resource" not in message.text:
            self.errors.append(f"{path}: console: {message.text}")


@pytest.fixture
def browser(playwright: Any, web_server: Server, tmp_path: Path) -> Iterator[Browser]:
    context = playwright.chromium.launch_persistent_context(
        str(tmp_path / "profile"),
        executable_path=str(CHROMIUM),
        args=CHROMIUM_ARGS,
        headless=True,
        viewport=VIEWPORT,
    )
    context.set_default_timeout(60_000)
    b = Browser(context, web_server)
    context.on("request", lambda r: b.requests.append(r.url))
    try:
        yield b
    finally:
        context.close()
    outside = [u for u in b.requests if not u.startswith((web_server.url + "/", "data:", "blob:"))]
    assert not outside, f"the pages fetched from outside the server: {outside}"
    assert not b.errors, f"script errors: {b.errors}"


def screenshot(page: Any, name: str) -> Path:
    """A full-page screenshot as ``test-artifacts/web/<name>.png``."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path


@dataclass(frozen=True)
class Dataset:
    """An environment's 3D map and a robot to go with it."""

    name: str
    env_name: str
    map_path: Path
    robot_path: Path
    robot_id: str
    laser: str


def _sample(folder: Path) -> Dataset:
    from mapyard.octree import write_octree
    from mapyard.sim.sample import sample_environment, sample_robot_urdf

    map_path, robot_path = folder / "sample_room.bt", folder / "yardbot.urdf"
    write_octree(sample_environment(0.05), map_path)
    robot_path.write_text(sample_robot_urdf())
    return Dataset("sample", "Sample room", map_path, robot_path, "yardbot", "base_laser_link")


@pytest.fixture(
    scope="module",
    params=["sample", pytest.param("geb079", marks=pytest.mark.realdata)],
)
def dataset(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Dataset:
    if request.param == "sample":
        return _sample(tmp_path_factory.mktemp("sample"))
    folder = tmp_path_factory.mktemp("geb079")
    bt = shutil.copy(data_file("octomap/geb079.bt"), folder / "geb079.bt")
    urdf = shutil.copy(data_file("robots/pr2.urdf"), folder / "pr2.urdf")
    return Dataset("geb079", "Freiburg 079", Path(bt), Path(urdf), "pr2", "base_laser_link")


@pytest.fixture(scope="module")
def stocked(web_server: Server, dataset: Dataset) -> Dataset:
    """The dataset's environment (UID = its name) with its map, and its robot, made via the API."""
    with web_server.client() as c:
        if c.get(f"/api/v1/environments/{dataset.name}").status_code == 404:
            env = {"uid": dataset.name, "name": dataset.env_name, "floor": 0.0}
            assert c.post("/api/v1/environments", json=env).status_code == 201
            r = c.post(
                f"/api/v1/environments/{dataset.name}/maps",
                params={"filename": dataset.map_path.name},
                content=dataset.map_path.read_bytes(),
            )
            assert r.status_code == 201, r.text
        if c.get(f"/api/v1/robots/{dataset.robot_id}").status_code == 404:
            files = {"file": (dataset.robot_path.name, dataset.robot_path.read_bytes())}
            r = c.post("/api/v1/robots", files=files, data={"id": dataset.robot_id})
            assert r.status_code == 201, r.text
    return dataset
