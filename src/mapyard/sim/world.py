"""The simulated world: the base map's walls, static objects and moving agents (map frame).

Static objects become arrays of counter-clockwise polygon edges (E, 4) and circles (C, 3), each
with its presence interval ``[present_from, present_until)`` and height; agents follow piecewise
linear timelines (:class:`AgentPath`). ``World.shapes_at(t)`` gives what a laser can hit at ``t``
besides the grid, as two arrays, with no Python object per edge.
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from mapyard.errors import ParameterError
from mapyard.grid.occupancy import OccupancyGrid
from mapyard.sim.config import (
    Agent,
    BoxObject,
    CylinderObject,
    MovingBoxAgent,
    PalletObject,
    PersonAgent,
    PolygonObject,
    StaticObject,
)
from mapyard.sim.shapes import box_corners, counter_clockwise, polygon_edges

F64 = NDArray[np.float64]
OCCUPIED_THRESHOLD = 65  # map_server's occupied_thresh 0.65 in OccupancyGrid values
NO_OBSTACLE = 1e9  # cells: the clearance of a grid without occupied cells


def clearance(occupied: NDArray[np.bool_]) -> NDArray[np.float32]:
    """(H, W) float32 clearance map of the grid kernel: -1 where occupied, else ``D - sqrt(2)``
    (at least 0) with ``D`` the distance in cells from the cell's centre to the nearest occupied
    cell's centre (``scipy.ndimage.distance_transform_edt``)."""
    occ = np.asarray(occupied, dtype=bool)
    if not occ.any():
        return np.full(occ.shape, NO_OBSTACLE, np.float32)
    dist = ndimage.distance_transform_edt(~occ)
    clear = np.maximum(np.asarray(dist) - np.sqrt(2.0), 0.0).astype(np.float32)
    clear[occ] = -1.0
    return np.ascontiguousarray(clear)


@dataclass(frozen=True, slots=True)
class Shapes:
    """What a laser can hit at one instant besides the grid.

    Attributes:
        segments: (E, 4) float64 edges ``(x0, y0, x1, y1)`` of counter-clockwise polygons, metres.
        circles: (C, 3) float64 ``(cx, cy, radius)``, metres.
    """

    segments: F64
    circles: F64


@dataclass(frozen=True, slots=True)
class AgentPath:
    """An agent's timeline: keyframe times and positions, interpolated linearly.

    Attributes:
        times: (K,) float64 seconds after ``start_time``, non-decreasing; a pause is two keyframes
            at one position.
        points: (K, 2) float64 positions, metres.
        headings: (max(K - 1, 1),) float64 heading during each interval, radians (pauses keep the
            heading of the walk that led there).
        start_time: when the agent leaves its first waypoint's pause, seconds.
        period: cycle length for ``loop`` and ``pingpong`` paths; None for ``once`` (the agent
            stays at its last waypoint).
    """

    times: F64
    points: F64
    headings: F64
    start_time: float
    period: float | None
    _lists: tuple[list[float], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lists = (self.times, self.points[:, 0], self.points[:, 1], self.headings)
        object.__setattr__(self, "_lists", tuple(a.tolist() for a in lists))

    def pose_one(self, t: float) -> tuple[float, float, float]:
        """``pose_at`` for one time, without numpy (the per-scan fast path)."""
        times, xs, ys, headings = self._lists
        tau = t - self.start_time
        if self.period is not None and tau > 0.0:
            tau %= self.period
        k = bisect.bisect_right(times, tau) - 1
        heading = headings[min(max(k, 0), len(headings) - 1)]
        if k < 0:
            return xs[0], ys[0], heading
        if k >= len(times) - 1:
            return xs[-1], ys[-1], heading
        span = times[k + 1] - times[k]
        f = (tau - times[k]) / span if span > 0.0 else 0.0
        return xs[k] + f * (xs[k + 1] - xs[k]), ys[k] + f * (ys[k + 1] - ys[k]), heading

    def pose_at(self, t: ArrayLike) -> F64:
        """(M, 3) positions and headings ``(x, y, heading)`` at times ``t`` (M,), seconds."""
        tau = np.atleast_1d(np.asarray(t, dtype=np.float64)) - self.start_time
        if self.period is not None:
            tau = np.where(tau > 0.0, np.mod(tau, self.period), tau)
        x = np.interp(tau, self.times, self.points[:, 0])
        y = np.interp(tau, self.times, self.points[:, 1])
        idx = np.searchsorted(self.times, tau, side="right") - 1
        idx = np.clip(idx, 0, len(self.headings) - 1)
        return np.stack([x, y, self.headings[idx]], axis=1)


def _cycle(cfg: Agent) -> tuple[list[int], list[float]]:
    """Waypoint indices visited in one cycle and the speed of each leg."""
    n = len(cfg.path)
    speeds = cfg.speed if isinstance(cfg.speed, tuple) else (cfg.speed,) * cfg.segment_count()
    if cfg.mode == "once" or n == 1:
        return list(range(n)), list(speeds)
    if cfg.mode == "loop":
        return [*range(n), 0], list(speeds)
    back = list(range(n - 2, -1, -1))
    return [*range(n), *back], [*speeds, *reversed(speeds)]


def agent_path(cfg: Agent) -> AgentPath:
    """The timeline of one agent (see ``config._Agent`` for the path semantics)."""
    order, speeds = _cycle(cfg)
    pts = np.asarray(cfg.path, dtype=np.float64)
    pauses = cfg.pauses if isinstance(cfg.pauses, tuple) else (cfg.pauses,) * len(cfg.path)
    times, points, t = [0.0], [pts[order[0]]], 0.0
    for leg, (a, b) in enumerate(itertools.pairwise(order)):
        t += pauses[a]
        times.append(t)
        points.append(pts[a])
        t += float(np.linalg.norm(pts[b] - pts[a])) / speeds[leg]
        times.append(t)
        points.append(pts[b])
    p = np.asarray(points)
    return AgentPath(
        times=np.asarray(times),
        points=p,
        headings=_headings(p),
        start_time=cfg.start_time,
        period=None if cfg.mode == "once" or len(order) == 1 else t,
    )


def _headings(points: F64) -> F64:
    if len(points) < 2:
        return np.zeros(1)
    d = np.diff(points, axis=0)
    moving = np.hypot(d[:, 0], d[:, 1]) > 0.0
    heading = np.arctan2(d[:, 1], d[:, 0])
    if not moving.any():
        return np.zeros(len(d))
    # a pause keeps the previous walk's heading; a leading pause takes the first walk's
    idx = np.where(moving, np.arange(len(d)), -1)
    idx = np.maximum.accumulate(idx)
    idx[idx < 0] = int(np.argmax(moving))
    return np.asarray(heading[idx], dtype=np.float64)


def object_polygon(obj: StaticObject) -> F64 | None:
    """(K, 2) counter-clockwise outline of a box, pallet or polygon; None for a cylinder."""
    if isinstance(obj, BoxObject | PalletObject):
        return box_corners(obj.center, obj.size, obj.yaw)
    if isinstance(obj, PolygonObject):
        return counter_clockwise(obj.points)
    return None


@dataclass(frozen=True, slots=True)
class MovingAgent:
    """An agent in the world: its timeline, footprint and presence."""

    id: str
    path: AgentPath
    radius: float | None  # person: a circle
    size: tuple[float, float] | None  # moving box: length along its heading, width
    present_from: float
    present_until: float
    height: float


def _interval(until: float | None) -> float:
    return np.inf if until is None else float(until)


@dataclass(frozen=True, slots=True)
class World:
    """Walls (grid), static objects (edge and circle arrays) and agents.

    Attributes:
        grid: the structure the laser hits through the grid kernel (walls, shelving of a file).
        clear: (H, W) float32 clearance map of ``grid``'s occupied cells (value >= 65).
        segments, segment_span: (E, 4) edges and (E, 3) ``(from, until, height)`` of each.
        circles, circle_span: (C, 3) circles and (C, 3) ``(from, until, height)``.
        agents: the moving agents.
    """

    grid: OccupancyGrid
    clear: NDArray[np.float32]
    segments: F64
    segment_span: F64
    circles: F64
    circle_span: F64
    agents: tuple[MovingAgent, ...]
    _cache: dict[tuple[int, float], Shapes] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    _events: F64 = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        spans = np.concatenate([self.segment_span[:, :2], self.circle_span[:, :2]]).ravel()
        object.__setattr__(self, "_events", np.unique(spans[np.isfinite(spans)]))

    @classmethod
    def build(
        cls, grid: OccupancyGrid, objects: tuple[StaticObject, ...], agents: tuple[Agent, ...]
    ) -> World:
        """The world of a structure grid plus the scenario's objects and agents."""
        segs, seg_span, circles, circ_span = [], [], [], []
        for obj in objects:
            span = (obj.present_from, _interval(obj.present_until), obj.height)
            polygon = object_polygon(obj)
            if isinstance(obj, CylinderObject):
                circles.append((*obj.center, obj.radius))
                circ_span.append(span)
            elif polygon is not None:
                edges = polygon_edges(polygon)
                segs.append(edges)
                seg_span.append(np.tile(span, (len(edges), 1)))
        return cls(
            grid=grid,
            clear=clearance(grid.data >= OCCUPIED_THRESHOLD),
            segments=np.concatenate(segs) if segs else np.zeros((0, 4)),
            segment_span=np.concatenate(seg_span) if seg_span else np.zeros((0, 3)),
            circles=np.asarray(circles, dtype=np.float64).reshape(-1, 3),
            circle_span=np.asarray(circ_span, dtype=np.float64).reshape(-1, 3),
            agents=tuple(_moving(a) for a in agents),
        )

    def shapes_at(self, t: float, *, scan_height: float = 0.0) -> Shapes:
        """Edges and circles present at time ``t`` (s) and taller than ``scan_height`` (m)."""
        if not np.isfinite(t):
            raise ParameterError(f"time must be finite, got {t!r}")
        static = self._static_at(t, scan_height)
        circles: list[tuple[float, float, float]] = []
        edges: list[tuple[float, float, float, float]] = []
        for agent in self.agents:
            if not (agent.present_from <= t < agent.present_until and agent.height > scan_height):
                continue
            x, y, heading = agent.path.pose_one(t)
            if agent.radius is not None:
                circles.append((x, y, agent.radius))
            elif agent.size is not None:
                edges.extend(_box_edges(x, y, heading, agent.size))
        if not (circles or edges):
            return static
        return Shapes(
            np.concatenate([static.segments, np.asarray(edges).reshape(-1, 4)]),
            np.concatenate([static.circles, np.asarray(circles).reshape(-1, 3)]),
        )

    def _static_at(self, t: float, scan_height: float) -> Shapes:
        """The static objects at ``t``, cached between presence events (they change rarely)."""
        key = (int(np.searchsorted(self._events, t, side="right")), scan_height)
        cached = self._cache.get(key)
        if cached is None:
            s, c = self.segment_span, self.circle_span
            seg_on = (s[:, 0] <= t) & (t < s[:, 1]) & (s[:, 2] > scan_height)
            circ_on = (c[:, 0] <= t) & (t < c[:, 1]) & (c[:, 2] > scan_height)
            cached = Shapes(self.segments[seg_on], self.circles[circ_on])
            cached.segments.setflags(write=False)
            cached.circles.setflags(write=False)
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = cached
        return cached


def _box_edges(
    x: float, y: float, heading: float, size: tuple[float, float]
) -> list[tuple[float, float, float, float]]:
    """The four counter-clockwise edges of an oriented box (``shapes.box_corners`` in scalars)."""
    c, s = math.cos(heading), math.sin(heading)
    hl, hw = 0.5 * size[0], 0.5 * size[1]
    local = ((-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw))
    corners = [(x + c * u - s * v, y + s * u + c * v) for u, v in local]
    return [(*corners[i], *corners[(i + 1) % 4]) for i in range(4)]


def _moving(cfg: Agent) -> MovingAgent:
    return MovingAgent(
        id=cfg.id,
        path=agent_path(cfg),
        radius=cfg.radius if isinstance(cfg, PersonAgent) else None,
        size=cfg.size if isinstance(cfg, MovingBoxAgent) else None,
        present_from=cfg.present_from,
        present_until=_interval(cfg.present_until),
        height=cfg.height,
    )
