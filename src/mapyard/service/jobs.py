"""Work outside the event loop: the executor interface, and jobs with single flight.

An :class:`Executor` runs a plain function on picklable arguments and is awaited; handlers never see
which engine runs it. :class:`LocalExecutor` (the default) runs heavy work in a process pool and
small work (``heavy=False``: inputs below ``inline_max_bytes``, whose decoded trees stay cached in
the server process) in a thread pool. A distributed engine (Dask's ``Client.submit`` with
``asynchronous=True``) fits the same two methods.

:class:`Jobs` gives every piece of work a job id, runs identical work (same key) once while it is in
flight, and writes a job row to the database when a client is told to poll it (202), so its status
survives the request; rows left running by a killed server are failed at the next start.
"""

from __future__ import annotations

import asyncio
import multiprocessing
import uuid
from collections.abc import Awaitable, Callable
from concurrent.futures import Executor as _PoolExecutor
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Protocol, TypeVar

from mapyard.service.generation import configure_worker
from mapyard.store.db import Database, Job, utcnow

T = TypeVar("T")


class Executor(Protocol):
    """Runs ``fn(*args)`` away from the event loop."""

    async def run(self, fn: Callable[..., T], *args: Any, heavy: bool = False) -> T: ...

    def close(self) -> None: ...


class LocalExecutor:
    """Process pool for heavy work (``kind="process"``), threads for the rest."""

    def __init__(self, kind: str = "process", process_workers: int = 2, cache_size: int = 4):
        self._kind = kind
        self._workers = process_workers
        self._cache_size = cache_size
        self._threads = ThreadPoolExecutor(max_workers=4, thread_name_prefix="mapyard-work")
        self._processes: _PoolExecutor | None = self._new_pool() if kind == "process" else None

    def _new_pool(self) -> _PoolExecutor:
        return ProcessPoolExecutor(
            self._workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=configure_worker,
            initargs=(self._cache_size,),
        )

    async def run(self, fn: Callable[..., T], *args: Any, heavy: bool = False) -> T:
        pool = self._processes if heavy and self._processes is not None else self._threads
        loop = asyncio.get_running_loop()
        try:
            return await loop.run_in_executor(pool, fn, *args)
        except BrokenProcessPool:
            # a worker died (killed, out of memory): the next task gets a fresh pool
            self._processes = self._new_pool()
            raise

    def close(self) -> None:
        self._threads.shutdown(wait=False, cancel_futures=True)
        if self._processes is not None:
            self._processes.shutdown(wait=False, cancel_futures=True)


@dataclass
class JobState:
    id: str
    kind: str
    status: str = "running"
    progress: float = 0.0
    result: dict[str, Any] | None = None
    error: str | None = None
    persisted: bool = False
    exception: BaseException | None = field(default=None, repr=False)
    task: asyncio.Task[Any] | None = field(default=None, repr=False)

    def as_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "kind": self.kind,
            "status": self.status,
            "progress": self.progress,
            "result": self.result,
            "error": self.error,
        }


class Jobs:
    """Jobs by id; work with the same key runs once while in flight (single flight)."""

    def __init__(self, db: Database, run_sync: Callable[..., Awaitable[Any]]) -> None:
        self._db = db
        self._run_sync = run_sync
        self._flights: dict[str, JobState] = {}
        self._jobs: dict[str, JobState] = {}
        self._lock = asyncio.Lock()

    def start(
        self, key: str, kind: str, work: Callable[[JobState], Awaitable[dict[str, Any]]]
    ) -> JobState:
        """The job running ``key``, started now with ``work(job)`` unless one is in flight."""
        running = self._flights.get(key)
        if running is not None:
            return running
        job = JobState(uuid.uuid4().hex, kind)
        self._flights[key] = job
        self._jobs[job.id] = job
        job.task = asyncio.create_task(self._run(key, job, work))
        return job

    async def _run(
        self, key: str, job: JobState, work: Callable[[JobState], Awaitable[dict[str, Any]]]
    ) -> None:
        try:
            job.result = await work(job)
            job.status, job.progress = "done", 1.0
        except Exception as exc:  # the job's outcome: kept for whoever waits or polls
            job.status, job.error, job.exception = "failed", str(exc), exc
        finally:
            self._flights.pop(key, None)
            if job.persisted:
                async with self._lock:
                    await self._run_sync(self._save, job)
            if len(self._jobs) > 10000:
                for old in [j for j in self._jobs.values() if j.status != "running"][:5000]:
                    self._jobs.pop(old.id, None)

    async def wait(self, job: JobState, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds; whether the job has finished."""
        assert job.task is not None  # set by start()
        done, _ = await asyncio.wait({job.task}, timeout=timeout)
        return bool(done)

    async def persist(self, job: JobState) -> None:
        """Write the job's row, so that clients can poll it (and it outlives the process)."""
        async with self._lock:
            job.persisted = True
            await self._run_sync(self._save, job)

    def _save(self, job: JobState) -> None:
        with self._db.session() as session:
            row = session.get(Job, job.id) or Job(id=job.id, kind=job.kind, created_at=utcnow())
            row.status, row.progress = job.status, job.progress
            row.result, row.error, row.updated_at = job.result, job.error, utcnow()
            session.add(row)

    def get(self, job_id: str) -> dict[str, Any] | None:
        job = self._jobs.get(job_id)
        if job is not None:
            return job.as_dict()
        with self._db.session() as session:
            row = session.get(Job, job_id)
            if row is None:
                return None
            state = JobState(row.id, row.kind, row.status, row.progress, row.result, row.error)
            return state.as_dict()
