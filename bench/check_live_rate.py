"""Does the default model, trained on 50 Hz KROCO-layout data, label live-rate windows?

    .venv/bin/python bench/check_live_rate.py [--rate 1000] [--per-skill 2]

Simulates new demonstrations (seeds outside the shipped dataset's) with the project's
simulator sampled at `--rate`, segments each with the core segmenter and labels its
longest contact window with the shipped default model, as the classifier node does live.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'src'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '78')

# E402 below: imported after sys.path puts this checkout's src/ first.
import numpy as np  # noqa: E402

from kroco_ros.core.recognition.model import SkillModel, default_model_path  # noqa: E402
from kroco_ros.core.recognition.segmentation import segment  # noqa: E402
from kroco_ros.core.samples import Samples  # noqa: E402
from kroco_ros.core.skills import SKILLS  # noqa: E402
from kroco_ros.sim.teaching.session import Demonstration  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rate', type=float, default=1000.0)
    ap.add_argument('--per-skill', type=int, default=2)
    ap.add_argument('--seed', type=int, default=77)
    a = ap.parse_args(argv)
    model = SkillModel.load(default_model_path())
    right = total = 0
    for k in range(a.per_skill):
        for skill in SKILLS:
            demo = Demonstration(skill, seed=(a.seed, SKILLS.index(skill), k), rate_hz=a.rate)
            t, rows = [], []
            try:
                while not demo.finished:
                    s = demo.step()
                    t.append(s.t)
                    rows.append(
                        np.concatenate(
                            [
                                s.position,
                                s.orientation,
                                s.force,
                                s.torque,
                                [s.gripper_width, s.grasp_status],
                            ]
                        )
                    )
            finally:
                demo.close()
            r = np.array(rows)
            stream = Samples(
                np.array(t),
                r[:, 0:3],
                r[:, 3:7],
                r[:, 7:10],
                r[:, 10:13],
                r[:, 13],
                r[:, 14].astype(np.int8),
            )
            windows = segment(stream)
            total += 1
            if not windows:
                print(f'{skill:16s} no contact window')
                continue
            w = max(windows, key=lambda x: x.duration)
            verdict = model.label(w)
            label, probs = verdict.skill, verdict.probabilities
            right += label == skill
            print(
                f'{skill:16s} -> {label:16s} confidence {probs.max():.2f}, {len(w)} samples',
                flush=True,
            )
    print(
        f'{a.rate:g} Hz: {right}/{total} right with {default_model_path().name} '
        f'(trained on {model.trained_on}, 50 Hz)'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
