"""Startup checks that bring the store back to a consistent state after a crash (even SIGKILL).

Order of writes everywhere: blob (temporary file, fsync, rename) -> database row (commit) -> RDF
description -> event. So after a crash there can be: temporary files (removed), blobs no row names
(removed: they were never visible), job rows still marked running (failed, with a message saying
to ask again), and missing RDF descriptions (rewritten by the service from the rows). A row whose
blob is missing can only come from outside damage; such 2D maps are dropped (they are regenerated
on demand) and reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from sqlalchemy import delete, select, update

from mapyard.store.blobs import BlobStore
from mapyard.store.db import Database, Environment, Job, Map2D, MapVersion, Robot, utcnow

INTERRUPTED = "interrupted: the server stopped while this job ran; send the request again"


@dataclass
class RecoveryReport:
    temporary_files: int = 0
    orphan_blobs: int = 0
    interrupted_jobs: int = 0
    dropped_maps2d: list[str] = field(default_factory=list)
    damaged_map_versions: list[int] = field(default_factory=list)


def referenced_blobs(db: Database) -> set[str]:
    """Every sha256 a row names."""
    found: set[str] = set()
    with db.session() as s:
        found.update(s.scalars(select(MapVersion.sha256)))
        for row in s.execute(select(Robot.source_sha, Robot.srdl_sha, Robot.meshes_sha)):
            found.update(v for v in row if v)
        found.update(v for v in s.scalars(select(Environment.semantic_sha)) if v)
        grids = select(Map2D.yaml_sha, Map2D.pgm_sha, Map2D.png_sha, Map2D.json_sha)
        for files in s.execute(grids):
            found.update(files)
    return found


def _drop_damaged(db: Database, blobs: BlobStore, report: RecoveryReport) -> None:
    with db.session() as s:
        for row in s.scalars(select(Map2D)):
            shas = (row.yaml_sha, row.pgm_sha, row.png_sha, row.json_sha)
            if not all(blobs.exists(sha) for sha in shas):
                report.dropped_maps2d.append(row.key)
                s.delete(row)
        for version in s.scalars(select(MapVersion)):
            if not blobs.exists(version.sha256):
                report.damaged_map_versions.append(version.id)


def recover(db: Database, blobs: BlobStore, *, collect_garbage: bool = True) -> RecoveryReport:
    """Run every startup check; returns what was found and repaired."""
    report = RecoveryReport(temporary_files=blobs.clean_temporary())
    with db.session() as s:
        result = s.execute(
            update(Job)
            .where(Job.status.in_(("queued", "running")))
            .values(status="failed", error=INTERRUPTED, updated_at=utcnow())
        )
        report.interrupted_jobs = int(getattr(result, "rowcount", 0) or 0)
    _drop_damaged(db, blobs, report)
    if collect_garbage:
        keep = referenced_blobs(db)
        for sha in list(blobs.all()):
            if sha not in keep:
                blobs.delete(sha)
                report.orphan_blobs += 1
    return report


def forget_jobs_older_than(db: Database, days: float) -> None:
    """Housekeeping: drop finished job rows older than ``days``."""
    import datetime as dt

    cutoff = utcnow() - dt.timedelta(days=days)
    with db.session() as s:
        s.execute(delete(Job).where(Job.updated_at < cutoff, Job.status != "running"))
