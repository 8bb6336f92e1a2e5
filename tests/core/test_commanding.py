"""The command interface's limits without ROS (core/commanding.py): the step clamp, the
wrench's magnitude and timeout, the abort's hold and stamps, refused bad values."""

from __future__ import annotations

import numpy as np
import pytest

from kroco_ros.core.commanding import CommandLimits, CommandMailbox, clamp_pose
from kroco_ros.core.geometry import axis_angle_quat, rotvec_between

UP = np.array([0.0, 0.0, 0.0, 1.0])


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _box():
    clock = Clock()
    return CommandMailbox(CommandLimits(), clock), clock


def test_a_far_target_is_moved_to_the_step_limit_along_the_way_to_it():
    tcp = np.array([0.5, 0.0, 0.2])
    far = axis_angle_quat(np.array([0.0, 1.0, 0.0]), 1.0)
    p, q, clamped = clamp_pose(tcp + [0.0, 0.3, 0.4], far, tcp, UP, 0.05, 0.3)
    assert clamped
    assert np.linalg.norm(p - tcp) == pytest.approx(0.05)
    assert np.allclose((p - tcp) / 0.05, [0.0, 0.6, 0.8])
    assert np.linalg.norm(rotvec_between(UP, q)) == pytest.approx(0.3)
    assert np.allclose(rotvec_between(UP, q) / 0.3, [0.0, 1.0, 0.0])
    near = tcp + [0.01, 0.0, 0.0]
    p, q, clamped = clamp_pose(near, UP, tcp, UP, 0.05, 0.3)
    assert not clamped and np.array_equal(p, near)


def test_the_wrench_is_limited_in_magnitude_and_falls_to_zero_after_the_timeout():
    box, clock = _box()
    assert box.offer_wrench((0.0, 0.0, -100.0), (0.0, 3.0, 4.0)).startswith('limited')
    w = box.read().wrench
    assert np.allclose(w[:3], [0.0, 0.0, -40.0])
    assert np.allclose(w[3:], [0.0, 2.4, 3.2])  # |m| 5 -> 4, its direction kept
    clock.t += 0.09
    assert np.any(box.read().wrench != 0)
    clock.t += 0.02  # 0.11 s since it came
    assert not np.any(box.read().wrench)
    assert box.offer_wrench((np.nan, 0.0, 0.0), (0.0, 0.0, 0.0)).startswith('refused')
    assert not np.any(box.read().wrench)


def test_bad_targets_and_widths_are_refused_and_the_last_holds():
    box, _ = _box()
    assert box.offer_target((0.5, 0.0, 0.2), UP) is None
    for p, q in (
        ((np.nan, 0.0, 0.2), UP),
        ((0.5, 0.0, np.inf), UP),
        ((0.5, 0.0, 0.2), (0.0, 0.0, 0.0, 0.0)),
        ((0.5, 0.0), UP),
    ):
        assert box.offer_target(p, q).startswith('refused')
    c = box.read()
    assert c.target_seq == 1 and np.allclose(c.target[0], [0.5, 0.0, 0.2])
    assert box.offer_target((0.5, 0.0, 0.2), (0.0, 0.0, 0.0, 1.02)) is None  # normalised
    assert np.linalg.norm(box.read().target[1]) == pytest.approx(1.0)
    for w in (-0.1, 1.1, float('nan')):
        assert box.offer_opening(w).startswith('refused')
    assert box.read().opening is None
    assert box.offer_opening(0.7) is None and box.read().opening == 0.7
    assert box.refused == 7


def test_an_abort_drops_target_and_wrench_and_holds_off_commands():
    box, clock = _box()
    box.offer_target((0.5, 0.0, 0.2), UP)
    box.offer_wrench((0.0, 0.0, -10.0), (0.0, 0.0, 0.0))
    box.abort(now_ns=5_000_000_000)
    c = box.read()
    assert c.abort_seq == 1 and c.target is None and not np.any(c.wrench)
    clock.t += 0.4  # within abort_hold_s: everything ignored
    assert box.offer_target((0.6, 0.0, 0.2), UP).startswith('ignored')
    assert box.offer_wrench((0.0, 0.0, -10.0), (0.0, 0.0, 0.0)).startswith('ignored')
    assert box.offer_opening(1.0).startswith('ignored')
    assert box.holding()
    clock.t += 0.2  # after it: a command stamped before the abort still is
    assert not box.holding()
    assert box.offer_target((0.6, 0.0, 0.2), UP, stamp_ns=4_900_000_000).startswith('ignored')
    assert box.read().target is None
    assert box.offer_target((0.6, 0.0, 0.2), UP, stamp_ns=5_100_000_000) is None
    assert box.offer_target((0.7, 0.0, 0.2), UP) is None  # unstamped: taken
    c = box.read()
    assert c.target_seq == 3 and c.target[0][0] == 0.7
