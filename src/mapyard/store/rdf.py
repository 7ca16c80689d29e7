"""The RDF store: an embedded pyoxigraph store on disk, one named graph per described thing.

Graphs (``GRAPH_BASE`` + ``environments/<uid>``, ``maps/<uid>/<version>``, ``maps2d/<key>``,
``robots/<id>``) are replaced whole, so a description can be rewritten from the metadata database
at any time (``recovery`` does, for descriptions a killed server did not finish). The vocabulary is
RoboEarth's (``roboearth:OctoMap``, ``roboearth:OccupancyGridMap``, ``roboearth:linkToMapFile``,
``roboearth:linkToImageFile``, ``roboearth:creationDateTime``), KnowRob's ``knowrob:describedInMap``
from an environment to its maps, and mapyard's ``myr:`` terms for what RoboEarth had no word for.

Outside RDF/XML (semantic descriptions, SRDL) is screened by ``mapyard.robot._xml`` first:
pyoxigraph expands nested entities without a limit, so text reaches it only re-serialised without
any DTD.
"""

from __future__ import annotations

import datetime as dt
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pyoxigraph as ox

from mapyard.errors import MapyardError, RobotModelError
from mapyard.robot._xml import parse_xml, to_plain_xml

ROBOEARTH = "http://www.roboearth.org/kb/roboearth.owl#"
KNOWROB = "http://ias.cs.tum.edu/kb/knowrob.owl#"
RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"
RDFS = "http://www.w3.org/2000/01/rdf-schema#"
XSD = "http://www.w3.org/2001/XMLSchema#"
MYR = "https://mapyard.dev/ns/map#"
RESOURCE_BASE = "https://mapyard.dev/"
GRAPH_BASE = "https://mapyard.dev/graph/"
XML_BASE = "{http://www.w3.org/XML/1998/namespace}base"
SEMANTIC_MAX_BYTES = 16 * 1024 * 1024

PREFIXES = {
    "roboearth": ROBOEARTH,
    "knowrob": KNOWROB,
    "rdf": "http://www.w3.org/1999/02/22-rdf-syntax-ns#",
    "rdfs": RDFS,
    "owl": "http://www.w3.org/2002/07/owl#",
    "xsd": XSD,
    "myr": MYR,
    "srdl2comp": "http://ias.cs.tum.edu/kb/srdl2-comp.owl#",
}


class SemanticError(MapyardError, ValueError):
    """A semantic description (OWL, RDF/XML) is malformed or hostile."""


def environment_iri(uid: str) -> str:
    return f"{RESOURCE_BASE}environments/{uid}"


def map_iri(uid: str, version: int) -> str:
    return f"{RESOURCE_BASE}environments/{uid}/maps/{version}"


def map2d_iri(key: str) -> str:
    return f"{RESOURCE_BASE}maps2d/{key}"


def robot_iri(robot_id: str) -> str:
    return f"{RESOURCE_BASE}robots/{robot_id}"


def graph(kind: str, *parts: str | int) -> ox.NamedNode:
    return ox.NamedNode(GRAPH_BASE + "/".join([kind, *map(str, parts)]))


def _lit(value: Any) -> ox.Literal:
    if isinstance(value, bool):
        return ox.Literal(str(value).lower(), datatype=ox.NamedNode(XSD + "boolean"))
    if isinstance(value, int):
        return ox.Literal(str(value), datatype=ox.NamedNode(XSD + "integer"))
    if isinstance(value, float):
        return ox.Literal(repr(value), datatype=ox.NamedNode(XSD + "double"))
    if isinstance(value, dt.datetime):
        return ox.Literal(value.isoformat(), datatype=ox.NamedNode(XSD + "dateTime"))
    return ox.Literal(str(value))


def screened_rdf_xml(
    text: bytes, source: str, max_bytes: int = SEMANTIC_MAX_BYTES
) -> list[ox.Quad]:
    """Quads of an RDF/XML document after screening (no DTD, no external or nested entities)."""
    try:
        root = parse_xml(text, source, max_bytes=max_bytes)
        plain = to_plain_xml(root, source)
    except RobotModelError as exc:
        raise SemanticError(str(exc)) from None
    base = root.get(XML_BASE) or RESOURCE_BASE
    try:
        return list(ox.parse(plain, format=ox.RdfFormat.RDF_XML, base_iri=base))
    except (SyntaxError, ValueError) as exc:
        raise SemanticError(f"{source}: not valid RDF/XML: {exc}") from None


class RdfStore:
    """Named graphs in an on-disk pyoxigraph store (in memory when ``path`` is None)."""

    def __init__(self, path: str | os.PathLike[str] | None) -> None:
        if path is not None:
            Path(path).mkdir(parents=True, exist_ok=True)
        self.store = ox.Store(None if path is None else str(path))

    def replace(self, name: ox.NamedNode, triples: Iterable[tuple[Any, Any, Any]]) -> None:
        """Replace graph ``name`` by ``triples`` (subject, predicate, object as terms or IRIs)."""
        self.replace_quads(name, (), triples)

    def replace_quads(
        self, name: ox.NamedNode, quads: Iterable[ox.Quad], extra: Iterable[tuple[Any, Any, Any]]
    ) -> None:
        """Replace graph ``name`` by parsed ``quads`` (their graph ignored) plus ``extra``."""
        own = [ox.Quad(q.subject, q.predicate, q.object, name) for q in quads]
        own += [ox.Quad(_node(s), _node(p), _term(o), name) for s, p, o in extra]
        if self.has(name):
            self.store.remove_graph(name)
        self.store.extend(own)
        self.store.add_graph(name)

    def drop(self, name: ox.NamedNode) -> None:
        if self.has(name):
            self.store.remove_graph(name)

    def has(self, name: ox.NamedNode) -> bool:
        return name in set(self.store.named_graphs())

    def graphs(self) -> set[str]:
        return {g.value for g in self.store.named_graphs() if isinstance(g, ox.NamedNode)}

    def flush(self) -> None:
        self.store.flush()


def _node(value: Any) -> Any:
    return ox.NamedNode(value) if isinstance(value, str) else value


def _term(value: Any) -> Any:
    if isinstance(value, ox.NamedNode | ox.BlankNode | ox.Literal):
        return value
    if isinstance(value, Iri):
        return ox.NamedNode(value.iri)
    return _lit(value)


class Iri:
    """Marks a string object as an IRI (plain strings become literals)."""

    __slots__ = ("iri",)

    def __init__(self, iri: str) -> None:
        self.iri = iri


def environment_triples(env: Any, semantic_maps: Iterable[str] = ()) -> list[tuple[Any, Any, Any]]:
    """RDF of an environment row: label, comment, floor, and its semantic maps."""
    e = environment_iri(env.uid)
    triples: list[tuple[Any, Any, Any]] = [
        (e, RDF_TYPE, Iri(ROBOEARTH + "EnvironmentSpecification")),
        (e, RDFS + "label", env.name),
        (e, MYR + "uid", env.uid),
        (e, MYR + "floorHeight", float(env.floor)),
        (e, ROBOEARTH + "creationDateTime", env.created_at),
    ]
    if env.description:
        triples.append((e, RDFS + "comment", env.description))
    triples += [(e, KNOWROB + "describedInMap", Iri(m)) for m in semantic_maps]
    return triples


def semantic_maps(quads: Iterable[ox.Quad]) -> list[str]:
    """IRIs of the ``knowrob:SemanticEnvironmentMap`` individuals among ``quads``."""
    kinds = {
        KNOWROB + "SemanticEnvironmentMap",
        "http://knowrob.org/kb/knowrob.owl#SemanticEnvironmentMap",
    }
    return sorted(
        {
            q.subject.value
            for q in quads
            if q.predicate.value == RDF_TYPE
            and isinstance(q.subject, ox.NamedNode)
            and getattr(q.object, "value", None) in kinds
        }
    )


def octomap_triples(version: Any, link: str) -> list[tuple[Any, Any, Any]]:
    """RoboEarth's description of a 3D map version (``roboearth:OctoMap``, ``linkToMapFile``)."""
    m = map_iri(version.env_uid, version.version)
    return [
        (m, RDF_TYPE, Iri(ROBOEARTH + "OctoMap")),
        (m, ROBOEARTH + "linkToMapFile", link),
        (m, ROBOEARTH + "creationDateTime", version.created_at),
        (m, MYR + "mapVersion", int(version.version)),
        (m, MYR + "sha256", version.sha256),
        (m, MYR + "resolution", float(version.resolution)),
        (environment_iri(version.env_uid), KNOWROB + "describedInMap", Iri(m)),
    ]


def grid_triples(row: Any, env_uid: str, version: int, links: dict[str, str]) -> list[Any]:
    """RoboEarth's description of a 2D map (``roboearth:OccupancyGridMap``)."""
    g = map2d_iri(row.key)
    p = row.params
    triples: list[tuple[Any, Any, Any]] = [
        (g, RDF_TYPE, Iri(ROBOEARTH + "OccupancyGridMap")),
        (g, ROBOEARTH + "linkToMapFile", links["yaml"]),
        (g, ROBOEARTH + "linkToImageFile", links["pgm"]),
        (g, ROBOEARTH + "creationDateTime", row.created_at),
        (g, MYR + "mapKind", row.kind),
        (g, MYR + "derivedFrom", Iri(map_iri(env_uid, version))),
        (g, MYR + "resolution", float(row.resolution)),
        (environment_iri(env_uid), KNOWROB + "describedInMap", Iri(g)),
    ]
    for name in ("z", "z_min", "z_max"):
        if p.get(name) is not None:
            triples.append((g, MYR + name.replace("_", ""), float(p[name])))
    return triples
