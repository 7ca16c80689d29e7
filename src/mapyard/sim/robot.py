"""A differential-drive base: velocity limits, a velocity smoother, exact motion, noisy odometry.

Motion: the commanded twist ``(v, w)`` is clamped to ``[min_v, max_v] x [-max_w, max_w]``, then the
smoother limits its change per tick to ``accel * dt`` (``accel * decel_factor`` when slowing down),
scaling both components by one factor so the path's curvature is kept (as yocs_velocity_smoother
and nav2's velocity smoother do). The base moves along the exact arc of the smoothed twist.

Odometry: the encoders see each wheel's travel times its ``wheel_scale`` (a systematic slip or
radius error per wheel); the increment between two odometry periods, computed from those wheel
travels, is perturbed with Probabilistic Robotics' odometry model (Thrun, Burgard, Fox 2005,
Table 5.6, ``sample_motion_model_odometry``): with the increment split into ``rot1, trans, rot2``,

    rot1' = rot1 + e(alpha1 rot1² + alpha2 trans²)
    trans' = trans + e(alpha3 trans² + alpha4 rot1² + alpha4 rot2²)
    rot2' = rot2 + e(alpha1 rot2² + alpha2 trans²)

where ``e(b²)`` is zero-mean normal with variance ``b²``. The book samples the true motion given
the odometry; a simulator draws the odometry given the true motion, with the same variances. As
in the book, the noise is applied per odometry period, so its size depends on the rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapyard.errors import ParameterError
from mapyard.geometry import se2
from mapyard.sim.config import OdometryConfig, RobotConfig

F64 = NDArray[np.float64]
Pose2 = tuple[float, float, float]
ROT1_MIN_TRANS = 1e-6  # m; the direction of a shorter translation is rounding noise: rot1 = 0


@dataclass(frozen=True, slots=True)
class DriveLimits:
    """Velocity and acceleration limits of a differential-drive base.

    Attributes:
        max_v, min_v: forward and (<= 0) backward speed limits, m/s.
        max_w: turn-rate limit, rad/s.
        accel_v, accel_w: acceleration limits, m/s² and rad/s².
        decel_factor: deceleration limits are ``accel * decel_factor``.
    """

    max_v: float = 0.7
    min_v: float = -0.3
    max_w: float = math.pi
    accel_v: float = 0.3
    accel_w: float = 3.5
    decel_factor: float = 1.0

    def __post_init__(self) -> None:
        values = (self.max_v, -self.min_v, self.max_w, self.accel_v, self.accel_w)
        if not all(math.isfinite(v) and v >= 0 for v in values) or self.max_v <= 0:
            raise ParameterError(f"drive limits must be finite, max_v > 0, min_v <= 0: {self}")
        if not (math.isfinite(self.decel_factor) and self.decel_factor >= 1.0):
            raise ParameterError(f"decel_factor must be >= 1, got {self.decel_factor!r}")

    @classmethod
    def from_config(cls, config: RobotConfig) -> DriveLimits:
        return cls(
            config.max_v,
            config.min_v,
            config.max_w,
            config.accel_v,
            config.accel_w,
            config.decel_factor,
        )


@dataclass(slots=True)
class VelocitySmoother:
    """Clamps a commanded twist to the limits and rate-limits its change (mutable state)."""

    limits: DriveLimits
    v: float = 0.0
    w: float = 0.0

    def update(self, v_cmd: float, w_cmd: float, dt: float) -> tuple[float, float]:
        """The twist ``(v, w)`` applied during the next ``dt`` seconds."""
        lim = self.limits
        v_target = min(max(v_cmd, lim.min_v), lim.max_v)
        w_target = min(max(w_cmd, -lim.max_w), lim.max_w)
        dv, dw = v_target - self.v, w_target - self.w
        # speeding up (same sign, larger magnitude) uses accel; everything else decelerates
        max_dv = lim.accel_v * dt * (1.0 if v_target * dv > 0 else lim.decel_factor)
        max_dw = lim.accel_w * dt * (1.0 if w_target * dw > 0 else lim.decel_factor)
        scale = 1.0
        if abs(dv) > max_dv:
            scale = max_dv / abs(dv)
        if abs(dw) > max_dw:
            scale = min(scale, max_dw / abs(dw))
        self.v += dv * scale
        self.w += dw * scale
        return self.v, self.w


def compose(a: Pose2, b: Pose2) -> Pose2:
    """``a ⊕ b`` of two scalar poses (the per-tick fast path of ``se2.compose``)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    theta = (a[2] + b[2] + math.pi) % (2.0 * math.pi) - math.pi
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], theta)


def arc_increment(distance: float, dtheta: float) -> Pose2:
    """Pose increment in the start frame of an arc of length ``distance`` turning ``dtheta``."""
    if abs(dtheta) < 1e-9:
        # second-order series of sin(x)/x and (1 - cos x)/x
        return (distance * (1.0 - dtheta**2 / 6.0), distance * dtheta / 2.0, dtheta)
    radius = distance / dtheta
    return (radius * math.sin(dtheta), radius * (1.0 - math.cos(dtheta)), dtheta)


def integrate(pose: ArrayLike, v: float, w: float, dt: float) -> F64:
    """(3,) pose after moving ``dt`` seconds along the arc of twist ``(v, w)`` from ``pose``."""
    x, y, theta = np.asarray(pose, dtype=np.float64)
    return np.array(compose((x, y, theta), arc_increment(v * dt, w * dt)))


def wheel_travel(v: float, w: float, dt: float, wheel_base: float) -> tuple[float, float]:
    """Distances (left, right) the wheels roll in ``dt`` seconds of twist ``(v, w)``, metres."""
    half = 0.5 * wheel_base * w
    return (v - half) * dt, (v + half) * dt


def wheel_increment(left: float, right: float, wheel_base: float) -> Pose2:
    """Pose increment from the wheels' travel (left, right), metres."""
    return arc_increment(0.5 * (left + right), (right - left) / wheel_base)


def decompose(delta: ArrayLike) -> F64:
    """(..., 3) increments ``(dx, dy, dtheta)`` to ``(rot1, trans, rot2)`` (Table 5.6 lines 2-4).

    Backward motion keeps ``trans`` negative and ``rot1`` small, so the noise of a reversing base
    is not that of a half turn.
    """
    d = np.asarray(delta, dtype=np.float64)
    dist = np.hypot(d[..., 0], d[..., 1])
    backward = d[..., 0] < 0.0
    trans = np.where(backward, -dist, dist)
    heading = np.arctan2(d[..., 1], d[..., 0])
    rot1 = se2.wrap_angle(np.where(backward, heading + np.pi, heading))
    rot1 = np.where(dist < ROT1_MIN_TRANS, 0.0, rot1)
    rot2 = se2.wrap_angle(d[..., 2] - rot1)
    return np.stack([rot1, trans, rot2], axis=-1)


def recompose(motion: ArrayLike) -> F64:
    """(..., 3) ``(rot1, trans, rot2)`` back to increments ``(dx, dy, dtheta)``."""
    m = np.asarray(motion, dtype=np.float64)
    rot1, trans, rot2 = m[..., 0], m[..., 1], m[..., 2]
    return np.stack(
        [trans * np.cos(rot1), trans * np.sin(rot1), se2.wrap_angle(rot1 + rot2)], axis=-1
    )


def motion_variances(motion: ArrayLike, alphas: ArrayLike) -> F64:
    """(..., 3) variances of the noise on ``(rot1, trans, rot2)`` (Table 5.6 lines 5-7)."""
    m = np.asarray(motion, dtype=np.float64)
    a1, a2, a3, a4 = np.asarray(alphas, dtype=np.float64)
    r1, tr, r2 = m[..., 0] ** 2, m[..., 1] ** 2, m[..., 2] ** 2
    return np.stack([a1 * r1 + a2 * tr, a3 * tr + a4 * r1 + a4 * r2, a1 * r2 + a2 * tr], axis=-1)


def perturb_odometry(delta: ArrayLike, alphas: ArrayLike, normals: ArrayLike) -> F64:
    """(..., 3) odometry increments for true increments ``delta`` given standard normals (..., 3)
    for the noise on ``(rot1, trans, rot2)``."""
    motion = decompose(delta)
    sigma = np.sqrt(motion_variances(motion, alphas))
    return recompose(motion + np.asarray(normals, dtype=np.float64) * sigma)


def sample_odometry(delta: ArrayLike, alphas: ArrayLike, rng: np.random.Generator) -> F64:
    """(..., 3) noisy odometry increments for true increments ``delta`` (..., 3)."""
    d = np.asarray(delta, dtype=np.float64)
    return perturb_odometry(d, alphas, rng.standard_normal(d.shape))


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def perturb_one(delta: Pose2, alphas: tuple[float, ...], normals: Pose2) -> Pose2:
    """Scalar ``perturb_odometry`` for one increment (the simulator's per-period fast path)."""
    dx, dy, dtheta = delta
    dist = math.hypot(dx, dy)
    trans = -dist if dx < 0.0 else dist
    rot1 = 0.0
    if dist >= ROT1_MIN_TRANS:
        rot1 = _wrap(math.atan2(dy, dx) + (math.pi if dx < 0.0 else 0.0))
    rot2 = _wrap(dtheta - rot1)
    a1, a2, a3, a4 = alphas
    r1, tr, r2 = rot1 * rot1, trans * trans, rot2 * rot2
    rot1 += normals[0] * math.sqrt(a1 * r1 + a2 * tr)
    trans += normals[1] * math.sqrt(a3 * tr + a4 * r1 + a4 * r2)
    rot2 += normals[2] * math.sqrt(a1 * r2 + a2 * tr)
    return (trans * math.cos(rot1), trans * math.sin(rot1), _wrap(rot1 + rot2))


@dataclass(slots=True)
class Odometer:
    """Wheel odometry of one base (mutable): accumulates wheel travel, emits noisy poses.

    Attributes:
        wheel_base: distance between the wheels, metres.
        alphas: alpha1..alpha4 of the odometry noise model.
        wheel_scale: (left, right) measured / true wheel travel.
        pose: current odometry pose ``(x, y, theta)`` in the ``odom`` frame.
    """

    wheel_base: float
    alphas: tuple[float, float, float, float]
    wheel_scale: tuple[float, float] = (1.0, 1.0)
    pose: Pose2 = (0.0, 0.0, 0.0)
    _pending: Pose2 = (0.0, 0.0, 0.0)

    @classmethod
    def from_config(cls, config: OdometryConfig, wheel_base: float) -> Odometer:
        return cls(wheel_base, config.alphas, config.wheel_scale)

    def roll(self, left: float, right: float) -> None:
        """Add the true wheel travel (left, right) of one tick, metres."""
        sl, sr = self.wheel_scale
        inc = wheel_increment(left * sl, right * sr, self.wheel_base)
        self._pending = compose(self._pending, inc)

    def sample(self, rng: np.random.Generator) -> F64:
        """Close the odometry period: add the noisy increment, return the (3,) odometry pose."""
        n0, n1, n2 = rng.standard_normal(3).tolist()
        self.pose = compose(self.pose, perturb_one(self._pending, self.alphas, (n0, n1, n2)))
        self._pending = (0.0, 0.0, 0.0)
        return np.array(self.pose)
