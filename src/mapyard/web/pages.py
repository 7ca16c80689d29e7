"""The routes of the pages: HTML shells rendered once, filled in the browser from the JSON API.

Each page is ``templates/layout.html`` around ``templates/<name>.html``, with the page's script
``static/<name>.js``. The only per-request part is the id in the path (an environment's UID, a
robot's id), checked against the API's id pattern and escaped into ``data-id``. The pages carry a
Content-Security-Policy that allows only this origin: no script, style or image from elsewhere.
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import HTMLResponse

from mapyard import __version__
from mapyard.service.schemas import ID_PATTERN
from mapyard.store.rdf import GRAPH_BASE, RESOURCE_BASE

HERE = Path(__file__).parent
TEMPLATES = HERE / "templates"
STATIC = HERE / "static"
ID = re.compile(ID_PATTERN)

HEADERS = {
    "content-security-policy": (
        "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; object-src 'none'; "
        "base-uri 'none'; form-action 'self'; frame-ancestors 'none'"
    ),
    "x-content-type-options": "nosniff",
    # Download links are capabilities (signed URLs): never hand them on in a Referer header.
    "referrer-policy": "no-referrer",
    "cache-control": "no-cache",
}
LEAFLET = (
    '<link rel="stylesheet" href="/static/leaflet/leaflet.css">',
    '<script src="/static/leaflet/leaflet.js"></script>',
)


@dataclass(frozen=True, slots=True)
class Page:
    """A page: its template and script name, its title, whether it shows maps (Leaflet)."""

    name: str
    title: str
    maps: bool = False


ENVIRONMENTS = Page("environments", "Environments")
ENVIRONMENT = Page("environment", "Environment", maps=True)
ROBOTS = Page("robots", "Robots")
ROBOT = Page("robot", "Robot")
REQUEST = Page("request", "Request maps", maps=True)
NOT_FOUND = Page("notfound", "Not found")


@cache
def _shell(page: Page) -> str:
    """The page's HTML with ``{{id}}`` left to fill."""
    layout = (TEMPLATES / "layout.html").read_text(encoding="utf-8")
    body = (TEMPLATES / f"{page.name}.html").read_text(encoding="utf-8")
    css, js = LEAFLET if page.maps else ("", "")
    fields = {
        "title": html.escape(page.title),
        "page": page.name,
        "version": html.escape(__version__),
        "leaflet_css": css,
        "leaflet_js": js,
        "resource_base": html.escape(RESOURCE_BASE),
        "graph_base": html.escape(GRAPH_BASE),
        "body": body,
    }
    for name, value in fields.items():
        layout = layout.replace("{{" + name + "}}", value)
    return layout


def render(page: Page, ident: str = "") -> HTMLResponse:
    """The page for ``ident`` (an id already checked against ``ID_PATTERN``, or empty)."""
    text = _shell(page).replace("{{id}}", html.escape(ident))
    return HTMLResponse(text, headers=HEADERS)


router = APIRouter(include_in_schema=False)


@router.get("/")
async def environments_page() -> HTMLResponse:
    return render(ENVIRONMENTS)


@router.get("/environments/{uid}")
async def environment_page(uid: str) -> HTMLResponse:
    return render(ENVIRONMENT, uid) if ID.match(uid) else _bad_id()


@router.get("/robots")
async def robots_page() -> HTMLResponse:
    return render(ROBOTS)


@router.get("/robots/{robot_id}")
async def robot_page(robot_id: str) -> HTMLResponse:
    return render(ROBOT, robot_id) if ID.match(robot_id) else _bad_id()


@router.get("/request")
async def request_page() -> HTMLResponse:
    return render(REQUEST)


def _bad_id() -> HTMLResponse:
    """An id no environment or robot can have: 404, with the page's script saying so."""
    response = render(NOT_FOUND)
    response.status_code = 404
    return response
