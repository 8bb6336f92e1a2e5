"""The classifier node in-process: labels, corrections that retrain, and bad input survived."""

import numpy as np
import pytest

pytest.importorskip('rclpy')


from kroco_msgs.msg import ContactWindow, SkillCorrection, SkillCorrectionReceipt
from kroco_msgs.srv import GetModelInfo, RollbackModel
from kroco_ros.core.recognition.features import FEATURE_NAMES
from kroco_ros.core.samples import Samples
from kroco_ros.messages.convert import window_to_msg
from support.classifier_graph import classifier_graph, save_press_slide_model
from support.rosutil import spin_until
from support.windows import T0, synthetic_window


@pytest.fixture(scope='module')
def model_file(tmp_path_factory):
    return save_press_slide_model(tmp_path_factory.mktemp('model') / 'model.npz')


@pytest.fixture
def graph(ros_context, model_file, tmp_path):
    with classifier_graph(ros_context, model_file, tmp_path / 'corrections.sqlite') as g:
        yield g


def test_labels_windows_and_retrains_on_corrections(graph):
    node, peer, pub, corr, labels, warnings, ex = graph
    rng = np.random.default_rng(1)
    truth = ['press', 'press_and_slide', 'press', 'press_and_slide']
    for i, kind in enumerate(truth):
        pub.publish(window_to_msg(synthetic_window(kind, rng, t0=T0 + 10 * i), 100 + i, 'base'))
    assert spin_until(ex, lambda: len(labels) == 4)
    assert [m.skill for m in labels] == truth
    for m in labels:
        assert list(m.skills) == ['press', 'press_and_slide']
        assert abs(sum(m.probabilities) - 1) < 1e-5
        assert m.confidence == pytest.approx(max(m.probabilities))
        assert m.model_version == 1
    assert labels[1].window_id == 101 and labels[1].start.sec == int(T0 + 10)

    # The teacher says window 102 was a slide after all, and accepts window 101.
    corr.publish(SkillCorrection(window_id=102, skill='press_and_slide'))
    corr.publish(SkillCorrection(window_id=101, skill='press_and_slide'))
    # Each is receipted twice: stored (no model has it yet), then in the model that does.
    assert spin_until(ex, lambda: len(peer.receipts) == 4, 15)
    r = {(m.window_id, m.status): m for m in peer.receipts}
    STORED, IN_MODEL = SkillCorrectionReceipt.STORED, SkillCorrectionReceipt.IN_MODEL
    assert r[102, STORED].stored and not r[102, STORED].confirmed
    assert r[102, STORED].model_version == 0
    assert r[101, STORED].stored and r[101, STORED].confirmed and r[101, STORED].reason == ''
    assert spin_until(ex, lambda: node.model.model_version >= 2 and node.core.stored == 2, 15)
    assert {r[w, IN_MODEL].model_version for w in (101, 102)} <= {2, 3}
    assert r[101, IN_MODEL].teacher == '' and not r[101, IN_MODEL].withdraw
    stored = list(node.store.corrections())
    assert [c.skill for c in stored] == ['press_and_slide', 'press_and_slide']
    assert stored[0].window_id == 102 and stored[0].predicted == 'press'
    assert spin_until(ex, lambda: node.model.n_training_windows_ == 42, 15)

    # An open window's update is not labelled: its label comes with the closed window.
    update = window_to_msg(synthetic_window('press', rng, t0=T0 + 100), 200, 'base')
    update.open = True
    pub.publish(update)
    pub.publish(window_to_msg(synthetic_window('press', rng, t0=T0 + 100), 200, 'base'))
    assert spin_until(ex, lambda: len(labels) == 5)
    assert labels[-1].model_version >= 2 and node.open_updates == 1
    assert not any(m.provisional for m in labels) and all(m.progress == 1.0 for m in labels)

    client = peer.create_client(GetModelInfo, '/kroco_classifier/get_model_info')
    assert client.wait_for_service(timeout_sec=5)
    future = client.call_async(GetModelInfo.Request())
    assert spin_until(ex, future.done)
    info = future.result()
    assert info.model_version == node.model.model_version
    assert len(info.feature_names) == len(FEATURE_NAMES)
    assert '2 corrections' in info.trained_on
    assert info.corrections_stored == 2 and info.corrections_in_model == 2
    assert info.damaged_rows == 0 and info.retrain_failures == 0 and not info.last_retrain_error
    assert info.versions[0] == 0 and info.model_version in info.versions

    # Window 102's verdict withdrawn by a named teacher; then back to the model file.
    corr.publish(SkillCorrection(window_id=102, withdraw=True, teacher='ana'))
    assert spin_until(ex, lambda: sum(m.withdraw for m in peer.receipts) == 2, 15)
    w = [m for m in peer.receipts if m.withdraw]
    assert [m.status for m in w] == [STORED, IN_MODEL] and w[0].teacher == 'ana'
    assert spin_until(ex, lambda: node.model.n_training_windows_ == 41, 15)
    rollback = peer.create_client(RollbackModel, '/kroco_classifier/rollback_model')
    assert rollback.wait_for_service(timeout_sec=5)
    future = rollback.call_async(RollbackModel.Request(model_version=0))
    assert spin_until(ex, future.done, 30)
    done = future.result()
    assert done.ok and done.model_version == node.model.model_version
    assert node.model.n_training_windows_ == 40 and len(node.store) == 3  # nothing deleted
    future = rollback.call_async(RollbackModel.Request(model_version=999))
    assert spin_until(ex, future.done, 30)
    assert not future.result().ok and 'no model version 999' in future.result().message
    assert not warnings


def test_bad_windows_and_corrections_are_dropped_with_a_warning(graph):
    node, peer, pub, corr, labels, warnings, ex = graph
    rng = np.random.default_rng(2)
    empty = ContactWindow(id=1)
    one = window_to_msg(synthetic_window('press', rng).slice(0, 1), 2, 'base')
    nan_w = synthetic_window('press', rng)
    nan_w.force[5, 2] = np.nan
    ragged = window_to_msg(synthetic_window('press', rng), 4, 'base')
    ragged.torque = ragged.torque[:-2]
    for m in (empty, one, window_to_msg(nan_w, 3, 'base'), ragged):
        pub.publish(m)
    corr.publish(SkillCorrection(window_id=999, skill='press'))  # never labelled
    corr.publish(SkillCorrection(window_id=1, skill='juggle'))  # no such skill
    assert spin_until(ex, lambda: len(warnings) >= 6)
    text = '\n'.join(warnings)
    for expected in (
        'window 1 dropped',
        'window 2 dropped',
        'window 3 dropped: NaN',
        'window 4 dropped',
        'unknown window 999',
        "unknown skill 'juggle'",
    ):
        assert expected in text, expected
    assert spin_until(ex, lambda: len(peer.receipts) == 2)
    reasons = sorted(m.reason for m in peer.receipts)
    assert 'unknown skill' in reasons[0] and 'unknown window 999' in reasons[1]
    assert not any(m.stored for m in peer.receipts)
    assert not labels and node.core.stored == 0 and len(node.store) == 0
    # Still working:
    pub.publish(window_to_msg(synthetic_window('press_and_slide', rng), 5, 'base'))
    assert spin_until(ex, lambda: len(labels) == 1)
    assert labels[0].skill == 'press_and_slide'


def _turn(rng, t0=T0, rate=200.0):
    """A window like no training window of the fixture model: the tool turns 90 degrees
    against 1 Nm while pressing (a turn, which the press/slide model never saw)."""
    w = synthetic_window('press', rng, t0=t0, rate=rate)
    n = len(w)
    a = np.linspace(0.0, np.pi / 2, n)
    q = np.column_stack([np.zeros(n), np.zeros(n), np.sin(a / 2), np.cos(a / 2)])
    torque = np.zeros((n, 3))
    torque[:, 2] = -1.0
    return Samples(w.t, w.position, q, w.force, torque, w.gripper_width, w.grasp_status)


def test_labels_say_how_unfamiliar_a_window_is(graph):
    _node, _peer, pub, _corr, labels, _warnings, ex = graph
    rng = np.random.default_rng(7)
    wins = [
        synthetic_window('press', rng, t0=T0),
        synthetic_window('press_and_slide', rng, t0=T0 + 10),
    ]
    wins.append(_turn(rng, t0=T0 + 20))
    for i, w in enumerate(wins):
        pub.publish(window_to_msg(w, 200 + i, 'base'))
    assert spin_until(ex, lambda: len(labels) == 3)
    assert [m.unfamiliar for m in labels] == [False, False, True]
    assert labels[2].novelty > 1.0 >= max(labels[0].novelty, labels[1].novelty) >= 0.0
    # The confidence stays the calibrated probability of the label (docs/recognition.md).
    assert labels[2].confidence == pytest.approx(max(labels[2].probabilities))


def test_a_thousand_corrections_in_a_second_all_get_a_receipt(graph):
    node, peer, pub, corr, labels, _warnings, ex = graph
    rng = np.random.default_rng(3)
    node.core.cache_size = 2000
    n_windows = 20
    for i in range(n_windows):  # contact_windows keeps 10: one at a time
        pub.publish(window_to_msg(synthetic_window('press', rng, t0=T0 + 10 * i), 1000 + i, 'base'))
        assert spin_until(ex, lambda n=i + 1: len(labels) == n, 30)
    for k in range(1000):
        m = SkillCorrection(window_id=1000 + k % n_windows, skill='press')
        m.header.stamp.sec, m.header.stamp.nanosec = 1, k
        corr.publish(m)
    first = peer.receipts  # the stored receipts, then the in-model ones as retrainings end
    assert spin_until(ex, lambda: sum(m.status == m.STORED for m in first) == 1000, 120)
    stored = [m for m in first if m.status == m.STORED]
    assert sorted(m.correction_stamp.nanosec for m in stored) == list(range(1000))
    assert all(m.stored and m.confirmed and m.model_version == 0 for m in stored)
    assert len(node.store) == 1000
    assert spin_until(ex, lambda: len(first) == 2000, 120)
    in_model = [m for m in first if m.status == m.IN_MODEL]
    assert sorted(m.correction_stamp.nanosec for m in in_model) == list(range(1000))


def test_a_burst_of_a_thousand_windows_is_labelled_whole(graph):
    """Issue 20 item 2: 1,000 windows published without pause (a replay at speed, a
    segmenter catching up) reached the classifier as 87 labels, without a count."""
    node, _peer, pub, _corr, labels, warnings, ex = graph
    rng = np.random.default_rng(8)
    msgs = [
        window_to_msg(synthetic_window('press', rng, t0=T0 + 2 * i, dur=0.4), 1000 + i, 'base')
        for i in range(1000)
    ]
    for m in msgs:
        pub.publish(m)
    assert spin_until(ex, lambda: len(labels) == 1000, 120), len(labels)
    assert [m.window_id for m in labels] == list(range(1000, 2000))  # in order, none twice
    assert node.core.labelled == 1000 and node.inbox.dropped == 0 and not warnings


def test_windows_a_full_inbox_refuses_are_counted_and_warned_about_once(graph):

    node, _peer, pub, _corr, labels, _warnings, ex = graph
    # The labelling thread held up (a retraining hogging the core, a slow disk) with an
    # inbox of five: the burst beyond it is refused, counted, and said once.
    gate, held, _ = _hold_labeller(node)
    small = node.inbox
    small.max_items = 5
    said = []
    node.get_logger().warning = said.append  # (the node's own logger, not the limiter's)
    rng = np.random.default_rng(9)
    msgs = [
        window_to_msg(synthetic_window('press', rng, t0=T0 + 2 * i), 3000 + i, 'base')
        for i in range(41)
    ]
    pub.publish(msgs[0])  # the labeller takes this one and is held up with it
    assert spin_until(ex, held.is_set, 30)
    for m in msgs[1:]:
        pub.publish(m)
    assert spin_until(ex, lambda: small.dropped + len(small) >= 40, 30)
    gate.set()
    assert spin_until(ex, lambda: node.core.labelled + small.dropped == 41, 30)
    assert small.dropped == 35 and len(said) == 1 and 'window 3006 dropped' in said[0]
    assert spin_until(ex, lambda: len(labels) == node.core.labelled == 6, 30)


def test_an_open_window_gets_provisional_labels_and_then_its_final_one(
    ros_context, tmp_path_factory, tmp_path
):
    """Issue 22: updates of a window still open get provisional labels under its id, with
    how far the contact is; the closed window's final label is the one it gets without
    any update."""
    from kroco_ros.core.recognition.prefix import prefix

    path = save_press_slide_model(tmp_path_factory.mktemp('m') / 'model.npz', prefixes=True)
    with classifier_graph(ros_context, path, tmp_path / 'corrections.sqlite') as g:
        node, _peer, pub, _corr, labels, warnings, ex = g
        assert spin_until(ex, lambda: node.model.prefixes_.fitted is not None, 30)
        w = synthetic_window('press_and_slide', np.random.default_rng(11), dur=1.6)
        start, sent = w.t[0], 0
        for s in (0.4, 0.8, 1.2):
            so_far = prefix(w, s)
            part = so_far.slice(sent, len(so_far))
            pub.publish(window_to_msg(part, 77, 'base', open_from=(start, sent)))
            sent = len(so_far)
        assert spin_until(ex, lambda: len(labels) == 3)
        pub.publish(window_to_msg(w, 77, 'base'))
        assert spin_until(ex, lambda: len(labels) == 4)
        provisional, final = labels[:3], labels[3]
        assert all(m.provisional and m.window_id == 77 for m in provisional)
        progress = [m.progress for m in provisional]
        assert progress == sorted(progress) and progress[0] > 0
        assert all(m.start == final.start for m in provisional)
        assert not final.provisional and final.progress == 1.0 and final.window_id == 77
        alone = node.model.label(w)
        assert final.skill == alone.skill
        assert np.allclose(final.probabilities, alone.probabilities, atol=1e-6)
        assert node.provisional == 3 and node.open_updates == 3 and not warnings
        # The teacher answers a provisional label while the contact goes on: the correction
        # waits for the closed window and is stored for it, then receipted as any other.
        corr, peer = g[3], g[1]
        pub.publish(window_to_msg(w.slice(0, 60), 79, 'base', open_from=(start, 0)))
        assert spin_until(ex, lambda: 79 in node.open)
        corr.publish(SkillCorrection(window_id=79, skill='press'))
        spin_until(ex, lambda: False, 0.5)
        assert not peer.receipts and len(node.store) == 0
        pub.publish(window_to_msg(w, 79, 'base'))
        assert spin_until(ex, lambda: len(peer.receipts) >= 1, 15)
        first = peer.receipts[0]
        assert first.window_id == 79 and first.stored and first.skill == 'press'
        (row,) = node.store.corrections(with_windows=False)
        assert row.window_id == 79 and row.predicted == final.skill
        labels.clear()
        # A lost update: no provisional label until the window closes, said once.
        pub.publish(window_to_msg(w.slice(0, 40), 78, 'base', open_from=(start, 0)))
        pub.publish(window_to_msg(w.slice(60, 80), 78, 'base', open_from=(start, 60)))
        assert spin_until(ex, lambda: node.open_updates == 6 and len(warnings) == 1)
        assert 'window 78: an update was lost' in warnings[0]


def test_updates_still_queued_when_their_closed_window_comes_are_skipped(
    ros_context, tmp_path_factory, tmp_path
):
    """A classifier behind (issue 21: each final label waited behind some 22 provisional
    ones): an open window's updates still in the inbox when its closed window arrives get
    no provisional label, so the final one comes sooner; they are still counted."""

    from kroco_ros.core.recognition.prefix import prefix

    path = save_press_slide_model(tmp_path_factory.mktemp('m') / 'model.npz', prefixes=True)
    with classifier_graph(ros_context, path, tmp_path / 'corrections.sqlite') as g:
        node, _peer, pub, _corr, labels, warnings, ex = g
        assert spin_until(ex, lambda: node.model.prefixes_.fitted is not None, 30)
        gate, held, label = _hold_labeller(node)
        rng = np.random.default_rng(12)
        pub.publish(window_to_msg(synthetic_window('press', rng, t0=T0), 90, 'base'))
        assert spin_until(ex, held.is_set, 30)  # the labeller is busy with window 90
        node.core.label = label
        w = synthetic_window('press_and_slide', rng, t0=T0 + 10, dur=1.6)
        start, sent = w.t[0], 0
        for s in (0.4, 0.8, 1.2):
            so_far = prefix(w, s)
            pub.publish(
                window_to_msg(so_far.slice(sent, len(so_far)), 91, 'base', open_from=(start, sent))
            )
            sent = len(so_far)
        pub.publish(window_to_msg(w, 91, 'base'))
        assert spin_until(ex, lambda: len(node.inbox) == 4)
        gate.set()
        assert spin_until(ex, lambda: len(labels) == 2)
        assert [(m.window_id, m.provisional) for m in labels] == [(90, False), (91, False)]
        assert node.open_updates == 3 and node.provisional == 0 and not warnings
        assert node._closing == {}


def _hold_labeller(node):
    """The labelling thread held up at its next window until the returned gate is set
    (a retraining hogging the core, a slow disk): (gate, held, the real label)."""
    import threading

    gate, held = threading.Event(), threading.Event()
    label = node.core.label

    def held_up(*a):
        held.set()
        gate.wait(30)
        return label(*a)

    node.core.label = held_up
    return gate, held, label
