"""The work the service hands to its executor: validating 3D maps and making 2D maps.

These functions run in a worker process or a worker thread, never in the event loop. They take and
return small picklable values: paths and digests in, digests and numbers out. The 2D map files are
written to the blob store by the worker itself, so no image travels back through a process pool.
Decoded octrees of recent versions stay in a small per-process LRU cache.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mapyard.extraction import project_map, slice_map
from mapyard.grid.io import encode_pgm, encode_png, map_yaml, trinary_pixels
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.octree.io import decode_octree, read_bytes
from mapyard.octree.stats import tree_info
from mapyard.octree.tree import OcTree
from mapyard.store.blobs import BlobStore


class _TreeCache:
    """The decoded octrees of the last few map versions, by sha256."""

    def __init__(self, size: int = 4) -> None:
        self.size = size
        self._trees: OrderedDict[str, OcTree] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, sha: str) -> OcTree | None:
        with self._lock:
            tree = self._trees.get(sha)
            if tree is not None:
                self._trees.move_to_end(sha)
            return tree

    def put(self, sha: str, tree: OcTree) -> None:
        with self._lock:
            self._trees[sha] = tree
            self._trees.move_to_end(sha)
            while len(self._trees) > self.size:
                self._trees.popitem(last=False)


TREES = _TreeCache()


def configure_worker(cache_size: int) -> None:
    """Process-pool initializer: size the cache, leave with the parent, load the kernels once."""
    TREES.size = cache_size
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()
    warm_up()


def _exit_with_parent(parent: int) -> None:
    """A server killed with SIGKILL cannot stop its pool: its workers notice and leave."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(0)


def warm_up() -> None:
    """Compile (or load from numba's cache) the extraction kernels on a one-leaf tree."""
    import numpy as np

    tree = OcTree(
        resolution=0.1,
        keys=np.full((1, 3), 32768, np.uint16),
        depths=np.full(1, 16, np.uint8),
        log_odds=np.ones(1, np.float32),
    )
    slice_map(tree, 0.05)
    project_map(tree, 0.0, 0.1)


def _tree(path: str, sha: str, max_bytes: int) -> OcTree:
    tree = TREES.get(sha)
    if tree is None:
        tree = decode_octree(read_bytes(path, max_bytes), path=Path(path).name)
        TREES.put(sha, tree)
    return tree


def inspect_octree(path: str, sha: str, max_bytes: int, name: str) -> dict[str, Any]:
    """Decode and validate an uploaded OctoMap file; its statistics (as ``mapyard info``).

    Raises:
        MapFormatError: truncated, lying or otherwise malformed files; the message names ``name``.
    """
    data = read_bytes(path, max_bytes)
    tree = decode_octree(data, path=name)
    TREES.put(sha, tree)
    return tree_info(tree)


@dataclass(frozen=True, slots=True)
class MapSpec:
    """One 2D map to make: ``kind`` localization (slice at ``z``) or navigation (band)."""

    key: str
    kind: str
    z: float | None
    z_min: float | None
    z_max: float | None
    threshold: float | None
    max_depth: int


@dataclass(frozen=True, slots=True)
class GenerationTask:
    blob_root: str
    map_path: str
    map_sha: str
    max_bytes: int
    specs: tuple[MapSpec, ...]
    delay_s: float = 0.0


@dataclass(frozen=True, slots=True)
class GeneratedMap:
    key: str
    kind: str
    blobs: dict[str, str]
    width: int
    height: int
    resolution: float
    origin: tuple[float, float, float]
    counts: dict[str, int]


def _extract(tree: OcTree, spec: MapSpec) -> OccupancyGrid:
    kw: dict[str, Any] = {"threshold": spec.threshold, "max_depth": spec.max_depth}
    if spec.kind == "localization":
        assert spec.z is not None  # the spec's constructor sets it for slices
        return slice_map(tree, spec.z, **kw)
    assert spec.z_min is not None and spec.z_max is not None
    return project_map(tree, spec.z_min, spec.z_max, **kw)


def encode_grid(grid: OccupancyGrid, kind: str) -> dict[str, bytes]:
    """The files of one 2D map: map_server YAML + PGM, a PNG, and nav_msgs/OccupancyGrid JSON."""
    pixels = trinary_pixels(grid)
    return {
        "yaml": map_yaml(f"{kind}.pgm", grid, "trinary").encode(),
        "pgm": encode_pgm(pixels),
        "png": encode_png(pixels),
        "json": json.dumps(grid.to_message(), separators=(",", ":")).encode(),
    }


def generate(task: GenerationTask) -> list[GeneratedMap]:
    """Make the 2D maps of ``task`` and write their files to the blob store."""
    tree = _tree(task.map_path, task.map_sha, task.max_bytes)
    blobs = BlobStore(task.blob_root)
    made = []
    for spec in task.specs:
        grid = _extract(tree, spec)
        files = {ext: blobs.put(data).sha256 for ext, data in encode_grid(grid, spec.kind).items()}
        x, y, yaw = grid.origin
        made.append(
            GeneratedMap(
                spec.key,
                spec.kind,
                files,
                grid.width,
                grid.height,
                grid.resolution,
                (x, y, yaw),
                grid.counts(),
            )
        )
    if task.delay_s:
        time.sleep(task.delay_s)
    return made
