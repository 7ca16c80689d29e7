"""Extraction settings as one validated model (what a CLI run records next to its outputs)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from mapyard.extraction.robot_maps import DEFAULT_CLEARANCE
from mapyard.octree.tree import TREE_DEPTH


class ExtractionConfig(BaseModel):
    """Parameters of 3D-to-2D extraction.

    Attributes:
        threshold: occupancy probability at or above which a leaf is occupied (None: the tree's).
        max_depth: octree depth of the 2D cells (16: the tree's resolution; each step halves it).
        floor: height of the environment's floor in the map frame, metres.
        clearance: lowest height above the floor that counts as an obstacle, metres.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    threshold: float | None = Field(default=None, gt=0.0, lt=1.0)
    max_depth: int = Field(default=TREE_DEPTH, ge=1, le=TREE_DEPTH)
    floor: float = Field(default=0.0, allow_inf_nan=False)
    clearance: float = Field(default=DEFAULT_CLEARANCE, ge=0.0, allow_inf_nan=False)
