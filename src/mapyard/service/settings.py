"""Application settings: ``MAPYARD_*`` environment variables, or a YAML file.

``Settings()`` reads the environment (``MAPYARD_DATA_DIR``, ``MAPYARD_DATABASE_URL``, ...);
``Settings.from_yaml(path)`` reads a YAML file whose keys are the field names, environment variables
still taking precedence. Never a module-level instance: ``create_app(settings)`` takes one.
"""

from __future__ import annotations

import secrets
from pathlib import Path
from typing import Any, Literal

from pydantic import Field
from pydantic_settings import (
    BaseSettings,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
    YamlConfigSettingsSource,
)

MiB = 1024 * 1024


class Settings(BaseSettings):
    """Configuration of the map service.

    Attributes:
        data_dir: folder holding the SQLite file, the blob store and the RDF store.
        database_url: SQLAlchemy URL of the metadata database (default: SQLite in ``data_dir``),
            e.g. ``postgresql+psycopg://user@host/db``.
        public_url: base URL that links point at (default ``http://host:port``).
        anonymous_read: allow requests without an API key to read.
        max_upload_bytes: largest accepted upload (3D maps, robots, archives).
        executor: ``process`` (a process pool for large inputs, a thread for small ones) or
            ``thread`` (threads only).
        process_workers: size of the process pool.
        inline_max_bytes: 3D maps up to this size are decoded and extracted in a thread of the
            server process, where their decoded trees stay cached.
        sync_wait_s: a map request waits this long for generation before answering 202 + job.
        decoded_cache_size: decoded 3D maps kept per process.
        sparql_timeout_s, sparql_max_results: limits of the SPARQL endpoint.
        webhook_max_attempts, webhook_backoff_s: retries of webhook deliveries (exponential).
        link_secret: key of the signed blob links (default: generated once, kept in data_dir).
        generation_delay_s: testing aid: sleep this long inside each generation after its blobs
            are written and before its rows are committed (for crash tests).
    """

    model_config = SettingsConfigDict(env_prefix="MAPYARD_", extra="forbid")

    data_dir: Path = Path("mapyard-data")
    database_url: str | None = None
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    public_url: str | None = None
    anonymous_read: bool = False
    max_upload_bytes: int = Field(default=256 * MiB, gt=0)
    executor: Literal["process", "thread"] = "process"
    process_workers: int = Field(default=2, ge=1, le=64)
    inline_max_bytes: int = Field(default=64 * MiB, ge=0)
    sync_wait_s: float = Field(default=5.0, ge=0.0)
    decoded_cache_size: int = Field(default=4, ge=1)
    sparql_timeout_s: float = Field(default=10.0, gt=0.0)
    sparql_max_results: int = Field(default=10000, ge=1)
    webhook_max_attempts: int = Field(default=8, ge=1)
    webhook_backoff_s: float = Field(default=1.0, gt=0.0)
    webhook_timeout_s: float = Field(default=10.0, gt=0.0)
    link_secret: str | None = None
    generation_delay_s: float = Field(default=0.0, ge=0.0)

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        yaml_file = _YAML_FILE.get("path")
        sources: list[PydanticBaseSettingsSource] = [init_settings, env_settings]
        if yaml_file is not None:
            sources.append(YamlConfigSettingsSource(settings_cls, yaml_file=yaml_file))
        return tuple(sources)

    @classmethod
    def from_yaml(cls, path: str | Path, **overrides: Any) -> Settings:
        """Settings from a YAML file; ``overrides`` and ``MAPYARD_*`` variables take precedence."""
        _YAML_FILE["path"] = Path(path)
        try:
            return cls(**overrides)
        finally:
            _YAML_FILE.pop("path", None)

    @property
    def resolved_database_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'mapyard.db').resolve()}"

    @property
    def base_url(self) -> str:
        return (self.public_url or f"http://{self.host}:{self.port}").rstrip("/")

    def resolved_link_secret(self) -> bytes:
        """The key of signed links: the setting, else one kept in ``data_dir/link.key``."""
        if self.link_secret:
            return self.link_secret.encode()
        path = self.data_dir / "link.key"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp")
            tmp.write_text(secrets.token_hex(32))
            tmp.chmod(0o600)
            tmp.replace(path)
        return path.read_text().strip().encode()


# The YAML path of the Settings being built, set only during ``from_yaml`` (pydantic-settings
# builds sources in a classmethod, so the path cannot be passed through the constructor).
_YAML_FILE: dict[str, Path] = {}
