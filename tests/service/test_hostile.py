"""Hostile uploads get a 4xx with a clear message and leave nothing behind in the store."""

from __future__ import annotations

import io
import zipfile

import pytest

from mapyard.octree import encode_bt
from mapyard.sim.sample import sample_environment, sample_robot_urdf
from tests.service.conftest import blob_files, temporary_files

pytestmark = pytest.mark.service

BOMB = """<?xml version="1.0"?>
<!DOCTYPE robot [
  <!ENTITY a "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa">
  <!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">
  <!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">
]>
<robot name="&c;"><link name="base_link"/></robot>
"""
EXTERNAL = """<?xml version="1.0"?>
<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>
<robot name="&x;"><link name="base_link"/></robot>
"""


@pytest.fixture(scope="module")
def small(make_server):  # type: ignore[no-untyped-def]
    server = make_server(max_upload_bytes=200_000)
    with server.client() as c:
        assert (
            c.post("/api/v1/environments", json={"uid": "room", "name": "Room"}).status_code == 201
        )
    return server


@pytest.fixture(scope="module")
def room_bt() -> bytes:
    return encode_bt(sample_environment(0.1))


def _unchanged(server, before: set[str]) -> None:  # type: ignore[no-untyped-def]
    assert blob_files(server) == before
    assert temporary_files(server) == []


def _versions(server) -> list[object]:  # type: ignore[no-untyped-def]
    with server.client() as c:
        return list(c.get("/api/v1/environments/room/maps").json()["items"])


@pytest.mark.parametrize("cut", [0.5, 0.9, 0.999])
def test_truncated_octree(small, room_bt, cut):  # type: ignore[no-untyped-def]
    before = blob_files(small)
    with small.client() as c:
        r = c.post("/api/v1/environments/room/maps", content=room_bt[: int(len(room_bt) * cut)])
    assert r.status_code == 422
    assert "truncated" in r.json()["detail"] or "header" in r.json()["detail"]
    _unchanged(small, before)
    assert _versions(small) == []


def test_lying_size_header(small, room_bt):  # type: ignore[no-untyped-def]
    head, _, body = room_bt.partition(b"\nsize ")
    count, _, rest = body.partition(b"\n")
    lying = head + b"\nsize " + str(int(count) * 1000).encode() + b"\n" + rest
    before = blob_files(small)
    with small.client() as c:
        r = c.post("/api/v1/environments/room/maps", content=lying)
    assert r.status_code == 422 and "nodes" in r.json()["detail"]
    _unchanged(small, before)


def test_not_an_octree(small):  # type: ignore[no-untyped-def]
    with small.client() as c:
        r = c.post("/api/v1/environments/room/maps", content=b"GIF89a" + b"\0" * 100)
    assert r.status_code == 422 and "not an OctoMap file" in r.json()["detail"]


def test_file_over_the_limit_streamed(small):  # type: ignore[no-untyped-def]
    """A chunked upload (no Content-Length) is cut at the limit while streaming."""

    def chunks():  # type: ignore[no-untyped-def]
        for _ in range(100):
            yield b"\0" * 10_000

    before = blob_files(small)
    with small.client() as c:
        r = c.post("/api/v1/environments/room/maps", content=chunks())
    assert r.status_code == 413 and "limit" in r.json()["detail"]
    _unchanged(small, before)


def test_file_over_the_limit_declared(small):  # type: ignore[no-untyped-def]
    before = blob_files(small)
    with small.client() as c:
        r = c.post(
            "/api/v1/environments/room/maps",
            content=b"\0" * 300_000,
        )
    assert r.status_code == 413
    _unchanged(small, before)


@pytest.mark.parametrize("text", [BOMB, EXTERNAL, "<robot><link", "<html/>"])
def test_hostile_robot_descriptions(small, text):  # type: ignore[no-untyped-def]
    before = blob_files(small)
    with small.client() as c:
        r = c.post("/api/v1/robots", files={"file": ("evil.urdf", text.encode())})
        assert r.status_code == 422, r.text
        assert r.json()["detail"]
        assert c.get("/api/v1/robots").json()["total"] == 0
    _unchanged(small, before)


def _zip(members: dict[str, bytes]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return out.getvalue()


@pytest.mark.parametrize("name", ["../escape.stl", "/etc/evil.stl", "meshes/../../x.stl"])
def test_archive_path_tricks(small, name):  # type: ignore[no-untyped-def]
    before = blob_files(small)
    files = {
        "file": ("yardbot.urdf", sample_robot_urdf().encode()),
        "meshes": ("meshes.zip", _zip({name: b"solid x\nendsolid x\n"})),
    }
    with small.client() as c:
        r = c.post("/api/v1/robots", files=files)
        assert r.status_code == 422, r.text
        assert "archive member" in r.json()["detail"]
        assert c.get("/api/v1/robots").json()["total"] == 0
    _unchanged(small, before)


def test_zip_bomb_archive(small):  # type: ignore[no-untyped-def]
    bomb = _zip({"meshes/big.stl": b"\0" * 5_000_000})  # compresses to a few KiB
    files = {"file": ("y.urdf", sample_robot_urdf().encode()), "meshes": ("m.zip", bomb)}
    with small.client() as c:
        r = c.post("/api/v1/robots", files=files)
    assert r.status_code == 422 and "limit" in r.json()["detail"]


def test_invalid_map_request_bodies(small):  # type: ignore[no-untyped-def]
    with small.client() as c:
        for body in (
            {"environment": "room"},
            {"environment": "room", "sparql": "SELECT * {}", "robot": "x"},
            {"environment": "room", "robot": "x", "joints": {"j": "high"}},
            {"environment": "room", "robot": "x", "options": {"threshold": 2}},
            {"environment": "room", "robot": "x", "extra": 1},
        ):
            assert c.post("/api/v1/map-requests", json=body).status_code == 422
        r = c.post("/api/v1/map-requests", json={"environment": "room", "robot": "ghost"})
        assert r.status_code == 404
