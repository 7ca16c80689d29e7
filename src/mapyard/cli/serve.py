"""Body of ``mapyard serve``: the map service on uvicorn, optionally seeded with the sample."""

from __future__ import annotations

import asyncio
import socket
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

from rich.console import Console

from mapyard.service.app import create_app
from mapyard.service.context import Context
from mapyard.service.settings import Settings
from mapyard.web import mount_web

console = Console(stderr=True)


def free_port(host: str) -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((host, 0))
        port: int = sock.getsockname()[1]
        return port


async def _chunks(data: bytes) -> AsyncIterator[bytes]:
    yield data


async def seed_sample(ctx: Context) -> str | None:
    """On an empty store: the sample room (with its 3D map) and the yardbot robot."""
    from mapyard.octree import encode_bt
    from mapyard.service import answers, catalog, robot_catalog
    from mapyard.service.schemas import MapRequest
    from mapyard.sim.sample import sample_environment, sample_robot_urdf

    listed = await ctx.run(catalog.list_environments, ctx, 1, 0, None, None)
    if listed["total"]:
        return None
    body = {"uid": "sample-room", "name": "Sample warehouse room", "floor": 0.0}
    body["description"] = "12 m x 8 m room with racks, a table and boxes (mapyard's sample)"
    await ctx.run(catalog.create_environment, ctx, body)
    tree = await ctx.run(sample_environment, 0.05)
    data = await ctx.run(encode_bt, tree)
    await catalog.upload_map(ctx, "sample-room", _chunks(data), "sample_room.bt")
    urdf = sample_robot_urdf().encode()
    await robot_catalog.create_robot(ctx, urdf, "yardbot.urdf", None, "yardbot")
    await answers.answer(ctx, MapRequest(environment="sample-room", robot="yardbot"))
    return "sample-room"


def _admin_key(ctx: Context) -> Path | None:
    from sqlalchemy import func, select

    from mapyard.service.auth import create_key
    from mapyard.store.db import ApiKey

    with ctx.db.session() as session:
        if session.scalar(select(func.count()).select_from(ApiKey)):
            return None
    path = ctx.settings.data_dir / "admin.key"
    key = create_key(ctx.db, "admin", "created by serve --seed-sample")
    path.write_text(key + "\n")
    path.chmod(0o600)
    return path


def serve_command(
    overrides: dict[str, Any], config: Path | None, seed: bool, log_level: str
) -> int:
    """Run the service until interrupted; prints its URL."""
    import uvicorn

    values = {k: v for k, v in overrides.items() if v is not None}
    if values.get("port") == 0:
        values["port"] = free_port(values.get("host", "127.0.0.1"))
    settings = Settings.from_yaml(config, **values) if config else Settings(**values)
    app = create_app(settings)
    mount_web(app)
    if seed:
        seeded = asyncio.run(seed_sample(app.ctx))
        key = _admin_key(app.ctx)
        if seeded:
            console.print(f"seeded environment [bold]{seeded}[/] and robot [bold]yardbot[/]")
        if key:
            console.print(f"admin API key written to {key}")
    url = settings.base_url
    console.print(f"mapyard map service at [bold]{url}[/] (API docs {url}/docs)", highlight=False)
    console.print(f"web interface at {url}/", highlight=False)
    config_ = uvicorn.Config(
        app, host=settings.host, port=settings.port, log_level=log_level, access_log=False
    )
    uvicorn.Server(config_).run()
    return 0
