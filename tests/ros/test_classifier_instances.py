"""The classifier's skill_instances (docs/contract.md SkillInstance): one per final label,
read under the label's skill; one more when a stored correction changes the window's
skill, and the model's again when that verdict is withdrawn; nothing for a verdict that
leaves the skill as it was."""

import numpy as np
import pytest

pytest.importorskip('rclpy')

from kroco_msgs.msg import SkillCorrection, SkillInstance
from kroco_ros.messages.convert import window_to_msg
from kroco_ros.messages.qos import BURST_QOS
from support.classifier_graph import classifier_graph, save_press_slide_model
from support.rosutil import spin_until
from support.windows import T0, synthetic_window


@pytest.fixture(scope='module')
def model_file(tmp_path_factory):
    return save_press_slide_model(tmp_path_factory.mktemp('model') / 'model.npz')


def test_an_instance_per_label_and_per_change_of_the_windows_skill(
    ros_context, model_file, tmp_path
):
    with classifier_graph(ros_context, model_file, tmp_path / 'c.sqlite') as g:
        node, peer, pub, corr, labels, warnings, ex = g
        got: list[SkillInstance] = []
        peer.create_subscription(SkillInstance, 'skill_instances', got.append, BURST_QOS)
        assert spin_until(ex, lambda: peer.count_publishers('skill_instances') > 0)
        rng = np.random.default_rng(3)
        for i, kind in enumerate(['press', 'press_and_slide']):
            pub.publish(window_to_msg(synthetic_window(kind, rng, t0=T0 + 10 * i), 7 + i, 'base'))
        assert spin_until(ex, lambda: len(got) == 2)
        assert [(m.window_id, m.skill, m.corrected) for m in got] == [
            (7, labels[0].skill, False),
            (8, labels[1].skill, False),
        ]
        press = got[0]
        assert press.header.frame_id == 'base' and press.start == labels[0].start
        assert press.end == labels[0].end and press.model_version == labels[0].model_version
        # A press: a force level and a contact normal, read from the window.
        assert np.isfinite(press.force) and press.force > 0
        n = press.contact_normal
        assert abs(np.linalg.norm([n.x, n.y, n.z]) - 1) < 1e-6

        other = 'press_and_slide' if labels[0].skill == 'press' else 'press'
        corr.publish(SkillCorrection(window_id=7, skill=labels[0].skill))  # accepted
        corr.publish(SkillCorrection(window_id=7, skill=other))  # corrected
        assert spin_until(ex, lambda: len(got) == 3)
        assert (got[2].window_id, got[2].skill, got[2].corrected) == (7, other, True)
        corr.publish(SkillCorrection(window_id=7, withdraw=True))
        assert spin_until(ex, lambda: len(got) == 4)
        assert (got[3].skill, got[3].corrected) == (labels[0].skill, False)
        # A correction of a window the classifier never labelled: refused, no instance.
        corr.publish(SkillCorrection(window_id=99, skill='press'))
        assert spin_until(ex, lambda: len(peer.receipts) == 4)
        ex.spin_once(timeout_sec=0.2)
        assert len(got) == 4 and node.instances.published == 4
        assert not [w for w in warnings if 'instance' in w]
