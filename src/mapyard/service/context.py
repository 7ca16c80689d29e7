"""Everything a request handler needs, built once per app by ``create_app`` (no globals)."""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

from starlette.concurrency import run_in_threadpool

from mapyard.robot import RobotModel
from mapyard.service.auth import Authenticator
from mapyard.service.blobserve import BlobServer, Links
from mapyard.service.events import EventBus
from mapyard.service.jobs import Executor, Jobs, LocalExecutor
from mapyard.service.settings import Settings
from mapyard.store.blobs import BlobStore
from mapyard.store.db import Database
from mapyard.store.migrate import upgrade
from mapyard.store.rdf import RdfStore
from mapyard.store.recovery import RecoveryReport, recover

log = logging.getLogger("mapyard.service")


class Lru:
    """A small thread-safe LRU mapping."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._items: OrderedDict[Any, Any] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Any) -> Any:
        with self._lock:
            value = self._items.get(key)
            if value is not None:
                self._items.move_to_end(key)
            return value

    def put(self, key: Any, value: Any) -> None:
        with self._lock:
            self._items[key] = value
            self._items.move_to_end(key)
            while len(self._items) > self.size:
                self._items.popitem(last=False)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()


@dataclass
class Context:
    """The service's parts. ``generation`` counts writes; cached answers carry the count they
    were made at and are only reused while it is unchanged."""

    settings: Settings
    db: Database
    blobs: BlobStore
    rdf: RdfStore
    links: Links
    executor: Executor
    jobs: Jobs
    events: EventBus
    auth: Authenticator
    blob_server: BlobServer
    robots: Lru = field(default_factory=lambda: Lru(64))
    answers: Lru = field(default_factory=lambda: Lru(4096))
    generation: int = 0
    recovery: RecoveryReport | None = None

    async def run(self, fn: Any, *args: Any, **kwargs: Any) -> Any:
        """``fn(*args)`` in a worker thread (database and disk work: short, but blocking)."""
        return await run_in_threadpool(fn, *args, **kwargs)

    def changed(self) -> None:
        """Something stored changed: cached answers are stale."""
        self.generation += 1

    def robot_model(self, robot_id: str) -> RobotModel | None:
        model: RobotModel | None = self.robots.get(robot_id)
        return model


def build_context(settings: Settings, executor: Executor | None = None) -> Context:
    """Open (and migrate, and recover) the store under ``settings``."""
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    db = Database(settings.resolved_database_url)
    upgrade(db.engine)
    blobs = BlobStore(settings.data_dir / "blobs")
    report = recover(db, blobs)
    if any((report.temporary_files, report.orphan_blobs, report.interrupted_jobs)):
        log.warning("recovered the store: %s", report)
    links = Links(settings.resolved_link_secret(), settings.base_url)
    run_sync = run_in_threadpool
    return Context(
        settings=settings,
        db=db,
        blobs=blobs,
        rdf=RdfStore(settings.data_dir / "rdf"),
        links=links,
        executor=executor
        or LocalExecutor(settings.executor, settings.process_workers, settings.decoded_cache_size),
        jobs=Jobs(db, run_sync),
        events=EventBus(
            db,
            run_sync,
            max_attempts=settings.webhook_max_attempts,
            backoff_s=settings.webhook_backoff_s,
            timeout_s=settings.webhook_timeout_s,
        ),
        auth=Authenticator(db, settings.anonymous_read),
        blob_server=BlobServer(blobs, links),
        recovery=report,
    )
