"""Latency of map requests: answered from the store under load, and the first one for a new robot.

A temporary store is seeded with geb079 and the PR2 (or, without ``../shared/data``, mapyard's
sample room and robot) and one map request, so the robot's two maps are stored. The service runs
as ``mapyard serve`` ships it (one uvicorn process: the RDF store admits one process, see
``bench/README.md``). Then:

1. Map requests answered from the store, ``wrk`` with a Lua POST script at 64 connections
   (``--latency``), twice: the same body every time (the service's in-memory answer cache, keyed
   by the body's sha256), and a different body every time (the same request with other
   whitespace: every answer is built from the database and the robot model). Goal: p99 < 20 ms.
2. The first map request for a new robot: ``--trials`` robots, each the dataset's robot with its
   laser and its top raised by whole voxels (so both maps are new), uploaded (timed apart) and
   then asked for (timed end to end on the client: HTTP, robot, database, extraction, encoding,
   blob writes with fsync, RDF). Beside it, the extraction alone: ``mapyard.extraction.maps_for``
   on the decoded tree with the same parameters, in this process. Goal: < 150 ms end to end. The
   first trial is the server's first generation since its start (its tree cache is empty).

Usage: ``.venv/bin/python bench/serve_requests.py [--duration 10] [--trials 6]``.
Writes ``bench/out/serve_requests.json``. Needs ``wrk`` (``apt-get install -y wrk``).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))

from serve_common import (
    ROOT,
    Dataset,
    Service,
    WrkResult,
    cpu_note,
    dataset,
    mapyard_serve,
    need_tools,
    seed,
    wrk,
)

LUA = """\
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.headers["Authorization"] = "Bearer {key}"
local unique = {unique}
local same = '{{"environment":"{env}","robot":"{robot}","laser":"{laser}"}}'
local counter = 0
local threads = 0

function setup(thread)
  thread:set("tid", threads)
  threads = threads + 1
end

function init(args)
  counter = (tid or 0) * 1000003
end

-- Other whitespace, same request: 97^3 bodies before one repeats.
request = function()
  if not unique then
    return wrk.format(nil, nil, nil, same)
  end
  counter = counter + 1
  local a, b, c = counter % 97, math.floor(counter / 97) % 97, math.floor(counter / 9409) % 97
  local body = "{{" .. string.rep(" ", a) .. '"environment":"{env}",' .. string.rep(" ", b)
    .. '"robot":"{robot}",' .. string.rep(" ", c) .. '"laser":"{laser}"}}'
  return wrk.format(nil, nil, nil, body)
end
"""

# Per dataset: the joint holding the laser, and one that lifts the robot's top.
LIFTS = {
    "geb079": ("base_laser_joint", "torso_lift_joint"),
    "sample": ("base_laser_joint", "head_joint"),
}


def raised(urdf: str, joints: tuple[str, ...], dz: float) -> str:
    """``urdf`` with the origins of ``joints`` raised by ``dz`` metres."""
    for name in joints:
        block = re.search(rf'<joint name="{name}".*?</joint>', urdf, re.S)
        if block is None:
            raise SystemExit(f"joint {name!r} not found in the robot")
        text = block.group(0)
        origin = re.search(r'xyz="([^"]+)"', text[text.index("<origin") :])
        if origin is None:
            raise SystemExit(f"joint {name!r} has no origin xyz")
        x, y, z = (float(v) for v in origin.group(1).split())
        new = text.replace(origin.group(0), f'xyz="{x} {y} {z + dz:.6f}"', 1)
        urdf = urdf.replace(text, new, 1)
    return urdf


def load_from_store(
    server: Service, key: str, data: Dataset, work: Path, duration: float, conns: int
) -> dict[str, WrkResult]:
    # One request first, alone: the robot model and the answer are made once. (64 first
    # requests at once would each parse the robot's SRDL: the service has no single flight
    # for its robot-model cache, and that herd takes tens of seconds on a PR2.)
    body = {"environment": data.name, "robot": data.robot_id, "laser": data.laser}
    headers = {"authorization": f"Bearer {key}"}
    httpx.post(server.url + "/api/v1/map-requests", json=body, headers=headers, timeout=120)
    results = {}
    for name, unique in (("same body (answer cache)", False), ("new body each time", True)):
        script = work / f"request-{unique}.lua"
        script.write_text(
            LUA.format(
                key=key,
                unique=str(unique).lower(),
                env=data.name,
                robot=data.robot_id,
                laser=data.laser,
            )
        )
        url = server.url + "/api/v1/map-requests"
        wrk(url, duration_s=1, connections=conns, script=script)
        results[name] = wrk(url, duration_s=duration, connections=conns, script=script)
    return results


def extraction_ms(tree: Any, params: dict[str, Any], repeat: int = 5) -> float:
    from mapyard.extraction import MapParameters, maps_for

    fields = MapParameters.__dataclass_fields__
    p = MapParameters(**{k: params[k] for k in fields})
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        maps_for(tree, p)
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def new_robots(server: Service, key: str, data: Dataset, trials: int) -> list[dict[str, Any]]:
    from mapyard.octree import read_octree

    t0 = time.perf_counter()
    tree = read_octree(data.map_path)
    decode_ms = (time.perf_counter() - t0) * 1e3
    resolution = tree.resolution
    urdf = data.robot_path.read_text()
    rows = []
    headers = {"authorization": f"Bearer {key}"}
    with httpx.Client(base_url=server.url, headers=headers, timeout=120) as c:
        for i in range(1, trials + 1):
            text = raised(urdf, LIFTS[data.name], i * resolution)
            rid = f"{data.robot_id}-new-{i}"
            t0 = time.perf_counter()
            files = {"file": (f"{rid}.urdf", text.encode())}
            c.post("/api/v1/robots", files=files, data={"id": rid}).raise_for_status()
            upload = (time.perf_counter() - t0) * 1e3
            body = {"environment": data.name, "robot": rid, "laser": data.laser}
            t0 = time.perf_counter()
            r = c.post("/api/v1/map-requests", json=body)
            total = (time.perf_counter() - t0) * 1e3
            if r.status_code != 200:
                raise SystemExit(f"map request {i}: {r.status_code} {r.text[:300]}")
            entry = r.json()["results"][0]
            sources = {entry[k]["source"] for k in ("localization", "navigation")}
            if sources != {"generated"}:
                raise SystemExit(f"trial {i}: maps were not new ({sources}); raise them further")
            rows.append(
                {
                    "trial": i,
                    "upload_ms": upload,
                    "request_ms": total,
                    "extraction_ms": extraction_ms(tree, entry["parameters"]),
                    "slice_z": entry["parameters"]["slice_z"],
                    "z_max": entry["parameters"]["z_max"],
                }
            )
    for row in rows:
        row["decode_ms_here"] = decode_ms
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per wrk run")
    parser.add_argument("--connections", type=int, default=64)
    parser.add_argument("--trials", type=int, default=6, help="new robots to ask maps for")
    args = parser.parse_args()
    if not 1 <= args.duration <= 120 or not 1 <= args.connections <= 1024:
        parser.error("--duration must be 1..120 s and --connections 1..1024")
    if not 1 <= args.trials <= 12:
        parser.error("--trials must be 1..12 (each raises the robot by one more voxel)")
    need_tools("wrk")

    work = Path(tempfile.mkdtemp(prefix="mapyard-bench-requests-"))
    server: Service | None = None
    try:
        data = dataset(work)
        store = work / "store"
        key, _ = seed(store, data, work / "seed.log")
        print(f"{data.name} with {data.robot_id}; {cpu_note()}")
        server = mapyard_serve(store, work / "serve.log").start()
        time.sleep(2.0)
        loaded = load_from_store(server, key, data, work, args.duration, args.connections)
        print(f"\n1. map requests answered from the store, {args.connections} connections")
        print(f"{'':<28}{'req/s':>9}{'p50 ms':>9}{'p90 ms':>9}{'p99 ms':>9}{'errors':>8}")
        for name, r in loaded.items():
            q = r.latency_ms
            print(
                f"{name:<28}{r.requests_per_s:>9.0f}{q['50']:>9.2f}{q['90']:>9.2f}"
                f"{q['99']:>9.2f}{r.error_count:>8}"
            )
        rows = new_robots(server, key, data, args.trials)
        print(f"\n2. first map request for a new robot on {data.map_path.name} (ms)")
        print(f"{'trial':<7}{'upload':>9}{'request':>9}{'extraction':>12}   slice z, band top (m)")
        for row in rows:
            note = "  (first since the start: tree cache empty)" if row["trial"] == 1 else ""
            print(
                f"{row['trial']:<7}{row['upload_ms']:>9.1f}{row['request_ms']:>9.1f}"
                f"{row['extraction_ms']:>12.1f}   {row['slice_z']:.3f}, {row['z_max']:.3f}{note}"
            )
        warm = [r["request_ms"] for r in rows[1:]] or [rows[0]["request_ms"]]
        extraction = statistics.median(r["extraction_ms"] for r in rows)
        print(
            f"median request {statistics.median(warm):.1f} ms (trials 2+; goal < 150), "
            f"extraction alone {extraction:.1f} ms; decoding the map here took "
            f"{rows[0]['decode_ms_here']:.0f} ms"
        )
        out = ROOT / "bench" / "out"
        out.mkdir(parents=True, exist_ok=True)
        doc = {
            "dataset": data.name,
            "machine": cpu_note(),
            "connections": args.connections,
            "duration_s": args.duration,
            "from_store": {
                name: {
                    "requests_per_s": r.requests_per_s,
                    "latency_ms": r.latency_ms,
                    "requests": r.requests,
                    "errors": r.errors,
                }
                for name, r in loaded.items()
            },
            "new_robot": rows,
        }
        (out / "serve_requests.json").write_text(json.dumps(doc, indent=2))
        return 0
    finally:
        if server is not None:
            server.stop()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
