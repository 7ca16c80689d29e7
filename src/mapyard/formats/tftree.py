"""A tf tree gathered from a log's ``/tf`` and ``/tf_static`` messages, for the laser's mount.

Each transform parent → child keeps its first value (static transforms have only one), its count
and how far it moved from that first value: a mount that moves (a tilting laser) is reported,
not silently averaged. Frame names arrive without their old leading slash (see ``rosmsg``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mapyard.formats.rosmsg import frame_name, transform_matrix

F64 = NDArray[np.float64]


@dataclass(slots=True)
class Edge:
    """One transform parent → child over the log.

    Attributes:
        first: (tx, ty, tz, qx, qy, qz, qw) of its first message, metres.
        count: messages seen. static: came on ``/tf_static``.
        moved, turned: largest distance (m) and rotation (rad) from the first value.
    """

    first: tuple[float, ...]
    count: int = 1
    static: bool = False
    moved: float = 0.0
    turned: float = 0.0

    def update(self, v: tuple[float, ...]) -> None:
        f = self.first
        self.count += 1
        self.moved = max(self.moved, math.dist(f[:3], v[:3]))
        dot = min(1.0, abs(sum(a * b for a, b in zip(f[3:], v[3:], strict=True))))
        self.turned = max(self.turned, 2.0 * math.acos(dot))

    def matrix(self) -> F64:
        """(4, 4) ``T_parent_child`` of the first value."""
        return transform_matrix(self.first[:3], self.first[3:])


@dataclass(slots=True)
class TfTree:
    """Transforms by (parent, child); the first parent of a frame wins, others are listed."""

    edges: dict[tuple[str, str], Edge] = field(default_factory=dict)
    parent: dict[str, str] = field(default_factory=dict)
    conflicts: list[tuple[str, str, str]] = field(default_factory=list)  # child, kept, other

    def add(self, transform: Any, static: bool) -> None:
        """Take one geometry_msgs/TransformStamped."""
        key = (frame_name(transform.header.frame_id), frame_name(transform.child_frame_id))
        t, q = transform.transform.translation, transform.transform.rotation
        values = (t.x, t.y, t.z, q.x, q.y, q.z, q.w)
        edge = self.edges.get(key)
        if edge is not None:
            edge.update(values)
            return
        self.edges[key] = Edge(values, static=static)
        parent, child = key
        if child not in self.parent:
            self.parent[child] = parent
        else:
            self.conflicts.append((child, self.parent[child], parent))

    def chain(self, frame: str) -> list[str]:
        """``[frame, its parent, ..., the root]`` (stops at a cycle)."""
        out = [frame]
        while out[-1] in self.parent and self.parent[out[-1]] not in out:
            out.append(self.parent[out[-1]])
        return out

    def transform(self, chain: list[str], base: str) -> tuple[F64, list[tuple[str, str, Edge]]]:
        """(4, 4) ``T_base_frame`` for ``frame = chain[0]``, and the edges on it that move.

        An edge moves if it strayed more than 1 mm or 0.1° from its first value.
        """
        t = np.eye(4)
        moving = []
        for child, parent in pairwise(chain[: chain.index(base) + 1]):
            edge = self.edges[(parent, child)]
            t = edge.matrix() @ t
            if edge.moved > 1e-3 or edge.turned > math.radians(0.1):
                moving.append((parent, child, edge))
        return t, moving
