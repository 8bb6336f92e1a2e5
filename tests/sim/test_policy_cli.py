"""`kroco policy simulate | rank | train | run | evaluate` end to end, and its bad input."""

import numpy as np
import pytest

pytest.importorskip('pybullet')

from kroco_ros.cli import main
from kroco_ros.core.policy.force_policy import ForcePolicy, read_demonstrations


def test_the_whole_loop_from_the_command_line(tmp_path, capsys):
    demos, model = tmp_path / 'demos.h5', tmp_path / 'policy.npz'
    bag, from_bag = tmp_path / 'teaching', tmp_path / 'from_bag.h5'
    args = ['policy', 'simulate', '-o', str(demos), '--per-start', '1', '--bag', str(bag)]
    assert main(args) == 0
    d, attrs, meta = read_demonstrations(demos)
    assert len(d) == 8 and all(a['success'] for a in attrs) and 'payload' in meta
    # The same demonstrations through a rosbag2 recording: same samples, no tare.
    assert main(['policy', 'from-bag', str(bag), '-o', str(from_bag)]) == 0
    b, _, bmeta = read_demonstrations(from_bag)
    assert len(b) == len(d) and abs(bmeta['rate_hz'] - meta['rate_hz']) < 1
    for x, y in zip(d, b):
        assert y.tare is None
        np.testing.assert_allclose(y.t, x.t - x.t[0], atol=1e-6)
        for k in ('wrench', 'pose', 'joint_position', 'command'):
            np.testing.assert_allclose(getattr(y, k), getattr(x, k), atol=1e-9, err_msg=k)
    assert main(['policy', 'rank', str(demos), '--figure', str(tmp_path / 't.png')]) == 0
    out = capsys.readouterr().out
    assert 'torque.x' in out and (tmp_path / 't.png').stat().st_size > 0
    states = tmp_path / 'states.png'
    train = ['policy', 'train', str(demos), '-o', str(model), '--figure', str(states)]
    assert main([*train, '--states', '4']) == 0  # the inputs by the ranking (BIC: its own test)
    assert states.stat().st_size > 0, 'the Fig. 4-like states picture'
    p = ForcePolicy.load(model)
    assert p.joints == (5, 6), 'the joints that moved: panda_joint6 and panda_joint7'
    ranked = sorted(p.meta['input_ranking'], key=lambda n: -p.meta['input_ranking'][n])
    assert set(p.inputs) == set(ranked[:2]) and all(n.startswith('torque') for n in p.inputs)
    assert 'inputs by mutual information while the teacher acts' in capsys.readouterr().out
    assert main(['policy', 'run', str(model), '--start', '0.3', '-0.5', '--cap', '30']) == 0
    assert 'the ball is out' in capsys.readouterr().out
    assert main(['policy', 'evaluate', str(model), '--random', '0', '--cap', '6']) == 0
    out = capsys.readouterr().out
    assert 'policy   trained' in out and 'MSE' in out


def test_the_walls_task_from_the_command_line(tmp_path, capsys):
    """`--task walls`: the felt-wrench teacher in its trained scenes (two here, to be
    quick), the task carried from the demonstrations to the policy, and evaluate runs the
    walls task's trials and table by default for that policy."""
    demos, model = tmp_path / 'walls.h5', tmp_path / 'walls.npz'
    sim = ['policy', 'simulate', '--task', 'walls', '-o', str(demos), '--per-start', '1']
    assert main([*sim, '--scenes', '2']) == 0
    d, attrs, meta = read_demonstrations(demos)
    assert meta['task'] == 'walls' and len(d) == 2
    assert [a['scene'].tolist() for a in attrs] == [[0, -0.8, 0.0], [0, -0.62, 0.0]]
    train = ['policy', 'train', str(demos), '-o', str(model), '--inputs', 'torque.x,torque.y']
    assert main([*train, '--states', '2']) == 0
    assert ForcePolicy.load(model).meta['task'] == 'walls'
    capsys.readouterr()
    assert main(['policy', 'evaluate', str(model), '--scenes', '1', '--trials', '1']) == 0
    out = capsys.readouterr().out
    assert 'walls task: 1 untrained scenes x 1 trials, cap 4 s' in out
    for label in ('teacher (felt wrench)', 'learned policy', 'policy, zero force input'):
        assert label in out
    assert 'open-loop' not in out.split('goals')[0], 'no search asked for: no open-loop row'
    assert 'goals: policy >= 95 % within 2x' in out


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    junk = tmp_path / 'junk.npz'
    junk.write_bytes(b'\x00' * 10)
    assert main(['policy', 'run', str(junk)]) == 2
    assert main(['policy', 'train', str(tmp_path / 'none.h5'), '-o', str(tmp_path / 'p.npz')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith('kroco policy: error:') for line in err)
    assert not (tmp_path / 'p.npz').exists()
    np.testing.assert_equal(junk.read_bytes(), b'\x00' * 10)  # nothing the user gave is touched
