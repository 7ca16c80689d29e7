"""Request bodies of the API, validated at the door (``extra="forbid"``, field constraints)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from mapyard.octree.tree import TREE_DEPTH

ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"
MAX_INLINE = 16 * 1024 * 1024


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class EnvironmentCreate(_Strict):
    """A new environment. ``semantic_owl`` is an OWL (RDF/XML) document describing it."""

    uid: str | None = Field(default=None, pattern=ID_PATTERN)
    name: str = Field(min_length=1, max_length=200)
    description: str = Field(default="", max_length=20000)
    floor: float = Field(default=0.0, allow_inf_nan=False, ge=-1e4, le=1e4)
    semantic_owl: str | None = Field(default=None, max_length=MAX_INLINE)


class ExtractionOptions(_Strict):
    """Extraction options of a map request (see ``mapyard extract``)."""

    threshold: float | None = Field(default=None, gt=0.0, lt=1.0)
    max_depth: int = Field(default=TREE_DEPTH, ge=1, le=TREE_DEPTH)
    clearance: float = Field(default=0.05, ge=0.0, le=10.0, allow_inf_nan=False)


class MapRequest(_Strict):
    """The paper's map request: environments (by UID or SPARQL) and a robot (by id or inline)."""

    environment: str | None = Field(default=None, pattern=ID_PATTERN)
    sparql: str | None = Field(default=None, max_length=100_000)
    robot: str | None = Field(default=None, pattern=ID_PATTERN)
    srdl: str | None = Field(default=None, max_length=MAX_INLINE)
    urdf: str | None = Field(default=None, max_length=MAX_INLINE)
    laser: str | None = Field(default=None, min_length=1, max_length=2000)
    joints: dict[str, float] = Field(default_factory=dict, max_length=1000)
    options: ExtractionOptions = Field(default_factory=ExtractionOptions)

    @model_validator(mode="after")
    def _one_each(self) -> MapRequest:
        if (self.environment is None) == (self.sparql is None):
            raise ValueError("give exactly one of 'environment' (a UID) and 'sparql' (a query)")
        if sum(v is not None for v in (self.robot, self.srdl, self.urdf)) != 1:
            raise ValueError("give exactly one of 'robot' (an id), 'srdl' and 'urdf' (inline)")
        for name, value in self.joints.items():
            if value != value or abs(value) > 1e6:
                raise ValueError(f"joint {name!r} has an impossible position {value!r}")
        return self


class SparqlQuery(_Strict):
    query: str = Field(min_length=1, max_length=100_000)


class WebhookCreate(_Strict):
    """A webhook: ``url`` receives the events named in ``events`` (``*``: all)."""

    url: str = Field(pattern=r"^https?://", max_length=2000)
    events: list[str] = Field(default_factory=lambda: ["*"], min_length=1, max_length=50)
    secret: str | None = Field(default=None, min_length=16, max_length=200)


class LegacyRequest(BaseModel):
    """RoboEarth's ``3dto2dmap`` body: numbers as strings, as its clients send them."""

    model_config = ConfigDict(extra="ignore")

    env: str = Field(pattern=ID_PATTERN)
    z_min: str = Field(max_length=64)
    z_max: str = Field(max_length=64)

    def heights(self) -> tuple[float, float]:
        values = []
        for name in ("z_min", "z_max"):
            text = getattr(self, name)
            try:
                value = float(text)
            except ValueError:
                raise ValueError(f"{name} must be a number in a string, got {text!r}") from None
            if value != value or abs(value) > 1e4:
                raise ValueError(f"{name} must be a finite height in metres, got {text!r}")
            values.append(value)
        return values[0], values[1]


def problem(status: int, message: str, **extra: Any) -> dict[str, Any]:
    """The error body every route uses: ``{"error": {"status", "message", ...}}``."""
    return {"error": {"status": status, "message": message, **extra}}
