"""The REST API against a real server process, on SQLite and on PostgreSQL, with real data."""

from __future__ import annotations

import hashlib
import json

import pytest

from mapyard.extraction import map_parameters
from mapyard.octree import read_octree
from mapyard.octree.stats import tree_info
from mapyard.robot import load_robot
from tests.conftest import data_file

pytestmark = [pytest.mark.service, pytest.mark.realdata]

HOSPITAL = "semantic/ias_hospital_room.owl"


@pytest.fixture(scope="module")
def stocked(server):  # type: ignore[no-untyped-def]
    """geb079 with the hospital room's semantic description, its map, and the PR2."""
    with server.client() as c:
        owl = data_file(HOSPITAL).read_text()
        r = c.post(
            "/api/v1/environments",
            json={"uid": "geb079", "name": "Freiburg 079", "floor": 0.0, "semantic_owl": owl},
        )
        assert r.status_code == 201, r.text
        bt = data_file("octomap/geb079.bt").read_bytes()
        r = c.post("/api/v1/environments/geb079/maps", params={"filename": "geb079.bt"}, content=bt)
        assert r.status_code == 201, r.text
        pr2 = data_file("robots/pr2.urdf").read_bytes()
        r = c.post("/api/v1/robots", files={"file": ("pr2.urdf", pr2)}, data={"id": "pr2"})
        assert r.status_code == 201, r.text
    return server


def test_environment_listing_pages_and_filters(server):  # type: ignore[no-untyped-def]
    with server.client() as c:
        for i in range(5):
            r = c.post("/api/v1/environments", json={"uid": f"room-{i}", "name": f"Room {i}"})
            assert r.status_code == 201
        assert (
            c.post("/api/v1/environments", json={"uid": "room-0", "name": "x"}).status_code == 409
        )
        page = c.get(
            "/api/v1/environments", params={"limit": 2, "offset": 1, "name": "Room"}
        ).json()
        assert [e["uid"] for e in page["items"]] == ["room-1", "room-2"]
        assert page["total"] == 5
        empty = c.get("/api/v1/environments", params={"has_map": True, "name": "Room"}).json()
        assert empty["total"] == 0
        assert c.delete("/api/v1/environments/room-4").status_code == 204
        assert c.get("/api/v1/environments/room-4").status_code == 404
        bad = c.post("/api/v1/environments", json={"uid": "../x", "name": "bad"})
        assert bad.status_code == 422


def test_map_version_statistics_and_download(stocked):  # type: ignore[no-untyped-def]
    path = data_file("octomap/geb079.bt")
    with stocked.client() as c:
        version = c.get("/api/v1/environments/geb079/maps/latest").json()
        assert version["version"] == 1
        assert version["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
        expected = json.loads(json.dumps(tree_info(read_octree(path))))
        assert version["statistics"] == expected
        assert version["vda5050"]["mapHash"] == version["sha256"]
        blob = c.get(version["download"])
        assert blob.status_code == 200
        assert hashlib.sha256(blob.content).hexdigest() == version["sha256"]
        assert "immutable" in blob.headers["cache-control"]
        again = c.get(version["download"], headers={"if-none-match": blob.headers["etag"]})
        assert again.status_code == 304
        forged = version["download"].replace(version["download"].split("/")[-2], "0" * 32)
        assert c.get(forged).status_code == 404


def test_robot_summary_matches_the_library(stocked):  # type: ignore[no-untyped-def]
    model = load_robot(data_file("robots/pr2.urdf"))
    with stocked.client() as c:
        robot = c.get("/api/v1/robots/pr2").json()
        assert robot["kind"] == "urdf"
        assert "base_laser_link" in robot["laser_links"]
        assert robot["height_band"]["z_min"] == pytest.approx(model.height_band()[0])
        assert robot["height_band"]["z_max"] == pytest.approx(model.height_band()[1])
        srdl = c.get("/api/v1/robots/pr2/srdl")
        assert srdl.status_code == 200 and b"UrdfLink" in srdl.content


def test_map_request_generates_then_serves_from_the_store(stocked):  # type: ignore[no-untyped-def]
    body = {"environment": "geb079", "robot": "pr2", "laser": "base_laser_link"}
    model = load_robot(data_file("robots/pr2.urdf"))
    expected = map_parameters(model, "base_laser_link", floor=0.0)
    with stocked.client() as c:
        first = c.post("/api/v1/map-requests", json=body)
        assert first.status_code == 200, first.text
        entry = first.json()["results"][0]
        assert entry["parameters"]["slice_z"] == pytest.approx(expected.slice_z)
        assert entry["parameters"]["z_max"] == pytest.approx(expected.z_max)
        assert {entry[k]["source"] for k in ("localization", "navigation")} == {"generated"}
        second = c.post("/api/v1/map-requests", json=body).json()["results"][0]
        assert {second[k]["source"] for k in ("localization", "navigation")} == {"store"}
        assert second["navigation"]["key"] == entry["navigation"]["key"]
        grid = c.get(entry["navigation"]["links"]["json"]).json()
        assert grid["info"]["width"] == entry["navigation"]["width"]
        assert len(grid["data"]) == grid["info"]["width"] * grid["info"]["height"]
        pgm = c.get(entry["navigation"]["links"]["pgm"])
        assert pgm.content.startswith(b"P5")
        assert "yaml" in c.get(entry["navigation"]["links"]["yaml"]).headers["content-type"]


def test_same_geometry_robot_gets_stored_maps(stocked):  # type: ignore[no-untyped-def]
    """An inline URDF of the same PR2 (another robot, same heights) is served from the store."""
    urdf = data_file("robots/pr2.urdf").read_text()
    with stocked.client() as c:
        c.post("/api/v1/map-requests", json={"environment": "geb079", "robot": "pr2"})
        body = {"environment": "geb079", "urdf": urdf, "laser": "base_laser_link"}
        entry = c.post("/api/v1/map-requests", json=body).json()["results"][0]
        assert entry["localization"]["source"] == "store"
        assert entry["navigation"]["source"] == "store"


def test_raised_torso_makes_other_maps_and_lists_the_rest(stocked):  # type: ignore[no-untyped-def]
    with stocked.client() as c:
        low = {"environment": "geb079", "robot": "pr2", "laser": "base_laser_link"}
        base = c.post("/api/v1/map-requests", json=low).json()["results"][0]
        raised = c.post("/api/v1/map-requests", json=low | {"joints": {"torso_lift_joint": 0.3}})
        entry = raised.json()["results"][0]
        assert entry["navigation"]["key"] != base["navigation"]["key"]
        assert entry["parameters"]["z_max"] > base["parameters"]["z_max"]
        others = {m["key"] for m in entry["other_maps"]}
        assert base["navigation"]["key"] in others


def test_laser_by_srdl_iri(stocked):  # type: ignore[no-untyped-def]
    iri = "https://mapyard.dev/robots/pr2.owl#link_base_laser_link"
    with stocked.client() as c:
        by_iri = c.post(
            "/api/v1/map-requests", json={"environment": "geb079", "robot": "pr2", "laser": iri}
        )
        assert by_iri.status_code == 200, by_iri.text
        assert by_iri.json()["robot"]["laser"] == "base_laser_link"
        bad = c.post(
            "/api/v1/map-requests", json={"environment": "geb079", "robot": "pr2", "laser": "nope"}
        )
        assert bad.status_code == 422


def test_sparql_selects_environments_for_a_map_request(stocked):  # type: ignore[no-untyped-def]
    query = """SELECT DISTINCT ?env WHERE {
               ?env knowrob:describedInMap ?m . ?m a roboearth:OctoMap .
               ?env knowrob:describedInMap ?s . ?s a knowrob:SemanticEnvironmentMap }"""
    with stocked.client() as c:
        answer = c.post("/api/v1/sparql", json={"query": query}).json()
        assert [b["env"]["value"] for b in answer["results"]["bindings"]] == [
            "https://mapyard.dev/environments/geb079"
        ]
        r = c.post("/api/v1/map-requests", json={"sparql": query, "robot": "pr2"})
        assert r.status_code == 200, r.text
        assert [e["environment"]["uid"] for e in r.json()["results"]] == ["geb079"]


def test_sparql_describes_maps_with_roboearth_terms(stocked):  # type: ignore[no-untyped-def]
    query = "SELECT ?link WHERE { ?m a roboearth:OctoMap ; roboearth:linkToMapFile ?link }"
    with stocked.client() as c:
        links = [
            b["link"]["value"]
            for b in c.post("/api/v1/sparql", json={"query": query}).json()["results"]["bindings"]
        ]
        version = c.get("/api/v1/environments/geb079/maps/1").json()
        assert version["download"] in links
        ask = c.post(
            "/api/v1/sparql",
            content="ASK { ?r a knowrob:Robot }",
            headers={"content-type": "application/sparql-query"},
        ).json()
        assert ask["boolean"] is True
        graph = c.post(
            "/api/v1/sparql", json={"query": "CONSTRUCT { ?s a ?t } WHERE { ?s a ?t } LIMIT 3"}
        )
        assert graph.headers["content-type"].startswith("application/n-triples")


@pytest.mark.parametrize(
    "query",
    [
        "SELECT * WHERE { SERVICE <http://example.org/sparql> { ?s ?p ?o } }",
        "INSERT DATA { <http://a> <http://b> <http://c> }",
        "PREFIX ex: <http://ex/> DELETE WHERE { ?s ?p ?o }",
        "DROP ALL",
        "SELECT * WHERE { ?s ?p }",
    ],
)
def test_sparql_refuses_federation_updates_and_garbage(server, query):  # type: ignore[no-untyped-def]
    with server.client() as c:
        r = c.post("/api/v1/sparql", json={"query": query})
        assert r.status_code == 400, r.text
        assert r.json()["detail"]


def test_sparql_result_limit(make_server):  # type: ignore[no-untyped-def]
    small = make_server(sparql_max_results=3)
    with small.client() as c:
        c.post("/api/v1/environments", json={"uid": "a", "name": "A"})
        answer = c.post("/api/v1/sparql", json={"query": "SELECT * WHERE { ?s ?p ?o }"}).json()
        assert len(answer["results"]["bindings"]) == 3 and answer["truncated"] is True


def test_legacy_3dto2dmap(stocked):  # type: ignore[no-untyped-def]
    with stocked.client() as c:
        r = c.post("/api/service/3dto2dmap", json={"env": "geb079", "z_min": "0.1", "z_max": "1.5"})
        assert r.status_code == 200, r.text
        (item,) = r.json()
        pgm = c.get(item["2dmap"]["pgm"])
        assert pgm.status_code == 200 and pgm.content.startswith(b"P5")
        assert b"free_thresh" in c.get(item["2dmap"]["desc"]).content
        assert (
            c.post(
                "/api/service/3dto2dmap", json={"env": "geb079", "z_min": "a", "z_max": "1"}
            ).status_code
            == 422
        )
        assert (
            c.post(
                "/api/service/3dto2dmap", json={"env": "nope", "z_min": "0", "z_max": "1"}
            ).status_code
            == 404
        )


def test_keys_and_scopes(make_server):  # type: ignore[no-untyped-def]
    locked = make_server()
    reader = locked.key_for("read")
    with locked.client(key=None) as anonymous:
        assert anonymous.get("/api/v1/environments").status_code == 401
        assert anonymous.get("/api/v1/health").status_code == 200
    with locked.client(key="myd_000000000000_wrong") as forged:
        assert forged.get("/api/v1/environments").status_code == 401
    with locked.client(key=reader) as c:
        assert c.get("/api/v1/environments").status_code == 200
        assert c.post("/api/v1/environments", json={"name": "x"}).status_code == 403
    open_server = make_server(anonymous_read="true")
    with open_server.client(key=None) as anonymous:
        assert anonymous.get("/api/v1/environments").status_code == 200
        assert anonymous.post("/api/v1/environments", json={"name": "x"}).status_code == 401


def test_openapi_docs(server):  # type: ignore[no-untyped-def]
    with server.client(key=None) as c:
        assert c.get("/docs").status_code == 200
        paths = c.get("/openapi.json").json()["paths"]
        assert "/api/v1/map-requests" in paths and "/api/service/3dto2dmap" in paths


def test_cached_answers_still_check_keys(stocked):  # type: ignore[no-untyped-def]
    body = {"environment": "geb079", "robot": "pr2", "laser": "base_laser_link"}
    with stocked.client() as c:
        c.post("/api/v1/map-requests", json=body)  # generates, if no test did before
        first = c.post("/api/v1/map-requests", json=body)
        cached = c.post("/api/v1/map-requests", json=body)
        assert cached.json() == first.json()
    with stocked.client(key=None) as anonymous:
        assert anonymous.post("/api/v1/map-requests", json=body).status_code == 401
    with stocked.client(key=stocked.key_for("read")) as reader:
        assert reader.post("/api/v1/map-requests", json=body).json() == first.json()


def test_command_line_client(stocked, tmp_path):  # type: ignore[no-untyped-def]
    import subprocess
    import sys

    base = [sys.executable, "-m", "mapyard", "client"]
    auth = ["--url", stocked.url, "--key", stocked.key]
    out = subprocess.run(
        [*base, "sparql", "ASK { ?m a roboearth:OctoMap }", *auth],
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(out.stdout)["boolean"] is True
    maps = tmp_path / "maps"
    done = subprocess.run(
        [*base, "request", "--env", "geb079", "--robot", "pr2", "-o", str(maps), *auth],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert (maps / "geb079" / "navigation.yaml").read_text().startswith("image: navigation.pgm")
    assert (maps / "geb079" / "navigation.pgm").read_bytes().startswith(b"P5")
