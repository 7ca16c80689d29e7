"""Slow generations answer 202 with a job, run once for identical requests, stall nothing else."""

from __future__ import annotations

import concurrent.futures
import time

import pytest

from mapyard.octree import encode_bt
from mapyard.sim.sample import sample_environment, sample_robot_urdf

pytestmark = pytest.mark.service


def test_slow_generation_single_flight(make_server):  # type: ignore[no-untyped-def]
    server = make_server(generation_delay_s=2, sync_wait_s=0.2)
    with server.client() as c:
        c.post("/api/v1/environments", json={"uid": "room", "name": "Room"})
        c.post("/api/v1/environments/room/maps", content=encode_bt(sample_environment(0.1)))
        urdf = sample_robot_urdf().encode()
        c.post("/api/v1/robots", files={"file": ("y.urdf", urdf)}, data={"id": "yardbot"})
    body = {"environment": "room", "robot": "yardbot"}

    def ask(_: int) -> tuple[int, dict[str, object]]:
        with server.client() as c:
            r = c.post("/api/v1/map-requests", json=body)
            return r.status_code, r.json()

    with concurrent.futures.ThreadPoolExecutor(6) as pool:
        answers = list(pool.map(ask, range(6)))
        with server.client() as c:
            t0 = time.perf_counter()
            assert c.get("/api/v1/environments").status_code == 200
            assert time.perf_counter() - t0 < 1.0, "a slow generation stalls other requests"
    assert {status for status, _ in answers} == {202}
    job_ids = {a["jobs"][0]["id"] for _, a in answers}  # type: ignore[index]
    assert len(job_ids) == 1, "identical requests generate once"
    (job_id,) = job_ids
    with server.client() as c:
        deadline = time.monotonic() + 30
        while (job := c.get(f"/api/v1/jobs/{job_id}").json())["status"] == "running":
            assert time.monotonic() < deadline
            time.sleep(0.1)
        assert job["status"] == "done" and job["progress"] == 1.0
        assert job["result"]["navigation"]["source"] == "generated"
        r = c.post("/api/v1/map-requests", json=body)
        assert r.status_code == 200
        assert r.json()["results"][0]["navigation"]["key"] == job["result"]["navigation"]["key"]
        assert c.get("/api/v1/jobs/nope").status_code == 404
