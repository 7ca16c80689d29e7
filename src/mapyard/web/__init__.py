"""The web interface: pages for people, served by the map service's own app.

Pages (``pages.py``) are plain HTML shells from ``templates/``; the scripts in ``static/`` fill them
by calling the JSON API with ``fetch`` (an API key from the page's key field, kept in the browser's
``localStorage``, goes along as ``Authorization: Bearer``). 2D maps are shown with Leaflet, served
from the ``xstatic-leaflet`` package under ``/static/leaflet/``: nothing is fetched from outside.

========================  ===================================================================
``/``                     environments: list, search, create
``/environments/{uid}``   3D map versions and statistics, top-down preview, 2D maps, uploads
``/robots``               robots: list, upload (URDF, xacro, SRDL)
``/robots/{id}``          links, laser pose, height band, footprint
``/request``              maps for a robot: environment, robot, laser; both maps side by side
========================  ===================================================================

``mount_web(app)`` adds the pages and static files to the app made by
:func:`mapyard.service.app.create_app`; ``create_web_app(settings)`` is both, as a factory
(``uvicorn --factory mapyard.web:create_web_app``). The service layer cannot call ``mount_web``
itself (imports go downward only): front ends do, as ``mapyard serve``.
"""

from __future__ import annotations

import xstatic.pkg.leaflet as leaflet
from fastapi import FastAPI
from starlette.staticfiles import StaticFiles

from mapyard.service.app import create_app
from mapyard.service.settings import Settings
from mapyard.web.pages import STATIC, router

__all__ = ["create_web_app", "mount_web"]


def mount_web(app: FastAPI) -> None:
    """Add the web pages, Leaflet and the pages' scripts and styles to ``app`` (once)."""
    if getattr(app.state, "web_mounted", False):
        return
    app.state.web_mounted = True
    # Leaflet's mount comes first: Starlette takes the first mount whose prefix matches.
    app.mount("/static/leaflet", StaticFiles(directory=leaflet.BASE_DIR), name="leaflet")
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.include_router(router)


def create_web_app(settings: Settings | None = None) -> FastAPI:
    """The map service over ``settings``' store (default: the environment), with its pages."""
    app = create_app(settings)
    mount_web(app)
    return app
