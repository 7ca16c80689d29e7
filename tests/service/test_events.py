"""Change notification: a new 3D map version regenerates robots' maps; SSE and signed webhooks."""

from __future__ import annotations

import hashlib
import hmac
import json
import threading
import time
from collections import defaultdict
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import httpx
import pytest

from mapyard.octree import encode_bt
from mapyard.sim.sample import sample_environment, sample_robot_urdf

pytestmark = pytest.mark.service


class Receiver:
    """A webhook endpoint that fails the first ``failures`` deliveries of every event."""

    def __init__(self, failures: int) -> None:
        self.failures = failures
        self.calls: dict[str, list[tuple[dict[str, str], bytes]]] = defaultdict(list)
        receiver = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                body = self.rfile.read(int(self.headers["content-length"]))
                event_id = self.headers["x-mapyard-event-id"]
                receiver.calls[event_id].append((dict(self.headers), body))
                ok = len(receiver.calls[event_id]) > receiver.failures
                self.send_response(200 if ok else 500)
                self.send_header("content-length", "0")
                self.end_headers()

            def log_message(self, *args: object) -> None:
                pass

        self.http = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.http.server_address[1]}/hook"
        threading.Thread(target=self.http.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.http.shutdown()
        self.http.server_close()


def verify(secret: str, headers: dict[str, str], body: bytes) -> bool:
    fields = dict(part.split("=", 1) for part in headers["x-mapyard-signature"].split(","))
    mac = hmac.new(secret.encode(), fields["t"].encode() + b"." + body, hashlib.sha256)
    return hmac.compare_digest(mac.hexdigest(), fields["v1"])


def sse_events(url: str, key: str, stop: threading.Event, out: list[dict[str, object]]) -> None:
    headers = {"authorization": f"Bearer {key}"}
    with httpx.stream("GET", url + "/api/v1/events?after=0", headers=headers, timeout=None) as r:
        data: list[str] = []
        for line in r.iter_lines():
            if line.startswith("data:"):
                data.append(line[5:].strip())
            elif not line and data:
                out.append(json.loads("".join(data)))
                data = []
            if stop.is_set():
                return


def wait_for(predicate, timeout: float = 30.0) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def test_new_version_regenerates_and_notifies(make_server):  # type: ignore[no-untyped-def]
    server = make_server(webhook_backoff_s=0.2)
    receiver = Receiver(failures=2)
    try:
        with server.client() as c:
            hook = c.post("/api/v1/webhooks", json={"url": receiver.url, "events": ["*"]}).json()
            c.post("/api/v1/environments", json={"uid": "room", "name": "Room"})
            c.post("/api/v1/environments/room/maps", content=encode_bt(sample_environment(0.1)))
            urdf = sample_robot_urdf().encode()
            c.post("/api/v1/robots", files={"file": ("yardbot.urdf", urdf)}, data={"id": "yardbot"})
            first = c.post("/api/v1/map-requests", json={"environment": "room", "robot": "yardbot"})
            old_key = first.json()["results"][0]["navigation"]["key"]
            seen: list[dict[str, object]] = []
            stop = threading.Event()
            reader = threading.Thread(
                target=sse_events, args=(server.url, server.key, stop, seen), daemon=True
            )
            reader.start()
            v2 = c.post(
                "/api/v1/environments/room/maps", content=encode_bt(sample_environment(0.05))
            )
            assert v2.status_code == 201 and len(v2.json()["regeneration_jobs"]) == 1

            def regenerated() -> list[dict[str, object]]:
                return [e for e in seen if e["type"] == "maps.regenerated"]

            wait_for(lambda: regenerated())
            stop.set()
            event = regenerated()[0]
            assert event["data"]["map_version"] == 2  # type: ignore[index]
            new_key = event["data"]["maps"]["navigation"]["key"]  # type: ignore[index]
            assert new_key != old_key
            again = c.post("/api/v1/map-requests", json={"environment": "room", "robot": "yardbot"})
            entry = again.json()["results"][0]
            assert entry["map3d"]["version"] == 2
            assert (
                entry["navigation"]["key"] == new_key and entry["navigation"]["source"] == "store"
            )
            kinds = [e["type"] for e in seen]
            assert kinds.index("map.created") < kinds.index("maps.regenerated")
            assert len({e["id"] for e in seen}) == len(seen)
        created = [e for e in seen if e["type"] == "map.created"][-1]
        wait_for(lambda: len(receiver.calls.get(str(created["id"]), [])) >= 3)
        calls = receiver.calls[str(created["id"])]
        assert len(calls) == 3
        assert len({body for _, body in calls}) == 1
        assert all(verify(hook["secret"], headers, body) for headers, body in calls)
        assert not verify("not-the-secret-at-all", *calls[0])
        assert json.loads(calls[0][1])["data"]["version"] == 2
    finally:
        receiver.close()
