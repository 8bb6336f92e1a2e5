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


def test_the_skill_so_far_is_shown_as_it_evolves_then_the_final_one(ros_context):
    """Issue 22: provisional labels are shown (a line when a window's skill so far is first
    said or changes, or one status line rewritten in place on a terminal), never scored."""
    import io

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from kroco_msgs.msg import SkillAnnotation, SkillLabel
    from kroco_ros.messages.qos import BURST_QOS
    from kroco_ros.nodes.watch import StatusLine, Watcher
    from support.rosutil import spin_until

    said, out = [], io.StringIO()
    line = StatusLine(out)
    shown = []
    logged = Watcher(say=said.append, wait_label_s=5.0, context=ros_context)
    live = Watcher(
        say=line.say,
        status=lambda t: (shown.append(t), line.show(t)),
        wait_label_s=5.0,
        context=ros_context,
    )
    peer = rclpy.create_node('label_source', context=ros_context)
    labels = peer.create_publisher(SkillLabel, 'skill_labels', BURST_QOS)
    truth = peer.create_publisher(SkillAnnotation, 'annotations', 50)
    ex = SingleThreadedExecutor(context=ros_context)
    for n in (logged, live, peer):
        ex.add_node(n)
    assert spin_until(ex, lambda: min(p.get_subscription_count() for p in (labels, truth)) >= 2, 10)
    for skill, conf, progress in [('press', 0.4, 0.2), ('press', 0.6, 0.4), ('touch', 0.5, 0.7)]:
        m = SkillLabel(window_id=7, skill=skill, confidence=conf, provisional=True)
        m.progress = progress
        m.start.sec = 1
        labels.publish(m)
    final = SkillLabel(window_id=7, skill='press', confidence=0.9, progress=1.0)
    final.start.sec, final.end.sec = 1, 3
    labels.publish(final)
    a = SkillAnnotation(demo_id=0, skill='press')
    a.start.sec, a.end.sec = 1, 3
    truth.publish(a)
    assert spin_until(ex, lambda: len(said) == 3 and 'ok\n' in out.getvalue(), 10), said
    assert said[:2] == ['window 7: press? 20 % (0.40)', 'window 7: touch? 70 % (0.50)']
    assert said[2].split()[-2:] == ['0.90', 'ok'] and 'recognised press' in said[2]
    assert shown == [
        'window 7: press? 20 % (0.40)',
        'window 7: press? 40 % (0.60)',
        'window 7: touch? 70 % (0.50)',
        'window 7: press (0.90)',
    ]
    # The demo line went above the status line, which stays the window's final label.
    assert out.getvalue().endswith('ok\nwindow 7: press (0.90)')
    assert logged.provisional == live.provisional == 3
    assert logged.finish().correct == 1 and len(logged.labels) == 1
    ex.shutdown()
    for n in (logged, live, peer):
        n.destroy_node()
