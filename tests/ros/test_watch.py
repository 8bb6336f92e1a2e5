"""`kroco watch`'s node in-process: each label beside the truth, the labels less confident
than the model's ask threshold (asked of the classifier) marked as questions, and what was
asked and told counted at the end (issue 19 item 4)."""

import pytest

pytest.importorskip('rclpy')


def test_labels_below_the_models_threshold_are_questions(ros_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from kroco_msgs.msg import SkillAnnotation, SkillLabel
    from kroco_msgs.srv import GetModelInfo
    from kroco_ros.messages.qos import BURST_QOS
    from kroco_ros.nodes.watch import Watcher
    from support.rosutil import spin_until, wait_for_subscribers

    said = []
    watcher = Watcher(say=said.append, wait_label_s=5.0, context=ros_context)
    # A stand-in for the classifier's model service, under its node name.
    peer = rclpy.create_node('kroco_classifier', context=ros_context)

    def info(request, response):
        response.ask_below = 0.8
        return response

    peer.create_service(GetModelInfo, '~/get_model_info', info)
    labels = peer.create_publisher(SkillLabel, 'skill_labels', BURST_QOS)
    truth = peer.create_publisher(SkillAnnotation, 'annotations', 50)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(watcher)
    ex.add_node(peer)
    assert spin_until(ex, lambda: watcher.ask_below == pytest.approx(0.8), 10)
    assert wait_for_subscribers(ex, [labels, truth])
    for i, (skill, said_skill, conf) in enumerate(
        [('press', 'press', 0.95), ('touch', 'press', 0.6), ('push', 'push', 0.7)]
    ):
        m = SkillLabel(window_id=i, skill=said_skill, confidence=conf)
        m.start.sec, m.end.sec = 10 * i + 1, 10 * i + 3
        labels.publish(m)
        a = SkillAnnotation(demo_id=i, skill=skill)
        a.start.sec, a.end.sec = 10 * i + 1, 10 * i + 3
        truth.publish(a)
    assert spin_until(ex, lambda: len(said) == 3, 10), said
    assert [line.split()[-2:] for line in said] == [['0.95', 'ok'], ['?', 'WRONG'], ['?', 'ok']]
    watcher.finish()
    assert said[-1] == 'asked 2 of 3 labels (confidence below 0.80); of the 1 told, 1 right'
    ex.shutdown()
    watcher.destroy_node()
    peer.destroy_node()
