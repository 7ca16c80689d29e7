"""Bodies of ``mapyard client ...``: the map service's client on the command line.

The service's URL and key come from ``--url``/``--key`` or ``MAPYARD_URL``/``MAPYARD_API_KEY``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rich.console import Console

from mapyard.service.client import MapyardClient, ServiceError

err = Console(stderr=True)


def _print(doc: Any) -> None:
    print(json.dumps(doc, indent=2) if not isinstance(doc, str) else doc)  # noqa: T201


def _run(url: str, key: str | None, call: Any) -> int:
    try:
        with MapyardClient(url, key) as client:
            result = call(client)
    except ServiceError as exc:
        err.print(f"[bold red]error:[/] {exc}", highlight=False)
        return 1
    if result is not None:
        _print(result)
    return 0


def create_env_command(url: str, key: str | None, uid: str | None, **fields: Any) -> int:
    return _run(url, key, lambda c: c.create_environment(uid, **fields))


def upload_map_command(url: str, key: str | None, env: str, path: Path) -> int:
    return _run(url, key, lambda c: c.upload_map(env, path))


def add_robot_command(
    url: str, key: str | None, path: Path, meshes: Path | None, robot_id: str | None
) -> int:
    return _run(url, key, lambda c: c.add_robot(path, meshes=meshes, robot_id=robot_id))


def request_command(url: str, key: str | None, body: dict[str, Any], out: Path | None) -> int:
    """Send a map request; with ``out``, download every map's YAML, PGM and PNG there."""

    def call(client: MapyardClient) -> Any:
        answer = client.map_request(**body)
        if out is None:
            return answer
        for result in answer.get("results", []):
            folder = out / result["environment"]["uid"]
            for kind in ("localization", "navigation"):
                for ext in ("yaml", "pgm", "png"):
                    client.download(result[kind]["links"][ext], folder)
            err.print(f"maps of {result['environment']['uid']} -> {folder}")
        return answer

    return _run(url, key, call)


def sparql_command(url: str, key: str | None, query: str) -> int:
    return _run(url, key, lambda c: c.sparql(query))


def events_command(url: str, key: str | None, after: int | None, count: int | None) -> int:
    """Print events as JSON lines as they arrive (``count``: stop after that many)."""

    def call(client: MapyardClient) -> None:
        for n, event in enumerate(client.events(after), start=1):
            print(json.dumps(event), flush=True)  # noqa: T201
            if count is not None and n >= count:
                return

    return _run(url, key, call)
