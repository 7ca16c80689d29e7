"""SIGKILL in the middle of an upload and of a generation; the restarted store is consistent."""

from __future__ import annotations

import threading
import time

import httpx
import pytest

from mapyard.octree import encode_bt
from mapyard.service.client import MapyardClient
from mapyard.sim.sample import sample_environment, sample_robot_urdf
from tests.service.conftest import blob_files, temporary_files

pytestmark = [pytest.mark.service, pytest.mark.slow]


def _wait(predicate, timeout: float = 30.0) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def test_kill_during_upload(make_server):  # type: ignore[no-untyped-def]
    server = make_server()
    with server.client() as c:
        c.post("/api/v1/environments", json={"uid": "room", "name": "Room"})
    before = blob_files(server)
    data = encode_bt(sample_environment(0.05))

    def slow_chunks():  # type: ignore[no-untyped-def]
        for i in range(0, len(data), 1000):
            yield data[i : i + 1000]
            time.sleep(0.01)

    def upload() -> None:
        try:
            with server.client() as c:
                c.post("/api/v1/environments/room/maps", content=slow_chunks())
        except httpx.HTTPError:
            pass  # the server dies under it

    thread = threading.Thread(target=upload, daemon=True)
    thread.start()
    _wait(lambda: any(p.stat().st_size > 2000 for p in temporary_files(server)))
    server.kill()
    assert temporary_files(server), "the upload was in progress"
    server.start()
    assert temporary_files(server) == []
    assert blob_files(server) == before
    with server.client() as c:
        assert c.get("/api/v1/environments/room/maps").json()["items"] == []
        health = c.get("/api/v1/health").json()
        assert health["recovery"]["temporary_files"] >= 1
        r = c.post("/api/v1/environments/room/maps", content=data)
        assert r.status_code == 201 and r.json()["version"] == 1
    thread.join(5)


@pytest.mark.parametrize("executor", ["thread", "process"])
def test_kill_during_generation(make_server, executor):  # type: ignore[no-untyped-def]
    server = make_server(
        executor=executor, inline_max_bytes=0, generation_delay_s=8, sync_wait_s=0.3
    )
    with server.client() as c:
        c.post("/api/v1/environments", json={"uid": "room", "name": "Room"})
        c.post("/api/v1/environments/room/maps", content=encode_bt(sample_environment(0.1)))
        urdf = sample_robot_urdf().encode()
        c.post("/api/v1/robots", files={"file": ("y.urdf", urdf)}, data={"id": "yardbot"})
        before = blob_files(server)
        body = {"environment": "room", "robot": "yardbot"}
        r = c.post("/api/v1/map-requests", json=body)
        assert r.status_code == 202, r.text
        (job,) = r.json()["jobs"]
        assert c.get(f"/api/v1/jobs/{job['id']}").json()["status"] == "running"
        _wait(lambda: len(blob_files(server) - before) >= 8)  # both maps' files are written
    server.kill()
    server.env.pop("MAPYARD_GENERATION_DELAY_S")
    server.start()
    with server.client() as c:
        assert blob_files(server) == before, "files of uncommitted maps are collected"
        status = c.get(f"/api/v1/jobs/{job['id']}").json()
        assert status["status"] == "failed" and "interrupted" in status["error"]
        count = "SELECT (COUNT(?m) AS ?n) WHERE { ?m a roboearth:OccupancyGridMap }"
        n = c.post("/api/v1/sparql", json={"query": count}).json()["results"]["bindings"][0]
        assert n["n"]["value"] == "0"
    with MapyardClient(server.url, server.key) as client:  # polls the job if it answers 202
        again = client.map_request(**body)
        assert again["results"][0]["navigation"]["map_version"] == 1
        link = again["results"][0]["navigation"]["links"]["pgm"]
        assert client.http.get(link).content.startswith(b"P5")
