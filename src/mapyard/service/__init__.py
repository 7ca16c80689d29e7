"""The map service: FastAPI app (``app.create_app``), settings, auth, jobs, events, routers.

What lives where: ``app`` (factory, error mapping), ``settings`` (``MAPYARD_*``), ``auth`` (API
keys), ``jobs`` (executor interface, single flight), ``generation`` (the work run in the executor),
``keys`` (cache keys of 2D maps), ``catalog``/``robot_catalog`` (environments, 3D maps, robots),
``mapreq``/``answers`` (map requests, regeneration, RoboEarth's legacy call), ``sparql``,
``events`` (SSE, webhooks), ``blobserve`` (signed immutable downloads), ``views`` (JSON answers),
``describe`` (RDF kept in step), ``routers/`` (one module per resource), ``client`` (Python client).
"""
