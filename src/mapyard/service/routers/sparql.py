"""``POST /api/v1/sparql``: read-only SPARQL over environments, maps and robots."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Request
from fastapi.responses import Response

from mapyard.service.routers.deps import READ, context, json_response
from mapyard.service.schemas import SparqlQuery
from mapyard.service.sparql import QueryRefused, QueryTimeout, run_query

router = APIRouter(tags=["sparql"])
FORMS = ("application/sparql-query", "application/x-www-form-urlencoded")


async def _query_text(request: Request) -> str:
    kind = request.headers.get("content-type", "").split(";")[0].strip()
    if kind == "application/sparql-query":
        return (await request.body()).decode("utf-8", errors="replace")
    if kind == "application/x-www-form-urlencoded":
        form = await request.form()
        value = form.get("query")
        if not isinstance(value, str):
            raise QueryRefused("the form needs a 'query' field")
        return value
    return SparqlQuery.model_validate_json(await request.body()).query


@router.post(
    "/api/v1/sparql",
    dependencies=READ,
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {"schema": SparqlQuery.model_json_schema()},
                "application/sparql-query": {"schema": {"type": "string"}},
            },
        }
    },
)
async def sparql(request: Request) -> Response:
    """SELECT/ASK (SPARQL JSON results) or CONSTRUCT/DESCRIBE (N-Triples); SERVICE refused."""
    ctx = context(request)
    query = await _query_text(request)
    s = ctx.settings
    try:
        result = await asyncio.wait_for(
            ctx.run(
                run_query,
                ctx.rdf,
                query,
                timeout_s=s.sparql_timeout_s,
                max_results=s.sparql_max_results,
            ),
            timeout=s.sparql_timeout_s + 1.0,
        )
    except TimeoutError:
        raise QueryTimeout(f"the query ran past the time limit of {s.sparql_timeout_s} s") from None
    if result["kind"] == "graph":
        headers = {"x-mapyard-truncated": str(result["truncated"]).lower()}
        return Response(result["ntriples"], media_type="application/n-triples", headers=headers)
    response = json_response(result["json"])
    response.headers["content-type"] = "application/sparql-results+json"
    return response
