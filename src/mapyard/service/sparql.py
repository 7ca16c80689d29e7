"""The read-only SPARQL endpoint over environments, maps and robots (replaces RoboEarth's SeRQL).

Only queries (SELECT, ASK, CONSTRUCT, DESCRIBE) run: pyoxigraph's ``Store.query`` parses no updates,
and a query naming ``SERVICE`` (federation) is refused before parsing. Results stop at
``max_results`` solutions or triples (the answer says it was truncated) and evaluation stops at the
first solution after the deadline. The default graph is the union of all named graphs, so plain
triple patterns see every description; ``GRAPH ?g`` tells them apart. The usual prefixes
(``roboearth:``, ``knowrob:``, ``rdf:``, ``rdfs:``, ``owl:``, ``xsd:``, ``myr:``, ``srdl2comp:``)
are predeclared.

Known limit: pyoxigraph cannot interrupt the computation of a single solution, so a query whose
first solution takes long runs on in its worker thread after the client got its timeout answer.
"""

from __future__ import annotations

import re
import time
from typing import Any

import pyoxigraph as ox

from mapyard.errors import MapyardError
from mapyard.store.rdf import PREFIXES, RdfStore

_STRIP = re.compile(
    r"""#[^\n]*|"(?:[^"\\\n]|\\.)*"|'(?:[^'\\\n]|\\.)*'|<[^<>"{}|^`\\\s]*>""", re.DOTALL
)
_LONG_STRINGS = re.compile(r'"""(?:[^\\]|\\.)*?"""|\'\'\'(?:[^\\]|\\.)*?\'\'\'', re.DOTALL)
_PROLOGUE = re.compile(r"^\s*(?:(?:PREFIX\s+[^\s:]*:|BASE)\s*)*([A-Za-z]+)", re.IGNORECASE)
_UPDATES = {"INSERT", "DELETE", "LOAD", "CLEAR", "CREATE", "DROP", "ADD", "MOVE", "COPY", "WITH"}


class QueryRefused(MapyardError, ValueError):
    """A SPARQL request that this endpoint does not run (400)."""


class QueryTimeout(MapyardError):
    """The query ran past its time limit (503)."""


def _code_only(query: str) -> str:
    """The query without comments, string literals and IRIs, so keywords can be looked for."""
    return _STRIP.sub(" ", _LONG_STRINGS.sub(" ", query))


def check_query(query: str) -> None:
    """Refuse federation and updates, with a message saying why."""
    if len(query) > 100_000:
        raise QueryRefused("the query is longer than 100 000 characters")
    code = _code_only(query)
    if re.search(r"\bSERVICE\b", code, re.IGNORECASE):
        raise QueryRefused("SERVICE (federated query) is not allowed on this endpoint")
    first = _PROLOGUE.match(code)
    if (first and first.group(1).upper() in _UPDATES) or re.search(
        r";\s*(INSERT|DELETE|LOAD|CLEAR|CREATE|DROP)\b", code, re.IGNORECASE
    ):
        raise QueryRefused(
            "this endpoint is read-only: SPARQL updates are refused (use SELECT, ASK, CONSTRUCT "
            "or DESCRIBE)"
        )


def _term(term: Any) -> dict[str, str]:
    if isinstance(term, ox.NamedNode):
        return {"type": "uri", "value": term.value}
    if isinstance(term, ox.BlankNode):
        return {"type": "bnode", "value": term.value}
    if isinstance(term, ox.Literal):
        out = {"type": "literal", "value": term.value}
        if term.language:
            out["xml:lang"] = term.language
        elif term.datatype.value != "http://www.w3.org/2001/XMLSchema#string":
            out["datatype"] = term.datatype.value
        return out
    return {"type": "triple", "value": str(term)}


def _select(solutions: Any, limit: int, deadline: float) -> dict[str, Any]:
    names = [v.value for v in solutions.variables]
    rows: list[dict[str, Any]] = []
    truncated = False
    for solution in solutions:
        if len(rows) >= limit:
            truncated = True
            break
        if time.monotonic() > deadline:
            raise QueryTimeout("the query ran past its time limit")
        rows.append({n: _term(solution[n]) for n in names if solution[n] is not None})
    return {"head": {"vars": names}, "results": {"bindings": rows}, "truncated": truncated}


def _triples(triples: Any, limit: int, deadline: float) -> tuple[str, bool]:
    lines: list[str] = []
    for triple in triples:
        if len(lines) >= limit:
            return "\n".join(lines) + "\n", True
        if time.monotonic() > deadline:
            raise QueryTimeout("the query ran past its time limit")
        lines.append(f"{triple.subject} {triple.predicate} {triple.object} .")
    return "\n".join(lines) + ("\n" if lines else ""), False


def run_query(rdf: RdfStore, query: str, *, timeout_s: float, max_results: int) -> dict[str, Any]:
    """Evaluate a read-only query; returns ``{"kind": "select"|"ask"|"graph", ...}``."""
    check_query(query)
    deadline = time.monotonic() + timeout_s
    try:
        result = rdf.store.query(query, prefixes=PREFIXES, use_default_graph_as_union=True)
    except SyntaxError as exc:
        raise QueryRefused(f"not a valid SPARQL query: {exc}") from None
    if isinstance(result, ox.QueryBoolean):
        return {"kind": "ask", "json": {"head": {}, "boolean": bool(result)}}
    if isinstance(result, ox.QuerySolutions):
        return {"kind": "select", "json": _select(result, max_results, deadline)}
    text, truncated = _triples(result, max_results, deadline)
    return {"kind": "graph", "ntriples": text, "truncated": truncated}


def selected_values(result: dict[str, Any]) -> list[str]:
    """The values of the first variable of a SELECT result (IRIs or literals)."""
    if result["kind"] != "select":
        raise QueryRefused("a query selecting environments must be a SELECT query")
    doc = result["json"]
    names = doc["head"]["vars"]
    if not names:
        return []
    return [row[names[0]]["value"] for row in doc["results"]["bindings"] if names[0] in row]
