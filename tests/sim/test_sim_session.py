"""The TeachingSession API the live driver is written against (issue 3, item 5)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('pybullet')

from kroco_ros.core.skills import UnknownSkillError
from kroco_ros.sim.teaching import TeachingSession


def _run(session, max_steps=100_000):
    samples, annotations = [], []
    for _ in range(max_steps):
        if session.done:
            break
        s, a = session.step()
        samples.append(s)
        if a is not None:
            annotations.append(a)
    return samples, annotations


def test_session_api_and_annotation():
    s = TeachingSession(skills=['touch'], rate_hz=100.0, seed=3)
    assert len(s.joint_names) == 9
    samples, annotations = _run(s)
    s.close()
    assert s.done
    assert len(annotations) == 1
    a = annotations[0]
    assert a.skill == 'touch' and a.demo_id == 0
    assert 0 < a.start < a.end <= samples[-1].t
    assert a.tool and a.environment
    x = samples[0]
    assert np.shape(x.position) == (3,) and np.shape(x.orientation) == (4,)
    assert np.shape(x.force) == (3,) and np.shape(x.torque) == (3,)
    assert abs(np.linalg.norm(x.orientation) - 1) < 1e-6
    assert 0.0 <= x.gripper_width <= 1.0 and x.grasp_status in (-1, 0, 1)
    assert len(x.joint_position) == len(x.joint_velocity) == len(x.joint_effort) == 9
    t = np.array([v.t for v in samples])
    assert np.allclose(np.diff(t), 0.01)
    # The annotation arrives right after the demonstration's retreat ends: on the last sample.
    assert samples[-1].t >= a.end


def test_unknown_skill_raises():
    with pytest.raises(UnknownSkillError):
        TeachingSession(skills=['touch', 'juggle'])


def test_repeat_never_done_and_time_runs_on():
    s = TeachingSession(skills=['touch'], rate_hz=50.0, seed=1, repeat=True)
    seen = []
    for _ in range(50 * 25):
        _sample, a = s.step()
        if a is not None:
            seen.append(a)
        if len(seen) == 2:
            break
    assert not s.done
    assert [a.demo_id for a in seen] == [0, 1]
    assert seen[1].start > seen[0].end
    s.close()
