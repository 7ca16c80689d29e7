"""Rover log (wheel ticks + URG-04LX) and differential-drive odometry from ticks."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mapyard.errors import LogFormatError, ParameterError
from mapyard.formats.log import open_log
from mapyard.formats.rover import URG04LX, RoverLog, ranges_from_mm
from mapyard.scan.odometry import align, odometry_from_ticks
from mapyard.scan.types import INVALID, MAX_RANGE, RETURN, range_status
from tests.conftest import data_file

R, B, TICKS = 0.077, 0.165, 2000  # BreezySLAM's rover: wheel radius, half axle, ticks per turn


def _odo(left: Sequence[float], right: Sequence[float], **kw: Any) -> np.ndarray:
    t = np.arange(len(left), dtype=float)
    args = {"wheel_radius": R, "half_axle": B, "ticks_per_rev": TICKS} | kw
    return odometry_from_ticks(t, left, right, **args).poses


def test_one_wheel_turn_straight_ahead() -> None:
    poses = _odo([0, 2000], [0, 2000])
    assert poses[-1] == pytest.approx([2 * math.pi * R, 0.0, 0.0])


def test_turn_on_the_spot() -> None:
    poses = _odo([0, -1000], [0, 1000])  # half a wheel turn each way
    arc = math.pi * R  # each wheel's path
    assert poses[-1] == pytest.approx([0.0, 0.0, 2 * arc / (2 * B)], abs=1e-12)


def test_fine_steps_follow_a_circle() -> None:
    # Base on a circle of radius 1 m: the outer (right) wheel runs (1 + B) / (1 - B) as far.
    n, quarter = 2000, math.pi / 2
    ticks_per_m = TICKS / (2 * math.pi * R)
    left = np.linspace(0, quarter * (1 - B), n) * ticks_per_m
    right = np.linspace(0, quarter * (1 + B), n) * ticks_per_m
    end = _odo(list(left), list(right))[-1]
    assert end == pytest.approx([1.0, 1.0, quarter], abs=1e-6)  # (sin 90°, 1 - cos 90°)


def test_start_pose_and_wrapping_counters() -> None:
    m = 2**16
    left = [65000, 65500, 464]  # wraps: +500, +500
    right = [100, 600, 1100]
    wrapped = _odo(left, right, counter_modulus=m, start=(1.0, 2.0, math.pi / 2))
    plain = _odo([0, 500, 1000], [100, 600, 1100], start=(1.0, 2.0, math.pi / 2))
    np.testing.assert_allclose(wrapped, plain, atol=1e-12)
    assert plain[-1, :2] == pytest.approx([1.0, 2.0 + 1000 * 2 * math.pi * R / TICKS])


def test_bad_tick_input() -> None:
    with pytest.raises(ParameterError, match=r"stamps must increase: stamps\[2\]"):
        odometry_from_ticks([0, 1, 1], [0, 0, 0], [0, 0, 0], wheel_radius=R, half_axle=B,
                            ticks_per_rev=TICKS)  # fmt: skip
    with pytest.raises(ParameterError, match="wheel_radius"):
        _odo([0, 1], [0, 1], wheel_radius=-1.0)
    with pytest.raises(ParameterError, match="equal-length"):
        odometry_from_ticks([0, 1], [0], [0, 1], wheel_radius=R, half_axle=B, ticks_per_rev=1)
    with pytest.raises(ParameterError, match="finite"):
        _odo([0, float("nan")], [0, 1])


def test_error_codes_become_rep117_states() -> None:
    out = ranges_from_mm(np.array([0.0, 7.0, 19.0, 20.0, 1234.0, 5600.0]))
    assert np.isposinf(out[0]) and np.isnan(out[1]) and np.isnan(out[2])
    assert out[3:].tolist() == pytest.approx([0.02, 1.234, 5.6])
    status = [int(s) for s in range_status(out, URG04LX)]
    assert status == [MAX_RANGE, INVALID, INVALID, RETURN, RETURN, MAX_RANGE]


def _line(t_us: int, left: int, right: int, ranges_mm: Sequence[int | str]) -> str:
    header = [t_us, 0, left, right] + [0] * 21
    return " ".join(map(str, header)) + "  " + " ".join(map(str, ranges_mm)) + " \n"


def test_malformed_lines_and_time_going_back(tmp_path: Path) -> None:
    good: list[int | str] = [1000] * 682
    lines = [
        _line(1_000_000, 0, 0, good),
        "1 2 3\n",
        _line(1_100_000, 10, 10, [*good[:-1], "x"]),
        _line(900_000, 20, 20, good),
        _line(1_200_000, 2000, 2000, [0] * 682),
    ]
    path = tmp_path / "r.dat"
    path.write_text("".join(lines))
    log = open_log(path)
    assert isinstance(log, RoverLog)
    batch = log.read_all()
    assert batch.stamps.tolist() == [1.0, 1.2] and np.all(np.isposinf(batch.ranges[1]))
    assert log.odometry().poses[-1] == pytest.approx([2 * math.pi * R, 0, 0])
    assert "skipped 2 lines that are not 707 finite numbers" in log.notes
    assert "skipped 1 lines whose time did not increase" in log.notes
    (tmp_path / "empty.dat").write_text("1 2 3\n")
    with pytest.raises(LogFormatError):
        RoverLog(tmp_path / "empty.dat")


@pytest.mark.realdata
def test_exp1() -> None:
    path = data_file("logs/rover/exp1.dat")
    raw = np.loadtxt(path)  # an independent read: 25 header fields, then the ranges
    log = open_log(path)
    assert isinstance(log, RoverLog) and log.info().format == "rover"
    batch = log.read_all()
    assert batch.ranges.shape == (len(raw), 682)  # 682 beams, one scan per line
    assert np.array_equal(batch.stamps, raw[:, 0] * 1e-6)
    assert np.count_nonzero(np.isposinf(batch.ranges)) == np.count_nonzero(raw[:, 25:] == 0)
    returns = raw[:, 25:] >= 20
    np.testing.assert_allclose(batch.ranges[returns], raw[:, 25:][returns] / 1000, rtol=1e-6)
    assert log.mount.pose == (0.145, 0.0, 0.0) and log.reference() is None
    odom = log.odometry()
    # Heading after the run: r / (2 b) * 2 pi / 2000 * (right - left ticks gained).
    d_left, d_right = raw[-1, 2] - raw[0, 2], raw[-1, 3] - raw[0, 3]
    heading = R / (2 * B) * 2 * math.pi / TICKS * (d_right - d_left)
    assert odom.poses[-1, 2] == pytest.approx((heading + math.pi) % (2 * math.pi) - math.pi)
    # The midpoint update moves the base by |ds| per step: the path is the wheels' mean travel.
    travel = np.abs(np.diff(raw[:, 2]) + np.diff(raw[:, 3])) / 2 * 2 * math.pi * R / TICKS
    steps = np.linalg.norm(np.diff(odom.poses[:, :2], axis=0), axis=1)
    np.testing.assert_allclose(steps, travel, atol=1e-12)
    assert steps.sum() > (d_left + d_right) / 2 * 2 * math.pi * R / TICKS  # it reversed at times
    # The thesis' 72 ms delay: shifting scans earlier drops the first (97 ms after the start).
    shifted = align(batch, odom, offset_s=-0.072)
    assert (shifted.skipped_before, shifted.skipped_after, len(shifted)) == (1, 0, len(raw) - 1)
