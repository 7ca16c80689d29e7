"""Cache keys of generated 2D maps: exactly what determines a map, nothing else.

Extraction compares heights with integer voxel faces in key space (``mapyard.extraction.project``):
a leaf takes part in a slice at key height ``u`` iff ``bottom <= u < top``, and in a band
``(u_lo, u_hi)`` iff ``bottom < u_hi`` and ``top > u_lo``, with ``bottom`` and ``top`` integers
(also after coarsening to ``max_depth``). For integers those tests are equivalent to
``bottom <= floor(u)``, ``top > floor(u)``, ``bottom < ceil(u_hi)`` and ``top > floor(u_lo)``. So
a slice depends on the height only through the layer ``floor(u)`` and a band only through
``(floor(u_lo), ceil(u_hi))``, where ``u`` is the core's own ``height_to_key`` (with its snapping
to faces). Robots whose lasers sit in the same voxel layer therefore share their localization map,
and robots whose bands cover the same layers share their navigation map.

The threshold enters as the float32 log-odds the extraction compares with (``None`` is the tree's
own, the default sensor model's 0.5, which the service always decodes with).
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any

import numpy as np

from mapyard.extraction import height_to_key
from mapyard.octree.tree import DEFAULT_SENSOR_MODEL, TREE_DEPTH, empty_tree, logodds

ALGORITHM_VERSION = 1
"""Bump when extraction or the encoders change their output: stored maps then stop matching."""


def threshold_key(threshold: float | None) -> str:
    """The float32 log-odds the extraction compares with, as text."""
    prob = DEFAULT_SENSOR_MODEL.occupancy_threshold if threshold is None else threshold
    return repr(float(np.float32(logodds(float(prob)))))


def _digest(fields: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()


def slice_fields(
    map_sha: str, resolution: float, z: float, threshold: float | None, max_depth: int
) -> dict[str, Any]:
    """What determines the slice of map ``map_sha`` at height ``z`` (metres, map frame)."""
    probe = empty_tree(resolution)
    return {
        "algorithm": ALGORITHM_VERSION,
        "kind": "slice",
        "map": map_sha,
        "layer": math.floor(height_to_key(probe, z)),
        "threshold": threshold_key(threshold),
        "max_depth": int(max_depth),
    }


def band_fields(
    map_sha: str,
    resolution: float,
    z_min: float,
    z_max: float,
    threshold: float | None,
    max_depth: int,
) -> dict[str, Any]:
    """What determines the projection of map ``map_sha`` over ``(z_min, z_max)``."""
    probe = empty_tree(resolution)
    return {
        "algorithm": ALGORITHM_VERSION,
        "kind": "band",
        "map": map_sha,
        "lo": math.floor(height_to_key(probe, z_min, "z_min")),
        "hi": math.ceil(height_to_key(probe, z_max, "z_max")),
        "threshold": threshold_key(threshold),
        "max_depth": int(max_depth),
    }


def map_key(fields: dict[str, Any]) -> str:
    """sha256 (hex) of the canonical fields."""
    return _digest(fields)


def recipe_key(env_uid: str, params: dict[str, Any]) -> str:
    """Identity of a set of extraction heights asked for an environment."""
    return _digest({"env": env_uid, **params})[:32]


def default_max_depth() -> int:
    return TREE_DEPTH
