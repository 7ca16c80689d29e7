"""Differential drive: exact arcs, the velocity smoother, wheel slip, the alpha odometry model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapyard.sim.robot import (
    DriveLimits,
    Odometer,
    VelocitySmoother,
    decompose,
    integrate,
    perturb_odometry,
    perturb_one,
    recompose,
    sample_odometry,
    wheel_travel,
)


def test_quarter_circle() -> None:
    """v = 1 m/s, w = pi/2 rad/s for 1 s: a quarter circle of radius 2/pi, in any steps."""
    pose = np.array([1.0, 2.0, 0.0])
    for _ in range(100):
        pose = integrate(pose, 1.0, math.pi / 2, 0.01)
    r = 2 / math.pi
    np.testing.assert_allclose(pose, [1.0 + r, 2.0 + r, math.pi / 2], atol=1e-12)


def test_decompose_by_hand_and_back() -> None:
    rot1, trans = math.atan2(0.02, 0.1), math.hypot(0.1, 0.02)
    np.testing.assert_allclose(decompose([0.1, 0.02, 0.1]), [rot1, trans, 0.1 - rot1])
    np.testing.assert_allclose(decompose([-0.3, 0.0, 0.05]), [0.0, -0.3, 0.05], atol=1e-15)
    rng = np.random.default_rng(0)
    deltas = np.column_stack([rng.uniform(-0.5, 0.5, (500, 2)), rng.uniform(-3, 3, 500)])
    np.testing.assert_allclose(recompose(decompose(deltas)), deltas, atol=1e-12)


def test_alpha_model_statistics() -> None:
    """Sample mean and variance of (rot1, trans, rot2) noise vs Probabilistic Robotics Table 5.6.

    The noisy translation stays well above zero (4 sigma), so decomposing the noisy increment
    recovers the sampled (rot1, trans, rot2) exactly.
    """
    a1, a2, a3, a4 = 0.1, 0.05, 0.05, 0.01
    delta = np.array([0.3, 0.1, 0.4])
    rot1, trans = math.atan2(0.1, 0.3), math.hypot(0.3, 0.1)
    rot2 = 0.4 - rot1
    var = np.array(
        [
            a1 * rot1**2 + a2 * trans**2,
            a3 * trans**2 + a4 * rot1**2 + a4 * rot2**2,
            a1 * rot2**2 + a2 * trans**2,
        ]
    )
    n = 200_000
    noisy = sample_odometry(np.tile(delta, (n, 1)), (a1, a2, a3, a4), np.random.default_rng(7))
    err = decompose(noisy) - np.array([rot1, trans, rot2])
    assert np.all(np.abs(err.mean(axis=0)) < 4 * np.sqrt(var / n))
    # the sample variance has a relative standard error of sqrt(2 / n) = 0.3 %
    np.testing.assert_allclose(err.var(axis=0), var, rtol=0.015)
    # the three noises are independent
    corr = np.corrcoef(err.T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.01)


def test_no_noise_without_alphas() -> None:
    delta = np.array([[0.2, -0.05, 0.3]])
    out = sample_odometry(delta, (0, 0, 0, 0), np.random.default_rng(0))
    np.testing.assert_allclose(out, delta, atol=1e-15)


def test_scalar_path_equals_vectorised() -> None:
    rng = np.random.default_rng(4)
    alphas = (0.05, 0.01, 0.05, 0.01)
    for _ in range(200):
        delta = (*rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.2, 0.2))
        normals = tuple(rng.standard_normal(3))
        want = perturb_odometry(delta, alphas, normals)
        np.testing.assert_allclose(perturb_one(delta, alphas, normals), want, atol=1e-13)


def test_equal_wheel_scale_stretches_distance() -> None:
    odo = Odometer(0.23, (0.0, 0.0, 0.0, 0.0), wheel_scale=(1.02, 1.02))
    for _ in range(100):
        odo.roll(*wheel_travel(0.5, 0.0, 0.02, 0.23))
    np.testing.assert_allclose(odo.sample(np.random.default_rng(0)), [1.02, 0.0, 0.0], atol=1e-12)


def test_unequal_wheel_scale_curves_the_odometry() -> None:
    """True path: 1 m straight. Odometry: left 1.00 m, right 1.01 m on a 0.23 m wheel base, i.e. an
    arc of length 1.005 m turning 0.01 / 0.23 rad."""
    odo = Odometer(0.23, (0.0, 0.0, 0.0, 0.0), wheel_scale=(1.0, 1.01))
    for _ in range(50):
        odo.roll(*wheel_travel(1.0, 0.0, 0.02, 0.23))
    theta = 0.01 / 0.23
    radius = 1.005 / theta
    want = [radius * math.sin(theta), radius * (1 - math.cos(theta)), theta]
    np.testing.assert_allclose(odo.sample(np.random.default_rng(0)), want, atol=1e-12)


def test_smoother_ramps_at_the_acceleration_limit() -> None:
    lim = DriveLimits(max_v=0.7, max_w=math.pi, accel_v=0.3, accel_w=3.5, decel_factor=2.0)
    sm = VelocitySmoother(lim)
    vs = [sm.update(5.0, 0.0, 0.01)[0] for _ in range(300)]
    assert vs[99] == pytest.approx(0.3)  # 1 s at 0.3 m/s²
    assert max(vs) == pytest.approx(0.7) and vs[-1] == pytest.approx(0.7)  # clamped to max_v
    assert np.all(np.diff([0.0, *vs]) <= 0.003 + 1e-12)
    stops = [sm.update(0.0, 0.0, 0.01)[0] for _ in range(200)]
    # deceleration limit 0.3 * 2 = 0.6 m/s²: 0.7 m/s to rest in 0.7 / 0.6 s
    assert stops[115] > 0.0 and stops[116] == 0.0
    assert np.all(np.diff([0.7, *stops]) >= -0.006 - 1e-12)


def test_smoother_keeps_the_curvature() -> None:
    """From rest to (0.6 m/s, 3 rad/s): both rise by one factor, so w / v stays 5 rad/m."""
    sm = VelocitySmoother(DriveLimits(max_v=0.7, max_w=math.pi, accel_v=0.3, accel_w=3.5))
    for _ in range(250):  # v needs 0.6 / 0.3 = 2 s; w 3 / 3.5 s
        v, w = sm.update(0.6, 3.0, 0.01)
        assert w == pytest.approx(5.0 * v)
        assert abs(v) <= 0.7 and abs(w) <= math.pi
    assert (v, w) == (pytest.approx(0.6), pytest.approx(3.0))


def test_smoother_clamps_to_limits() -> None:
    sm = VelocitySmoother(DriveLimits(max_v=0.5, min_v=-0.2, max_w=1.0, accel_v=100, accel_w=100))
    assert sm.update(3.0, -4.0, 0.1) == (pytest.approx(0.5), pytest.approx(-1.0))
    assert sm.update(-3.0, 4.0, 0.1) == (pytest.approx(-0.2), pytest.approx(1.0))
