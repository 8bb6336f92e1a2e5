"""`kroco correct` as its own process against a classifier node: it waits for the
correction's receipt and says what happened, in one line, with the exit code."""

import os
import subprocess

import numpy as np
import pytest

pytest.importorskip('rclpy')

from kroco_ros.messages.convert import window_to_msg
from support.classifier_graph import classifier_graph, save_press_slide_model
from support.processes import KROCO
from support.rosutil import spin_until
from support.windows import synthetic_window


@pytest.fixture
def graph(ros_context, tmp_path):
    model = save_press_slide_model(tmp_path / 'model.npz')
    with classifier_graph(ros_context, model, tmp_path / 'corrections.sqlite') as g:
        yield g


def test_kroco_correct_waits_for_the_receipt_and_says_what_happened(graph):
    node, _peer, pub, _corr, labels, _warnings, ex = graph
    kroco = KROCO
    pub.publish(window_to_msg(synthetic_window('press', np.random.default_rng(4)), 300, 'base'))
    assert spin_until(ex, lambda: len(labels) == 1)

    def run(*args, env=None, command='correct'):
        p = subprocess.Popen(
            [kroco, command, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
        )
        assert spin_until(ex, lambda: p.poll() is not None, 60)
        return p.returncode, p.stdout.read()

    code, out = run('300', 'press_and_slide', '--until-in-model')
    assert code == 0 and 'press_and_slide stored' in out, out
    assert 'window 300: in model version 2' in out, out
    code, out = run('301', 'press')
    assert code == 1 and 'refused: unknown window 301' in out, out
    code, out = run('300', 'juggle')
    assert code == 1 and "unknown skill 'juggle'" in out, out
    other = dict(
        os.environ, ROS_DOMAIN_ID=str((int(os.environ.get('ROS_DOMAIN_ID', '0')) + 101) % 232)
    )
    code, out = run('300', 'press', '--wait', '1', env=other)
    assert code == 2 and 'is the classifier running' in out, out
    assert len(node.store) == 1
    # A named teacher takes the verdict back; the model returns to the file's.
    code, out = run('300', '--withdraw', '--teacher', 'ana', '--until-in-model')
    assert code == 0 and 'verdict withdrawn' in out and 'in model version 3' in out, out
    code, out = run('info', command='model')
    assert code == 0 and 'model version 3' in out and 'versions to return to: 0, 2, 3' in out, out
    code, out = run('rollback', '2', command='model')
    assert code == 0 and 'model version 4 now labels' in out, out
    assert node.model.n_training_windows_ == 41 and len(node.store) == 2
    code, out = run('rollback', '7', command='model')
    assert code == 1 and 'no model version 7' in out, out
