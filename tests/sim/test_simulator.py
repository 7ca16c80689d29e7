"""The simulator as a whole: determinism, timing, latency, drives, limits, moving people."""

from __future__ import annotations

import math
import queue

import numpy as np
import pytest

from mapyard.errors import ParameterError
from mapyard.sim.drive import PurePursuit, Teleop, TimedCommands
from mapyard.sim.scenario import load_scenario
from mapyard.sim.simulator import Simulator
from tests.sim.helpers import room_scenario

SIGMA = 0.012


def sim_of(doc: dict, rng: int | None = None, **kw: object) -> Simulator:
    return Simulator.from_scenario(load_scenario(doc), rng=rng, **kw)  # type: ignore[arg-type]


def moving_room(**overrides: object) -> dict:
    """The test room with a box, a cylinder, a walking person and a noisy odometry."""
    doc = {
        "objects": [
            {"id": "box", "kind": "box", "center": [5.0, 4.5], "size": [0.314, 0.222]},
            {"id": "cyl", "kind": "cylinder", "center": [6.0, 1.5], "radius": 0.128},
        ],
        "agents": [{"id": "p", "kind": "person", "path": [[1, 5], [7, 5]], "mode": "pingpong"}],
        "drive": {"kind": "waypoints", "waypoints": [[6.0, 3.0]], "speed": 0.4},
    }
    return room_scenario(**{**doc, **overrides})


def test_same_seed_same_run_other_seed_other_noise() -> None:
    a = sim_of(moving_room(), rng=11).run(2.0)
    b = sim_of(moving_room(), rng=11).run(2.0)
    c = sim_of(moving_room(), rng=12).run(2.0)
    np.testing.assert_array_equal(a.scans.ranges, b.scans.ranges)
    np.testing.assert_array_equal(a.odometry.poses, b.odometry.poses)
    np.testing.assert_array_equal(a.ground_truth.poses, b.ground_truth.poses)
    assert not np.array_equal(a.scans.ranges, c.scans.ranges)
    assert not np.array_equal(a.odometry.poses, c.odometry.poses)
    # the truth does not depend on the noise: the drive follows the true pose
    np.testing.assert_array_equal(a.ground_truth.poses, c.ground_truth.poses)
    # without an explicit rng the scenario's seed is used
    d = sim_of(moving_room(seed=11)).run(2.0)
    np.testing.assert_array_equal(a.scans.ranges, d.scans.ranges)


def test_rates_and_stamps() -> None:
    record = sim_of(room_scenario()).run(1.0)
    np.testing.assert_allclose(record.scans.stamps, 0.02 * np.arange(50), atol=1e-12)
    np.testing.assert_allclose(record.odometry.stamps, 0.02 * np.arange(50), atol=1e-12)
    urg = sim_of(room_scenario(lidar={"model": "urg04lx"})).run(1.0)
    np.testing.assert_allclose(urg.scans.stamps, 0.1 * np.arange(10), atol=1e-12)
    assert urg.scans.ranges.shape == (10, 682) and urg.scans.ranges.dtype == np.float32


def test_latency_shifts_stamps_only() -> None:
    base = sim_of(moving_room(), rng=3).run(1.0)
    late = sim_of(
        moving_room(
            lidar={"model": "lms100", "latency": 0.072},
            robot={"start": [2.0, 3.0, 0.0], "odometry": {"latency": 0.03}},
        ),
        rng=3,
    ).run(1.0)
    np.testing.assert_allclose(late.scans.stamps - base.scans.stamps, 0.072, rtol=0, atol=1e-12)
    np.testing.assert_allclose(late.odometry.stamps - base.odometry.stamps, 0.03, atol=1e-12)
    np.testing.assert_array_equal(late.scans.ranges, base.scans.ranges)
    np.testing.assert_array_equal(late.odometry.poses, base.odometry.poses)
    np.testing.assert_array_equal(late.ground_truth.stamps, base.ground_truth.stamps)


def test_step_returns_the_scans_of_the_interval() -> None:
    sim = sim_of(room_scenario())
    first = sim.step(0.05)  # scans at 0, 0.02, 0.04
    assert [s.stamp for s in first] == pytest.approx([0.0, 0.02, 0.04])
    assert [s.stamp for s in sim.step(0.03)] == pytest.approx([0.06])
    assert sim.time == pytest.approx(0.08)
    assert [s.stamp for s in sim.step()] == pytest.approx([0.08])  # one tick: t = 0.08
    assert sim.step() == [] and sim.time == pytest.approx(0.10)
    with pytest.raises(ParameterError, match="multiple of the tick"):
        sim.step(0.015)


def test_walls_at_known_ranges_in_a_full_run() -> None:
    """At rest at (2, 3) facing +x in the 8 x 6 room, every beam sees its wall +- noise."""
    record = sim_of(room_scenario()).run(0.4)
    a = record.scans.geometry.angles
    c, s = np.cos(a), np.sin(a)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, 6.0 / c, np.where(c < 0, -2.0 / c, np.inf))
        ty = np.where(s > 0, 3.0 / s, np.where(s < 0, -3.0 / s, np.inf))
    expected = np.minimum(tx, ty)
    err = record.scans.ranges - expected
    assert np.all(np.abs(err) < 5.5 * SIGMA)
    assert abs(err.mean()) < 4 * SIGMA / math.sqrt(err.size)
    assert err.std() == pytest.approx(SIGMA, rel=0.05)


def test_person_is_where_its_path_says() -> None:
    """Robot at rest at (2, 3) facing +x; a person (r = 0.25) walks x = 5 from y = 0.5 to 5.5 at
    1 m/s. At t = 2.5 s it stands in the forward beam, 3 m away; at t = 0.5 s it is at (5, 1) and
    the forward beam reaches the wall at x = 8 again (the space is cleared)."""
    doc = room_scenario(
        agents=[{"id": "p", "kind": "person", "path": [[5, 0.5], [5, 5.5]], "mode": "once"}],
        lidar={"model": "lms100"},
    )
    record = sim_of(doc).run(3.0)
    forward = record.scans.geometry.num_beams // 2
    k = int(np.argmin(np.abs(record.scans.stamps - 2.5)))
    assert record.scans.ranges[k, forward] == pytest.approx(3.0 - 0.25, abs=5 * SIGMA)
    k0 = int(np.argmin(np.abs(record.scans.stamps - 0.5)))
    assert record.scans.ranges[k0, forward] == pytest.approx(6.0, abs=5 * SIGMA)
    # at t = 0.5 s the person is at (5, 1): the beam through its centre stops 0.25 m short of it
    bearing = math.atan2(1.0 - 3.0, 5.0 - 2.0)
    beam = forward + round(math.degrees(bearing) / 0.25)
    a = record.scans.geometry.angles[beam]
    d = math.hypot(3.0, 2.0)
    delta = a - bearing  # the beam passes the centre at d sin(delta)
    want = d * math.cos(delta) - math.sqrt(0.25**2 - (d * math.sin(delta)) ** 2)
    assert record.scans.ranges[k0, beam] == pytest.approx(want, abs=5 * SIGMA)
    assert record.scans.ranges[k, beam] > want + 1.0  # at 2.5 s it has gone


def test_limits_hold_along_a_waypoint_run() -> None:
    doc = moving_room(
        robot={
            "start": [1.0, 1.0, math.pi],
            "max_v": 0.5,
            "max_w": 1.5,
            "accel_v": 0.4,
            "accel_w": 2.0,
        },
        drive={"kind": "waypoints", "waypoints": [[6, 1], [6, 4], [2, 4]], "speed": 0.8},
    )
    sim = sim_of(doc)
    record = sim.run(40.0)
    v, w = record.velocities.T
    dt = 0.02  # between odometry samples
    assert v.max() <= 0.5 + 1e-12 and np.abs(w).max() <= 1.5 + 1e-12
    assert np.abs(np.diff(v)).max() <= 0.4 * dt + 1e-9
    assert np.abs(np.diff(w)).max() <= 2.0 * dt + 1e-9
    assert v.max() == pytest.approx(0.5)  # the drive asks for 0.8: the limit binds
    assert isinstance(sim.drive, PurePursuit) and sim.drive.finished
    assert np.hypot(*(record.ground_truth.poses[-1, :2] - [2, 4])) < 0.1
    # the truth moves with the recorded twist
    step = np.hypot(*np.diff(record.ground_truth.poses[:, :2], axis=0).T)
    assert np.all(step <= 0.5 * dt + 1e-9)


def test_timed_commands() -> None:
    """0.2 m/s from t = 0 (reached after 0.2 / 0.3 s), stop at 2 s: x(2) = 0.4 - 0.2² / 0.6."""
    drive = TimedCommands([0.0, 2.0], [0.2, 0.0], [0.0, 0.0])
    sim = sim_of(room_scenario(), drive=drive)
    sim.run(2.0)
    assert sim.pose[0] - 2.0 == pytest.approx(0.4 - 0.2**2 / 0.6, abs=2e-3)
    sim.run(2.0)
    assert sim.pose[0] - 2.0 == pytest.approx(0.4, abs=3e-3)  # braking: 0.2² / 0.6 more
    assert sim.smoother.v == 0.0


def test_teleop_queue_and_timeout() -> None:
    commands: queue.Queue[tuple[float, float]] = queue.Queue()
    sim = sim_of(room_scenario(), drive=Teleop(commands, timeout=0.5))
    commands.put((0.3, 0.0))
    sim.run(0.4)
    assert sim.smoother.v > 0.1
    sim.run(2.0)  # no new command for > 0.5 s: the base stops
    assert sim.smoother.v == 0.0 and sim.pose[0] > 2.05
    turns = []
    sim.drive = Teleop(lambda t, pose: (0.0, 1.0) if t < 6.0 else None, timeout=0.5)
    sim.run(2.0)
    turns.append(sim.smoother.w)
    assert turns[0] == pytest.approx(1.0)


def test_odometry_follows_truth_without_noise() -> None:
    doc = moving_room(robot={"start": [2.0, 3.0, 0.5], "odometry": {"alphas": [0, 0, 0, 0]}})
    record = sim_of(doc).run(5.0)
    from mapyard.geometry import se2

    in_map = se2.compose(record.ground_truth.poses[0], record.odometry.poses)
    np.testing.assert_allclose(in_map, record.ground_truth.poses, atol=1e-9)
    gt_at_scans = record.ground_truth.interpolate(record.scans.stamps)
    np.testing.assert_allclose(record.scan_poses, gt_at_scans, atol=1e-12)
    assert record.grid.data.shape == (124, 164)
    assert record.ground_truth.frame_id == "map" and record.odometry.frame_id == "odom"
