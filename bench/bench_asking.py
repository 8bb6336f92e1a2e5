"""When to ask the teacher (issue 19 item 4): accuracy of the labels told against the
share of labels asked, on labels of environments the model never saw.

    .venv/bin/python bench/bench_asking.py [DATASET] [--plot docs/images/ask_when_unsure.png]

The held-out labels are `kroco train`'s own (core/recognition/asking.py): five folds of
whole environments, each labelled by a model fitted on the other four. For every
confidence threshold, a label below it is asked, the others told; the curve shows the
share asked and the accuracy of the labels told, for the confidence alone and with the
unfamiliar flag (novelty above 1) added. Printed: the model's threshold (ask_below) and
what it catches of the wrong labels and asks of the right ones, beside the goal (75 %
of the wrong at most 10 % of the right), and the same for the flag alone.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))

from machine import describe  # noqa: E402
from plots import finish, pyplot  # noqa: E402

from kroco_ros.core.recognition.asking import ask_threshold, held_out_labels  # noqa: E402
from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel, default_model_path  # noqa: E402
from kroco_ros.core.recognition.training import windows_from_dataset  # noqa: E402

DATASET = ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'


def curve(right, confidence, flag=None):
    """(share asked, accuracy of the told) at every threshold."""
    out = []
    for t in np.linspace(0.0, 1.0, 101):
        asked = confidence < t if flag is None else (confidence < t) | flag
        told = ~asked
        out.append((asked.mean(), right[told].mean() if told.any() else np.nan))
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('dataset', nargs='?', default=str(DATASET))
    ap.add_argument('--plot', default=None, help='write the curve as a PNG')
    args = ap.parse_args()
    tw = windows_from_dataset(read_dataset(args.dataset))
    C = SkillModel.load(default_model_path()).C_
    t0 = time.perf_counter()
    right, conf, flag = held_out_labels(tw.features, tw.skills, tw.environments, C)
    took = time.perf_counter() - t0
    r = ask_threshold(right, conf, flag)
    print(
        f'{len(right)} windows of {len(set(tw.environments))} environments, C = {C:g}; '
        f'held-out accuracy {right.mean():.1%} ({took:.1f} s); {describe()}'
    )
    print(
        f'ask below {r["ask_below"]:.2f}: catches {r["wrong_caught"]:.0%} of the wrong '
        f'labels, asks {r["right_asked"]:.0%} of the right (goal: 75 % at most 10 %)'
    )
    w = r['with_unfamiliar_flag']
    print(
        f'  with the unfamiliar flag added: {w["wrong_caught"]:.0%} caught, '
        f'{w["right_asked"]:.0%} of the right asked'
    )
    print(f'  the flag alone: {flag[~right].mean():.0%} caught, {flag[right].mean():.0%} asked')
    asked = conf < r['ask_below']
    print(f'  labels asked {asked.mean():.0%}; the labels told right {right[~asked].mean():.1%}')
    if args.plot:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(5.5, 3.8))
        for c, label in (
            (curve(right, conf), 'confidence below a threshold'),
            (curve(right, conf, flag), 'the same, or unfamiliar'),
        ):
            ax.plot(100 * c[:, 0], 100 * c[:, 1], label=label)
        ax.plot([100 * asked.mean()], [100 * right[~asked].mean()], 'ko')
        ax.annotate(
            f'ask_below {r["ask_below"]:.2f}',
            (100 * asked.mean(), 100 * right[~asked].mean()),
            textcoords='offset points',
            xytext=(8, -12),
        )
        ax.set_xlabel('labels asked [%]')
        ax.set_ylabel('accuracy of the labels told [%]')
        ax.set_title('held-out environments (5 folds), shipped data')
        finish(fig, ax, args.plot)


if __name__ == '__main__':
    main()
