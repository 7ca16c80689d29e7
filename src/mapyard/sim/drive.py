"""What moves the simulated robot: a waypoint follower, timed commands, or teleoperation.

A drive is any object with ``command(t, pose) -> (v, w)``: given the time (s) and the base's pose
in the map frame, the twist it asks for (m/s, rad/s). The base's velocity smoother and limits
apply afterwards, so a drive may ask for more than the robot can do.
"""

from __future__ import annotations

import math
import queue
from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError
from mapyard.sim.config import CommandDrive, DriveConfig, WaypointDrive

F64 = NDArray[np.float64]
MIN_SPEED = 0.05  # m/s; pure pursuit's floor while approaching the goal
HEADING_GAIN = 2.0  # 1/s; turn-in-place rate per radian of heading error


class Drive(Protocol):
    """Anything that turns (time, pose) into a commanded twist."""

    def command(self, t: float, pose: F64) -> tuple[float, float]: ...


class PurePursuit:
    """Pure pursuit (Coulter 1992) along the polyline start -> waypoints, then stop.

    The lookahead point lies ``lookahead`` metres along the path beyond the closest point, which
    only moves forward; curvature ``kappa = 2 y / L²`` with ``(x, y)`` the lookahead point in the
    base frame and ``L`` its distance. A point behind the base makes it turn in place first. Speed
    falls linearly within ``lookahead`` of the goal; within ``goal_tolerance`` the drive is done.
    """

    def __init__(
        self,
        waypoints: ArrayLike,
        *,
        start: ArrayLike,
        speed: float = 0.3,
        lookahead: float = 0.5,
        goal_tolerance: float = 0.1,
        max_w: float = math.pi,
    ) -> None:
        pts = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
        if len(pts) == 0 or not np.all(np.isfinite(pts)):
            raise ParameterError("waypoints must be a non-empty (K, 2) array of finite metres")
        if min(speed, lookahead, goal_tolerance, max_w) <= 0:
            raise ParameterError("speed, lookahead, goal_tolerance and max_w must be > 0")
        self.path = np.vstack([np.asarray(start, dtype=np.float64)[:2], pts])
        self._points = [(float(x), float(y)) for x, y in self.path]
        self.speed, self.lookahead, self.tolerance, self.max_w = (
            speed,
            lookahead,
            goal_tolerance,
            max_w,
        )
        self.finished = False
        self._segment = 0

    def command(self, t: float, pose: F64) -> tuple[float, float]:
        px, py, theta = float(pose[0]), float(pose[1]), float(pose[2])
        gx, gy = self._points[-1]
        to_goal = math.hypot(gx - px, gy - py)
        if self.finished or to_goal < self.tolerance:
            self.finished = True
            return 0.0, 0.0
        tx, ty = self._lookahead_point(px, py)
        c, s = math.cos(theta), math.sin(theta)
        x, y = c * (tx - px) + s * (ty - py), -s * (tx - px) + c * (ty - py)
        if x <= 0.0:
            w = HEADING_GAIN * math.atan2(y, x)
            return 0.0, max(-self.max_w, min(self.max_w, w))
        v = max(MIN_SPEED, self.speed * min(1.0, to_goal / self.lookahead))
        w = 2.0 * y / (x * x + y * y) * v
        if abs(w) > self.max_w:
            v, w = v * self.max_w / abs(w), math.copysign(self.max_w, w)
        return v, w

    def _closest(self, i: int, px: float, py: float) -> tuple[float, float]:
        """Distance from the point to segment ``i`` and the arc length of the closest point."""
        (ax, ay), (bx, by) = self._points[i], self._points[i + 1]
        ex, ey = bx - ax, by - ay
        length = math.hypot(ex, ey)
        u = min(max(((px - ax) * ex + (py - ay) * ey) / max(length * length, 1e-12), 0.0), 1.0)
        return math.hypot(ax + u * ex - px, ay + u * ey - py), u * length

    def _lookahead_point(self, px: float, py: float) -> tuple[float, float]:
        n_seg = len(self._points) - 1
        candidates = [
            (*self._closest(i, px, py), i)
            for i in range(self._segment, min(self._segment + 3, n_seg))
        ]
        _, along, best = min(candidates)
        self._segment = best
        remaining = self.lookahead + along
        for i in range(best, n_seg):
            (ax, ay), (bx, by) = self._points[i], self._points[i + 1]
            length = math.hypot(bx - ax, by - ay)
            if remaining <= length:
                f = remaining / length
                return ax + f * (bx - ax), ay + f * (by - ay)
            remaining -= length
        return self._points[-1]


class TimedCommands:
    """Velocity commands ``(at, v, w)``: each holds from ``at`` until the next; none before."""

    def __init__(self, times: ArrayLike, v: ArrayLike, w: ArrayLike) -> None:
        self.times = np.asarray(times, dtype=np.float64).ravel()
        self.v = np.asarray(v, dtype=np.float64).ravel()
        self.w = np.asarray(w, dtype=np.float64).ravel()
        if not (len(self.times) == len(self.v) == len(self.w)) or len(self.times) == 0:
            raise ParameterError("times, v and w must be non-empty and of one length")
        if np.any(np.diff(self.times) <= 0):
            raise ParameterError("command times must be strictly increasing")

    def command(self, t: float, pose: F64) -> tuple[float, float]:
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        return (0.0, 0.0) if i < 0 else (float(self.v[i]), float(self.w[i]))


TeleopSource = queue.Queue[tuple[float, float]] | Callable[[float, F64], tuple[float, float] | None]


class Teleop:
    """Teleoperation from the Python API: a queue of twists or a callback.

    A queue is drained without blocking at every tick and its latest twist held; a callback is
    asked at every tick and may return None to keep the last twist. As with ``cmd_vel`` timeouts
    of real bases, the robot stops when no new twist arrived for ``timeout`` simulated seconds.
    """

    def __init__(self, source: TeleopSource, *, timeout: float = 0.5) -> None:
        if not timeout > 0:
            raise ParameterError(f"timeout must be > 0 seconds, got {timeout!r}")
        self.source, self.timeout = source, timeout
        self._twist, self._since = (0.0, 0.0), -math.inf

    def command(self, t: float, pose: F64) -> tuple[float, float]:
        latest: tuple[float, float] | None = None
        if isinstance(self.source, queue.Queue):
            while True:
                try:
                    latest = self.source.get_nowait()
                except queue.Empty:
                    break
        else:
            latest = self.source(t, pose)
        if latest is not None:
            self._twist, self._since = (float(latest[0]), float(latest[1])), t
        return self._twist if t - self._since <= self.timeout else (0.0, 0.0)


def drive_from_config(config: DriveConfig, *, start: ArrayLike, max_w: float) -> Drive:
    """The drive a scenario's (or a drive file's) ``drive`` section describes."""
    if isinstance(config, WaypointDrive):
        return PurePursuit(
            config.waypoints,
            start=start,
            speed=config.speed,
            lookahead=config.lookahead,
            goal_tolerance=config.goal_tolerance,
            max_w=max_w,
        )
    if isinstance(config, CommandDrive):
        cmds = config.commands
        return TimedCommands([c.at for c in cmds], [c.v for c in cmds], [c.w for c in cmds])
    raise ParameterError(f"unknown drive configuration {config!r}")


class Stop:
    """The drive of a robot with nothing to do."""

    def command(self, t: float, pose: F64) -> tuple[float, float]:
        return 0.0, 0.0
