"""Blob store, migrations, recovery and RDF screening, without a server."""

from __future__ import annotations

import hashlib

import pytest

from mapyard.store.blobs import BlobStore, BlobTooLarge
from mapyard.store.db import Database, Environment, Job, Map2D, MapVersion
from mapyard.store.migrate import tables, upgrade
from mapyard.store.rdf import RdfStore, SemanticError, graph, screened_rdf_xml, semantic_maps
from mapyard.store.recovery import recover
from tests.conftest import data_file


def test_blobs_are_content_addressed_and_atomic(tmp_path):  # type: ignore[no-untyped-def]
    store = BlobStore(tmp_path)
    info = store.put(b"hello")
    assert info.sha256 == hashlib.sha256(b"hello").hexdigest()
    assert store.path(info.sha256).read_bytes() == b"hello"
    assert store.put(b"hello") == info
    staged = store.stage(max_bytes=4)
    with pytest.raises(BlobTooLarge):
        staged.write(b"12345")
    staged.discard()
    assert list(store.tmp.iterdir()) == []
    with pytest.raises(ValueError, match="sha256"):
        store.path("../../etc/passwd")


def test_migrations_are_idempotent(tmp_path):  # type: ignore[no-untyped-def]
    db = Database(f"sqlite:///{tmp_path / 'm.db'}")
    upgrade(db.engine)
    upgrade(db.engine)
    assert {"environments", "map_versions", "maps2d", "events", "alembic_version"} <= tables(
        db.engine
    )
    db.close()


def test_recovery_collects_orphans_and_fails_interrupted_jobs(tmp_path):  # type: ignore[no-untyped-def]
    db = Database(f"sqlite:///{tmp_path / 'r.db'}")
    upgrade(db.engine)
    blobs = BlobStore(tmp_path / "blobs")
    kept = blobs.put(b"map").sha256
    orphan = blobs.put(b"half-made map").sha256
    (blobs.tmp / "up-leftover").write_bytes(b"partial")
    with db.session() as s:
        s.add(Environment(uid="e", name="E"))
        s.flush()
        s.add(
            MapVersion(
                env_uid="e",
                version=1,
                sha256=kept,
                size=3,
                filename="m.bt",
                resolution=0.1,
                stats={},
            )
        )
        s.add(Job(id="j", kind="maps", status="running"))
    report = recover(db, blobs)
    assert report.temporary_files == 1 and report.orphan_blobs == 1
    assert report.interrupted_jobs == 1
    assert blobs.exists(kept) and not blobs.exists(orphan)
    with db.session() as s:
        assert s.get(Job, "j").status == "failed"
        assert s.query(Map2D).count() == 0
    db.close()


def test_semantic_description_is_screened_and_loaded(tmp_path):  # type: ignore[no-untyped-def]
    quads = screened_rdf_xml(data_file("semantic/ias_hospital_room.owl").read_bytes(), "hospital")
    assert semantic_maps(quads) == [
        "http://ias.cs.tum.edu/kb/ias_hospital_room.owl#SemanticEnvironmentMap7635"
    ]
    rdf = RdfStore(tmp_path / "rdf")
    rdf.replace_quads(graph("environments", "h"), quads, [])
    assert graph("environments", "h").value in rdf.graphs()
    bomb = b'<!DOCTYPE r [<!ENTITY a "xxxxxxxx"><!ENTITY b "&a;&a;&a;">]><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">&b;</rdf:RDF>'
    with pytest.raises(SemanticError, match="nested"):
        screened_rdf_xml(bomb, "bomb")
    with pytest.raises(SemanticError, match="RDF/XML"):
        screened_rdf_xml(b"<notrdf><x/></notrdf>", "junk")
