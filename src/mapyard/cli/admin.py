"""Bodies of ``mapyard admin``: API keys, straight on the store's database."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from mapyard.service.auth import create_key, revoke_key
from mapyard.service.settings import Settings
from mapyard.store.db import Database
from mapyard.store.migrate import upgrade


def _database(data_dir: Path | None, database_url: str | None) -> Database:
    values: dict[str, object] = {}
    if data_dir is not None:
        values["data_dir"] = data_dir
    if database_url is not None:
        values["database_url"] = database_url
    settings = Settings(**values)  # type: ignore[arg-type]
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    db = Database(settings.resolved_database_url)
    upgrade(db.engine)
    return db


def create_key_command(
    data_dir: Path | None, database_url: str | None, scope: str, name: str
) -> int:
    """Create an API key and print it (it is shown only this once)."""
    db = _database(data_dir, database_url)
    try:
        key = create_key(db, scope, name)
    finally:
        db.close()
    print(key)  # noqa: T201  (the key itself on stdout, for scripts)
    Console(stderr=True).print(f"created a {scope!r} key; store it now, it is not shown again")
    return 0


def revoke_key_command(data_dir: Path | None, database_url: str | None, key_id: str) -> int:
    db = _database(data_dir, database_url)
    try:
        found = revoke_key(db, key_id)
    finally:
        db.close()
    Console(stderr=True).print(f"revoked {key_id}" if found else f"no key {key_id!r}")
    return 0 if found else 1
