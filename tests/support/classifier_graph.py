"""A classifier node in this process with a peer node that sends it windows and
corrections and collects its labels and receipts: the set-up of the classifier node's
tests (tests/ros) and of the commands that talk to it (tests/processes)."""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np

from kroco_ros.core.recognition.features import extract_many
from kroco_ros.core.recognition.model import SkillModel
from kroco_ros.core.recognition.prefix import Prefixes
from support.rosutil import spin_until, wait_for_subscribers
from support.windows import synthetic_window


def save_press_slide_model(path: Path, prefixes: bool = False) -> Path:
    """A model of 20 synthetic presses and 20 slides, saved at `path` (with `prefixes`,
    also early recognition's, core/recognition/prefix.py)."""
    rng = np.random.default_rng(0)
    kinds = ['press', 'press_and_slide'] * 20
    windows = [synthetic_window(k, rng) for k in kinds]
    model = SkillModel(C=100, trained_on='test windows').fit(extract_many(windows), kinds)
    if prefixes:
        model._with_prefixes(Prefixes.of(windows, kinds))
    model.save(path)
    return path


@contextlib.contextmanager
def classifier_graph(ros_context, model_file: Path, store: Path):
    """Yields (node, peer, window publisher, correction publisher, labels, warnings,
    executor): the node's warnings collected unthrottled, the peer's `labels` and
    `peer.receipts` filling as the executor spins."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from kroco_msgs.msg import ContactWindow, SkillCorrection, SkillCorrectionReceipt, SkillLabel
    from kroco_ros.messages.qos import ALL_KEPT, BURST_QOS
    from kroco_ros.nodes.classifier import Classifier

    node = Classifier(
        context=ros_context,
        parameter_overrides=[
            Parameter('model_path', value=str(model_file)),
            Parameter('corrections_path', value=str(store)),
        ],
    )
    node.limiter.period_s = 0.0
    warnings: list[str] = []
    node.limiter.logger = type('L', (), {'warning': lambda self, t: warnings.append(t)})()
    peer = rclpy.create_node('peer', context=ros_context)
    labels: list = []
    peer.create_subscription(SkillLabel, 'skill_labels', labels.append, BURST_QOS)
    receipts: list = []
    peer.create_subscription(
        SkillCorrectionReceipt, 'skill_correction_receipts', receipts.append, ALL_KEPT
    )
    peer.receipts = receipts
    # As the segmenter and the console do: a burst waits in the queues, none is dropped.
    pub = peer.create_publisher(ContactWindow, 'contact_windows', BURST_QOS)
    # A sender whose queue holds everything it sends (a burst must all arrive).
    corr = peer.create_publisher(SkillCorrection, 'skill_corrections', ALL_KEPT)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(peer)
    try:
        assert wait_for_subscribers(ex, [pub, corr])
        assert spin_until(ex, lambda: peer.count_publishers('skill_labels') > 0)
        assert spin_until(ex, lambda: peer.count_publishers('skill_correction_receipts') > 0)
        yield node, peer, pub, corr, labels, warnings, ex
    finally:
        node.close()
        ex.shutdown()
        node.destroy_node()
        peer.destroy_node()
