"""Real server processes for the service tests: ``python -m mapyard serve`` on 127.0.0.1.

Each server gets its own data folder and, for PostgreSQL, its own schema in the ``test`` database
(dropped at the end). PostgreSQL tests skip with a reason when it is unreachable (fail in CI).
"""

from __future__ import annotations

import os
import secrets
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.conftest import need

PG_ADMIN = os.environ.get("MAPYARD_TEST_PG", "postgresql://postgres@127.0.0.1:5432/test")
ROOT = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class Server:
    """One ``mapyard serve`` process; restartable on the same store."""

    def __init__(self, data_dir: Path, database_url: str | None, env: dict[str, str]) -> None:
        self.data_dir = data_dir
        self.database_url = database_url
        self.env = env
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen[bytes] | None = None
        self.key = self._create_key("admin")
        self.log = data_dir.parent / f"{data_dir.name}.log"

    def _create_key(self, scope: str) -> str:
        from mapyard.service.auth import create_key
        from mapyard.service.settings import Settings
        from mapyard.store.db import Database
        from mapyard.store.migrate import upgrade

        settings = Settings(data_dir=self.data_dir, database_url=self.database_url)
        self.data_dir.mkdir(parents=True, exist_ok=True)
        db = Database(settings.resolved_database_url)
        try:
            upgrade(db.engine)
            return create_key(db, scope, f"test {scope}")
        finally:
            db.close()

    def key_for(self, scope: str) -> str:
        return self._create_key(scope)

    def start(self, timeout: float = 90.0) -> Server:
        cmd = [sys.executable, "-m", "mapyard", "serve", "--data-dir", str(self.data_dir)]
        cmd += ["--port", str(self.port)]
        if self.database_url:
            cmd += ["--database-url", self.database_url]
        env = {**os.environ, **self.env}
        with self.log.open("ab") as log:
            self.proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=log)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited: {self.log.read_text()[-3000:]}")
            try:
                if httpx.get(self.url + "/api/v1/health", timeout=1).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        raise RuntimeError(f"server did not start: {self.log.read_text()[-3000:]}")

    def client(self, key: str | None = "admin", timeout: float = 60.0) -> httpx.Client:
        headers = {"authorization": f"Bearer {self.key if key == 'admin' else key}"} if key else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=timeout)

    def kill(self) -> None:
        """SIGKILL: no cleanup at all."""
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)


def _pg_schema() -> tuple[str, str]:
    try:
        import psycopg

        with psycopg.connect(PG_ADMIN, connect_timeout=3, autocommit=True) as conn:
            schema = f"mapyard_test_{secrets.token_hex(4)}"
            conn.execute(f'CREATE SCHEMA "{schema}"')
    except Exception as exc:  # unreachable server, missing driver: skip (fail in CI)
        need(f"PostgreSQL at {PG_ADMIN} is not reachable: {exc}")
    base = PG_ADMIN.replace("postgresql://", "postgresql+psycopg://", 1)
    return schema, f"{base}?options=-csearch_path%3D{schema}"


def _drop_schema(schema: str) -> None:
    import psycopg

    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE')


@pytest.fixture(params=["sqlite", "postgresql"], scope="module")
def backend(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture(scope="module")
def make_server(backend: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[object]:
    """``make_server(**env)``: a started server with its own store on ``backend``."""
    servers: list[Server] = []
    schemas: list[str] = []

    def make(**settings: object) -> Server:
        url = None
        if backend == "postgresql":
            schema, url = _pg_schema()
            schemas.append(schema)
        env = {"MAPYARD_EXECUTOR": "thread", "MAPYARD_SYNC_WAIT_S": "20"}
        env |= {f"MAPYARD_{k.upper()}": str(v) for k, v in settings.items()}
        server = Server(tmp_path_factory.mktemp(f"store-{backend}"), url, env)
        servers.append(server)
        return server.start()

    yield make
    for server in servers:
        server.stop()
    for schema in schemas:
        _drop_schema(schema)


@pytest.fixture(scope="module")
def server(make_server: object) -> Server:
    """A server shared by a module's tests (thread executor, generous sync wait)."""
    return make_server()  # type: ignore[operator,no-any-return]


def blob_files(server: Server) -> set[str]:
    """Names of the blob files in the server's store (temporary ones apart)."""
    root = server.data_dir / "blobs"
    return {p.name for p in root.glob("??/??/*") if p.is_file()}


def temporary_files(server: Server) -> list[Path]:
    return list((server.data_dir / "blobs" / "tmp").iterdir())
