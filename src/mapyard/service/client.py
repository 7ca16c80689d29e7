"""A small Python client of the map service (over httpx).

::

    client = MapyardClient("http://127.0.0.1:8000", api_key="myd_...")
    env = client.create_environment("geb079", name="Freiburg 079", floor=0.0)
    client.upload_map("geb079", "geb079.bt")
    robot = client.add_robot("pr2.urdf", robot_id="pr2")
    answer = client.map_request(environment="geb079", robot="pr2", laser="base_laser_link")
    client.download(answer["results"][0]["navigation"]["links"]["yaml"], "maps/")
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx


class ServiceError(RuntimeError):
    """The service answered with an error status; ``status`` and the service's ``detail``."""

    def __init__(self, status: int, detail: Any) -> None:
        super().__init__(f"HTTP {status}: {detail}")
        self.status = status
        self.detail = detail


class MapyardClient:
    """Calls of the map service's REST API; every method returns the decoded JSON answer."""

    def __init__(self, base_url: str, api_key: str | None = None, *, timeout: float = 60.0):
        headers = {"authorization": f"Bearer {api_key}"} if api_key else {}
        self.base_url = base_url.rstrip("/")
        self.http = httpx.Client(base_url=self.base_url, headers=headers, timeout=timeout)

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> MapyardClient:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def _check(self, response: httpx.Response, decode: bool = True) -> Any:
        if response.status_code >= 400:
            try:
                detail = response.json().get("detail")
            except ValueError:
                detail = response.text
            raise ServiceError(response.status_code, detail)
        if response.status_code == 204 or not response.content or not decode:
            return None
        return response.json()

    def get(self, path: str, **params: Any) -> Any:
        return self._check(self.http.get(path, params=params or None))

    def health(self) -> Any:
        return self.get("/api/v1/health")

    def create_environment(
        self,
        uid: str | None,
        *,
        name: str,
        description: str = "",
        floor: float = 0.0,
        semantic: str | Path | None = None,
    ) -> Any:
        body: dict[str, Any] = {"name": name, "description": description, "floor": floor}
        if uid:
            body["uid"] = uid
        if semantic is not None:
            body["semantic_owl"] = Path(semantic).read_text(encoding="utf-8")
        return self._check(self.http.post("/api/v1/environments", json=body))

    def list_environments(self, **filters: Any) -> Any:
        return self.get("/api/v1/environments", **filters)

    def delete_environment(self, uid: str) -> None:
        self._check(self.http.delete(f"/api/v1/environments/{uid}"))

    def upload_map(self, uid: str, path: str | Path) -> Any:
        p = Path(path)
        with p.open("rb") as handle:
            response = self.http.post(
                f"/api/v1/environments/{uid}/maps",
                params={"filename": p.name},
                content=handle,
                headers={"content-type": "application/octet-stream"},
            )
        return self._check(response)

    def add_robot(
        self, path: str | Path, *, meshes: str | Path | None = None, robot_id: str | None = None
    ) -> Any:
        p = Path(path)
        files: dict[str, Any] = {"file": (p.name, p.read_bytes())}
        if meshes is not None:
            files["meshes"] = (Path(meshes).name, Path(meshes).read_bytes())
        data = {"id": robot_id} if robot_id else None
        return self._check(self.http.post("/api/v1/robots", files=files, data=data))

    def map_request(self, *, wait: bool = True, poll_s: float = 0.2, **request: Any) -> Any:
        """POST a map request (keys as in the API); on 202 polls the jobs when ``wait``."""
        body = {k: v for k, v in request.items() if v is not None}
        response = self.http.post("/api/v1/map-requests", json=body)
        answer = self._check(response)
        if response.status_code != 202 or not wait:
            return answer
        for job in answer["jobs"]:
            self.wait_job(job["id"], poll_s)
        return self._check(self.http.post("/api/v1/map-requests", json=body))

    def wait_job(self, job_id: str, poll_s: float = 0.2, timeout_s: float = 600.0) -> Any:
        deadline = time.monotonic() + timeout_s
        while True:
            job = self.get(f"/api/v1/jobs/{job_id}")
            if job["status"] != "running":
                if job["status"] == "failed":
                    raise ServiceError(500, job["error"])
                return job
            if time.monotonic() > deadline:
                raise TimeoutError(f"job {job_id} still running after {timeout_s} s")
            time.sleep(poll_s)

    def sparql(self, query: str) -> Any:
        response = self.http.post("/api/v1/sparql", json={"query": query})
        if response.headers.get("content-type", "").startswith("application/n-triples"):
            self._check(response, decode=False)
            return response.text
        return self._check(response)

    def legacy_3dto2dmap(self, env: str, z_min: float, z_max: float) -> Any:
        body = {"env": env, "z_min": str(z_min), "z_max": str(z_max)}
        return self._check(self.http.post("/api/service/3dto2dmap", json=body))

    def download(self, url: str, folder: str | Path) -> Path:
        """Save a blob link into ``folder`` under the link's file name."""
        target = Path(folder) / url.rsplit("/", 1)[-1]
        target.parent.mkdir(parents=True, exist_ok=True)
        response = self.http.get(url)
        self._check(response, decode=False)
        target.write_bytes(response.content)
        return target

    def events(self, after: int | None = None) -> Iterator[dict[str, Any]]:
        """Follow the SSE stream; yields each event's JSON (forever, until closed)."""
        params = {"after": after} if after is not None else None
        with self.http.stream("GET", "/api/v1/events", params=params, timeout=None) as response:
            if response.status_code >= 400:
                response.read()
                self._check(response, decode=False)
            data: list[str] = []
            for line in response.iter_lines():
                if line.startswith("data:"):
                    data.append(line[5:].strip())
                elif not line and data:
                    yield json.loads("\n".join(data))
                    data = []
