"""Throughput of serving stored 2D map files: the map service side by side with nginx, in one run.

A temporary store is seeded with geb079 and the PR2 (or, without ``../shared/data``, mapyard's
sample room and robot) and one map request, which stores the navigation map's PGM, YAML and PNG.
Then, for each file, ``wrk`` (2 threads, 64 connections, ``--latency``) loads in turn:

- nginx (Debian's package; 2 workers, ``sendfile``, ``open_file_cache``) serving the blob store's
  files under the very same URLs ``/blobs/<sha256>/<signature>/<name>`` (a regex location maps
  them to ``<root>/<aa>/<bb>/<sha256>``; nginx does not check the signature);
- the map service with 2 workers, on uvicorn and, when installed, on granian: the signed,
  immutable links of its answers, served by ``mapyard.service.blobserve.BlobServer`` before
  FastAPI's routing.

Every response body is checked once against the file's sha256 before the load. Goal: the service
at one third of nginx's requests per second or more, with no errors. nginx is run by this script
on a free 127.0.0.1 port with a temporary configuration and stopped by its pid.

Usage: ``.venv/bin/python bench/serve_downloads.py [--duration 10] [--connections 64]``.
Writes ``bench/out/serve_downloads.json``. Needs ``nginx`` and ``wrk`` (``apt-get install -y nginx
wrk``); granian is optional (``pip install granian``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))

from serve_common import (
    BLOB_FACTORY,
    BLOB_RSGI_FACTORY,
    HOST,
    ROOT,
    Service,
    WrkResult,
    cpu_note,
    dataset,
    free_port,
    granian_workers,
    have_granian,
    mapyard_serve,
    need_tools,
    seed,
    uvicorn_workers,
    wrk,
)

NGINX_CONF = """\
worker_processes {workers};
daemon off;
master_process on;
user root;
pid {prefix}/nginx.pid;
error_log {prefix}/error.log warn;
events {{ worker_connections 1024; }}
http {{
  access_log off;
  sendfile on;
  tcp_nopush on;
  tcp_nodelay on;
  keepalive_timeout 65;
  keepalive_requests 1000000;
  open_file_cache max=1000 inactive=60s;
  client_body_temp_path {prefix}/body;
  proxy_temp_path {prefix}/proxy;
  fastcgi_temp_path {prefix}/fastcgi;
  uwsgi_temp_path {prefix}/uwsgi;
  scgi_temp_path {prefix}/scgi;
  types {{
    image/x-portable-graymap pgm;
    image/png png;
    application/yaml yaml;
    application/json json;
  }}
  default_type application/octet-stream;
  server {{
    listen {host}:{port};
    location ~ "^/blobs/(([0-9a-f]{{2}})([0-9a-f]{{2}})[0-9a-f]{{60}})/[0-9a-f]+/[^/]+$" {{
      alias {blobs}/$2/$3/$1;
      add_header Cache-Control "public, max-age=31536000, immutable";
    }}
  }}
}}
"""


def nginx(prefix: Path, blobs: Path, workers: int = 2) -> Service:
    port = free_port()
    conf = prefix / "nginx.conf"
    conf.write_text(
        NGINX_CONF.format(workers=workers, prefix=prefix, host=HOST, port=port, blobs=blobs)
    )
    cmd = [shutil.which("nginx") or "nginx", "-p", str(prefix), "-c", str(conf)]
    return Service(f"nginx ({workers} workers)", cmd, {}, port, prefix / "nginx.out")


def check_body(url: str, sha: str) -> None:
    r = httpx.get(url, timeout=10)
    r.raise_for_status()
    if hashlib.sha256(r.content).hexdigest() != sha:
        raise SystemExit(f"{url}: the body does not match its sha256")


def load(
    server: Service, paths: dict[str, tuple[str, str]], duration: float, conns: int
) -> dict[str, WrkResult]:
    results = {}
    for kind, (path, sha) in paths.items():
        if server.name.startswith("granian's static"):
            path = f"/static-blobs/{sha[:2]}/{sha[2:4]}/{sha}"
        url = server.url + path
        check_body(url, sha)
        wrk(url, duration_s=1, connections=conns)  # warm-up: caches, connections, workers
        results[kind] = wrk(url, duration_s=duration, connections=conns)
    return results


ROW = "{:<6}{:<44}{:>9}{:>10}{:>9}{:>9}{:>8}"


def report(results: dict[str, dict[str, WrkResult]], sizes: dict[str, int]) -> list[dict[str, Any]]:
    rows = []
    anchor = next(v for k, v in results.items() if k.startswith("nginx"))
    print("\n" + ROW.format("file", "server", "req/s", "vs nginx", "p50 ms", "p99 ms", "errors"))
    for kind in sizes:
        for name, per_kind in results.items():
            r = per_kind[kind]
            ratio = r.requests_per_s / anchor[kind].requests_per_s
            p50, p99 = (r.latency_ms.get(q, float("nan")) for q in ("50", "99"))
            print(
                ROW.format(
                    kind,
                    name,
                    f"{r.requests_per_s:.0f}",
                    f"{ratio:.2f}",
                    f"{p50:.2f}",
                    f"{p99:.2f}",
                    r.error_count,
                )
            )
            rows.append(
                {
                    "file": kind,
                    "bytes": sizes[kind],
                    "server": name,
                    "requests_per_s": r.requests_per_s,
                    "ratio_to_nginx": ratio,
                    "latency_ms": r.latency_ms,
                    "requests": r.requests,
                    "errors": r.errors,
                    "transfer_per_s": r.transfer_per_s,
                }
            )
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per wrk run")
    parser.add_argument("--connections", type=int, default=64)
    parser.add_argument("--no-granian", action="store_true", help="skip the granian run")
    args = parser.parse_args()
    if not 1 <= args.duration <= 120 or not 1 <= args.connections <= 1024:
        parser.error("--duration must be 1..120 s and --connections 1..1024")
    need_tools("nginx", "wrk")

    work = Path(tempfile.mkdtemp(prefix="mapyard-bench-downloads-"))
    servers: list[Service] = []
    try:
        data = dataset(work)
        store = work / "store"
        _, entry = seed(store, data, work / "seed.log")
        nav = entry["navigation"]
        paths, sizes = {}, {}
        for kind in ("pgm", "yaml", "png"):
            path = httpx.URL(nav["links"][kind]).path
            sha = path.split("/")[2]
            paths[kind] = (path, sha)
            sizes[kind] = (store / "blobs" / sha[:2] / sha[2:4] / sha).stat().st_size
        print(f"{data.name}: navigation map {nav['width']} x {nav['height']} cells; files {sizes}")
        print(cpu_note())

        factories: list[Callable[[], Service]] = [
            lambda: nginx(work, store / "blobs"),
            lambda: mapyard_serve(store, work / "serve.log"),
            lambda: uvicorn_workers(store, work / "uvicorn.log", factory=BLOB_FACTORY),
        ]
        if have_granian() and not args.no_granian:
            factories += [
                lambda: granian_workers(store, work / "g-asgi.log", factory=BLOB_FACTORY),
                lambda: granian_workers(
                    store, work / "g-rsgi.log", factory=BLOB_RSGI_FACTORY, interface="rsgi"
                ),
                lambda: granian_workers(
                    store,
                    work / "g-static.log",
                    factory=BLOB_RSGI_FACTORY,
                    interface="rsgi",
                    static=True,
                ),
            ]
        results: dict[str, dict[str, WrkResult]] = {}
        for make in factories:
            server = make()
            servers.append(server)
            ready = "/api/v1/health" if server.name.startswith("mapyard") else "/"
            server.start(ready_path=ready)
            time.sleep(2.0)  # let the workers finish starting (warm-up tasks) before loading
            print(f"loading {server.name} at {server.url} …", flush=True)
            results[server.name] = load(server, paths, args.duration, args.connections)
            server.stop()
        rows = report(results, sizes)
        out = ROOT / "bench" / "out"
        out.mkdir(parents=True, exist_ok=True)
        doc = {
            "dataset": data.name,
            "duration_s": args.duration,
            "connections": args.connections,
            "machine": cpu_note(),
            "rows": rows,
        }
        (out / "serve_downloads.json").write_text(json.dumps(doc, indent=2))
        errors = sum(sum(r["errors"].values()) for r in rows)
        print(f"\nerrors {errors} (goal 0); lowest ratio to nginx over the files (goal >= 0.33):")
        for name in results:
            if not name.startswith("nginx"):
                worst = min(r["ratio_to_nginx"] for r in rows if r["server"] == name)
                print(f"  {name:<46}{worst:.2f}")
        return 0
    finally:
        for server in servers:
            server.stop()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
