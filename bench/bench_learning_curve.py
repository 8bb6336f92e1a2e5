"""Learning curve: accuracy against the teacher's corrections, through the running classifier.

    .venv/bin/python bench/bench_learning_curve.py [--per-skill 2] [--plot OUT.png]

The shipped dataset's contact windows are split once (seeded): 25 % held out for
evaluation, never shown; from the rest, `--per-skill` windows of each skill train the
starting model (`SkillModel().fit`: C by k-fold CV with k = the fewest windows of a
skill, at most 5; C = 100 when a skill has a single window); the remaining windows are
sent, in random order, to a real `kroco_classifier` node as ContactWindow messages. A
simulated teacher reads each SkillLabel and, when it is wrong, publishes a SkillCorrection
with the true skill on `skill_corrections` and waits for its receipt and the retraining.
Printed: held-out accuracy and the accuracy of the labels sent so far, against the number
of corrections; with `--plot`, the curve as a PNG. Needs ROS (set ROS_DOMAIN_ID).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

# E402 below: the imports follow the environment set above, before rclpy is imported
# (the house rule: discovery stays on this machine).
import numpy as np  # noqa: E402

from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.features import extract  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel  # noqa: E402
from kroco_ros.core.recognition.segmentation import segment  # noqa: E402


def _spin_until(ex, cond, timeout=60.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        ex.spin_once(timeout_sec=0.01)
    return cond()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--per-skill', type=int, default=2)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--plot', metavar='OUT.png')
    args = ap.parse_args()

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from kroco_msgs.msg import ContactWindow, SkillCorrection, SkillCorrectionReceipt, SkillLabel
    from kroco_ros.messages.convert import window_to_msg
    from kroco_ros.messages.qos import ALL_KEPT
    from kroco_ros.messages.topics import (
        CONTACT_WINDOWS,
        SKILL_CORRECTION_RECEIPTS,
        SKILL_CORRECTIONS,
        SKILL_LABELS,
    )
    from kroco_ros.nodes.classifier import Classifier

    ds = read_dataset(ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5')
    windows, truth = [], []
    for it in ds.interactions:
        ws = segment(it.samples)
        if ws:
            w = max(ws, key=lambda s: s.duration)
            if len(w) > 2:
                windows.append(w)
                truth.append(it.skill)
    rng = np.random.default_rng(args.seed)
    order = rng.permutation(len(windows))
    test = order[: len(order) // 4]
    rest = order[len(order) // 4 :]
    start, stream, seen = [], [], {}
    for i in rest:
        if seen.get(truth[i], 0) < args.per_skill:
            start.append(i)
            seen[truth[i]] = seen.get(truth[i], 0) + 1
        else:
            stream.append(i)
    Z = np.array([extract(w) for w in windows])
    t0 = time.perf_counter()
    model = SkillModel(trained_on='start').fit(Z[start], [truth[i] for i in start])
    print(
        f'start: {len(start)} windows ({args.per_skill} per skill), C = {model.C_:g} '
        f'(trained in {time.perf_counter() - t0:.2f} s); {len(stream)} windows sent, '
        f'{len(test)} held out'
    )
    tmp = Path(tempfile.mkdtemp())
    model.save(tmp / 'start.npz')
    ctx = Context()
    rclpy.init(context=ctx)
    node = Classifier(
        context=ctx,
        parameter_overrides=[
            Parameter('model_path', value=str(tmp / 'start.npz')),
            Parameter('corrections_path', value=str(tmp / 'corrections.sqlite')),
            Parameter('window_cache_size', value=len(windows) + 10),
        ],
    )
    teacher = rclpy.create_node('teacher', context=ctx)
    labels, receipts = {}, []
    teacher.create_subscription(
        SkillLabel, SKILL_LABELS, lambda m: labels.__setitem__(m.window_id, m), 100
    )
    teacher.create_subscription(
        SkillCorrectionReceipt, SKILL_CORRECTION_RECEIPTS, receipts.append, ALL_KEPT
    )
    pub = teacher.create_publisher(ContactWindow, CONTACT_WINDOWS, 10)
    corr = teacher.create_publisher(SkillCorrection, SKILL_CORRECTIONS, ALL_KEPT)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(teacher)
    assert _spin_until(ex, lambda: pub.get_subscription_count() and corr.get_subscription_count())
    assert _spin_until(ex, lambda: teacher.count_publishers(SKILL_CORRECTION_RECEIPTS) > 0)

    def held_out() -> float:
        m = node.model
        return float(np.mean(m.predict(Z[test]) == np.array([truth[i] for i in test])))

    curve = [(0, 0, held_out(), float('nan'))]  # (windows sent, corrections, held-out, online)
    right = 0
    print(f'{"sent":>5} {"corrections":>11} {"held-out acc":>12} {"labels right so far":>19}')
    print(f'{0:5d} {0:11d} {curve[0][2]:12.3f} {"":>19}')
    for k, i in enumerate(stream, start=1):
        wid = 10_000 + k
        pub.publish(window_to_msg(windows[i], wid, 'base'))
        assert _spin_until(ex, lambda w=wid: w in labels), f'no label for window {wid}'
        if labels[wid].skill == truth[i]:
            right += 1
        else:
            n = len(receipts)
            msg = SkillCorrection(window_id=wid, skill=truth[i])
            msg.header.stamp = teacher.get_clock().now().to_msg()
            corr.publish(msg)
            assert _spin_until(ex, lambda n=n: len(receipts) > n)
            assert receipts[-1].stored, receipts[-1].reason
            assert _spin_until(ex, lambda: node.core.wait_idle(0))
        n_corr = node.core.stored
        if k % 20 == 0 or k == len(stream):
            curve.append((k, n_corr, held_out(), right / k))
            print(f'{k:5d} {n_corr:11d} {curve[-1][2]:12.3f} {right / k:19.3f}')
    print(f'model version {node.model.model_version}, {node.model.n_training_windows_} windows')
    node.close()
    ex.shutdown()
    node.destroy_node()
    teacher.destroy_node()
    ctx.try_shutdown()
    if args.plot:
        import matplotlib

        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

        c = np.array(curve)
        fig, ax = plt.subplots(figsize=(6, 3.6), dpi=120)
        ax.plot(c[:, 1], c[:, 2], 'o-', label='held-out windows')
        ax.plot(c[1:, 1], c[1:, 3], 's--', label='labels sent so far')
        ax.set_xlabel("teacher's corrections")
        ax.set_ylabel('accuracy')
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(loc='lower right')
        ax.set_title(f'start: {args.per_skill} demonstrations per skill')
        fig.tight_layout()
        fig.savefig(args.plot)
        print(f'wrote {args.plot}')
    sys.exit(0)


if __name__ == '__main__':
    main()
