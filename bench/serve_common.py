"""Shared parts of the service benchmarks (``serve_downloads.py``, ``serve_requests.py``).

A seeded store in a temporary folder, the map service started on it (``mapyard serve``, or uvicorn
or granian with 2 workers through ``create_app`` as a factory), ``wrk`` runs and the parsing of
their reports. Every process is started here and stopped here by its own pid; all traffic goes to
127.0.0.1.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
HOST = "127.0.0.1"
FACTORY = "mapyard.service.app:create_app"


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind((HOST, 0))
        return int(sock.getsockname()[1])


def admin_key(data_dir: Path) -> str:
    """A new admin key in the store under ``data_dir`` (created and migrated if new)."""
    from mapyard.service.auth import create_key
    from mapyard.service.settings import Settings
    from mapyard.store.db import Database
    from mapyard.store.migrate import upgrade

    data_dir.mkdir(parents=True, exist_ok=True)
    db = Database(Settings(data_dir=data_dir).resolved_database_url)
    try:
        upgrade(db.engine)
        return create_key(db, "admin", "benchmark")
    finally:
        db.close()


@dataclass
class Service:
    """One server process (its workers are its children): started and stopped by pid."""

    name: str
    cmd: list[str]
    env: dict[str, str]
    port: int
    log: Path
    proc: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}"

    def start(self, ready_path: str = "/api/v1/health", timeout: float = 120.0) -> Service:
        with self.log.open("ab") as out:
            self.proc = subprocess.Popen(
                self.cmd, cwd=ROOT, env={**os.environ, **self.env}, stdout=out, stderr=out
            )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"{self.name} exited: {self.log.read_text()[-2000:]}")
            try:
                if httpx.get(self.url + ready_path, timeout=1).status_code < 500:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        self.stop()
        raise RuntimeError(f"{self.name} did not start: {self.log.read_text()[-2000:]}")

    def stop(self) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)


def service_env(data_dir: Path, port: int) -> dict[str, str]:
    # Threads, not a process pool: the benchmarks measure serving, and a pool per worker would
    # only add idle processes competing for the two cores.
    return {
        "MAPYARD_DATA_DIR": str(data_dir),
        "MAPYARD_PORT": str(port),
        "MAPYARD_EXECUTOR": "thread",
    }


def mapyard_serve(data_dir: Path, log: Path) -> Service:
    """``mapyard serve`` as shipped: one uvicorn process."""
    port = free_port()
    cmd = [sys.executable, "-m", "mapyard", "serve", "--data-dir", str(data_dir)]
    cmd += ["--port", str(port), "--executor", "thread"]
    return Service("mapyard serve (1 process)", cmd, {}, port, log)


BLOB_FACTORY = "mapyard.web.blobs:create_blob_app"


def uvicorn_workers(data_dir: Path, log: Path, workers: int = 2, factory: str = FACTORY) -> Service:
    port = free_port()
    cmd = [sys.executable, "-m", "uvicorn", "--factory", factory, "--host", HOST]
    cmd += ["--port", str(port), "--workers", str(workers), "--no-access-log"]
    cmd += ["--log-level", "warning", "--loop", "uvloop", "--http", "httptools"]
    what = "blob app (ASGI)" if factory == BLOB_FACTORY else "service"
    name = f"{what} on uvicorn ({workers} workers)"
    return Service(name, cmd, service_env(data_dir, port), port, log)


BLOB_RSGI_FACTORY = "mapyard.web.blobs:create_blob_rsgi_app"


def granian_workers(
    data_dir: Path,
    log: Path,
    workers: int = 2,
    factory: str = FACTORY,
    *,
    interface: str = "asgi",
    static: bool = False,
) -> Service:
    """granian with ``factory``; ``static``: also granian's own static route over the blobs."""
    port = free_port()
    cmd = [sys.executable, "-m", "granian", "--interface", interface, "--factory", factory]
    cmd += ["--host", HOST, "--port", str(port), "--workers", str(workers), "--no-ws"]
    cmd += ["--loop", "uvloop", "--http", "1", "--log-level", "warning", "--no-access-log"]
    what = "service" if factory == FACTORY else f"blob app ({interface.upper()})"
    if static:
        blobs = str(data_dir / "blobs")
        cmd += ["--static-path-route", "/static-blobs", "--static-path-mount", blobs]
        what = "granian's static route"
    name = f"{what} on granian ({workers} workers)"
    return Service(name, cmd, service_env(data_dir, port), port, log)


def have_granian() -> bool:
    try:
        import granian  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class Dataset:
    name: str
    map_path: Path
    robot_path: Path
    robot_id: str
    laser: str


def dataset(work: Path) -> Dataset:
    """geb079 with the PR2 where ``../shared/data`` is, else mapyard's sample room and robot."""
    bt, pr2 = DATA / "octomap" / "geb079.bt", DATA / "robots" / "pr2.urdf"
    if bt.exists() and pr2.exists():
        return Dataset("geb079", bt, pr2, "pr2", "base_laser_link")
    from mapyard.octree import write_octree
    from mapyard.sim.sample import sample_environment, sample_robot_urdf

    map_path, robot_path = work / "sample_room.bt", work / "yardbot.urdf"
    write_octree(sample_environment(0.05), map_path)
    robot_path.write_text(sample_robot_urdf())
    return Dataset("sample", map_path, robot_path, "yardbot", "base_laser_link")


def seed(data_dir: Path, data: Dataset, log: Path) -> tuple[str, dict[str, Any]]:
    """Store the dataset's map and robot and make its maps once; returns (key, answer entry)."""
    key = admin_key(data_dir)
    server = mapyard_serve(data_dir, log).start()
    try:
        headers = {"authorization": f"Bearer {key}"}
        with httpx.Client(base_url=server.url, headers=headers, timeout=120) as c:
            r = c.post("/api/v1/environments", json={"uid": data.name, "name": data.name})
            r.raise_for_status()
            r = c.post(
                f"/api/v1/environments/{data.name}/maps",
                params={"filename": data.map_path.name},
                content=data.map_path.read_bytes(),
            )
            r.raise_for_status()
            files = {"file": (data.robot_path.name, data.robot_path.read_bytes())}
            c.post("/api/v1/robots", files=files, data={"id": data.robot_id}).raise_for_status()
            body = {"environment": data.name, "robot": data.robot_id, "laser": data.laser}
            r = c.post("/api/v1/map-requests", json=body)
            r.raise_for_status()
            return key, r.json()["results"][0]
    finally:
        server.stop()


@dataclass
class WrkResult:
    requests_per_s: float
    transfer_per_s: str
    latency_ms: dict[str, float]
    requests: int
    errors: dict[str, int] = field(default_factory=dict)
    raw: str = ""

    @property
    def error_count(self) -> int:
        return sum(self.errors.values())


_UNITS = {"us": 1e-3, "ms": 1.0, "s": 1e3, "m": 60e3}


def _ms(text: str) -> float:
    value, unit = re.fullmatch(r"([\d.]+)(us|ms|s|m)", text.strip()).groups()  # type: ignore[union-attr]
    return float(value) * _UNITS[unit]


def parse_wrk(out: str) -> WrkResult:
    latency = {m[0]: _ms(m[1]) for m in re.findall(r"^\s+(50|75|90|99)%\s+(\S+)", out, re.M)}
    errors: dict[str, int] = {}
    socket_errors = re.search(
        r"Socket errors: connect (\d+), read (\d+), write (\d+), timeout (\d+)", out
    )
    if socket_errors:
        for name, value in zip(
            ("connect", "read", "write", "timeout"), socket_errors.groups(), strict=True
        ):
            errors[name] = int(value)
    non_2xx = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    if non_2xx:
        errors["non_2xx"] = int(non_2xx.group(1))
    return WrkResult(
        requests_per_s=float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1)),  # type: ignore[union-attr]
        transfer_per_s=re.search(r"Transfer/sec:\s+(\S+)", out).group(1),  # type: ignore[union-attr]
        latency_ms=latency,
        requests=int(re.search(r"(\d+) requests in", out).group(1)),  # type: ignore[union-attr]
        errors=errors,
        raw=out,
    )


def wrk(
    url: str,
    *,
    duration_s: float,
    connections: int = 64,
    threads: int = 2,
    script: Path | None = None,
    headers: dict[str, str] | None = None,
) -> WrkResult:
    """One bounded wrk run against ``url`` (127.0.0.1 only)."""
    if not url.startswith(f"http://{HOST}:"):
        raise ValueError(f"benchmarks load only {HOST}, not {url}")
    cmd = ["wrk", "-t", str(threads), "-c", str(connections), "-d", f"{duration_s:g}s"]
    cmd += ["--latency", "--timeout", "5s"]
    for name, value in (headers or {}).items():
        cmd += ["-H", f"{name}: {value}"]
    if script is not None:
        cmd += ["-s", str(script)]
    out = subprocess.run(
        [*cmd, url], capture_output=True, text=True, timeout=duration_s + 60, check=True
    ).stdout
    return parse_wrk(out)


def need_tools(*names: str) -> None:
    missing = [n for n in names if shutil.which(n) is None]
    if missing:
        sys.exit(f"missing {', '.join(missing)}: apt-get install -y {' '.join(missing)}")


def cpu_note() -> str:
    return f"{os.cpu_count()} cores, shared by the load generator and the servers"
