"""How well the unfamiliar-window flag (`Novelty`, docs/recognition.md) separates skills
the model never saw from held-out windows of the skills it knows.

For each skill s: train on the windows of the other seven skills, minus a random quarter
(seed 0) held out; then the rate of s's windows flagged unfamiliar (the flag's purpose)
and the rate of the held-out quarter of the seven known skills flagged (false flags: a
flag that fires on everything is worthless). Prints one row per held-out skill and the
means. Usage: bench/bench_novelty.py [DATASET] (default: the shipped dataset)."""

from __future__ import annotations

import sys

import numpy as np

from kroco_ros.core.recognition.dataset import read_dataset
from kroco_ros.core.recognition.model import SkillModel, default_model_path
from kroco_ros.core.recognition.novelty import UNFAMILIAR_ABOVE
from kroco_ros.core.recognition.training import windows_from_dataset
from kroco_ros.core.skills import SKILLS


def held_out_rates(Z: np.ndarray, skills: np.ndarray, held_out: str, seed: int = 0):
    """(flagged rate of the held-out skill, false-flag rate of the known skills' held-out
    quarter, their most common predicted label) for one skill held out of training."""
    test = np.random.default_rng(seed).random(len(skills)) < 0.25
    train = (skills != held_out) & ~test
    m = SkillModel(C=100).fit(Z[train], list(skills[train]))
    novel = m.novelty(Z[skills == held_out])
    familiar = m.novelty(Z[(skills != held_out) & test])
    predicted = m.predict(Z[skills == held_out])
    taken, counts = np.unique(predicted, return_counts=True)
    return (
        float((novel > UNFAMILIAR_ABOVE).mean()),
        float((familiar > UNFAMILIAR_ABOVE).mean()),
        str(taken[np.argmax(counts)]),
    )


def main(argv: list[str]) -> int:
    path = argv[0] if argv else default_model_path().parent / 'kroco_sim.h5'
    tw = windows_from_dataset(read_dataset(path))
    Z, skills = tw.features, np.array(tw.skills)
    print(f'{path}: {len(skills)} windows')
    print(f'{"skill held out":<16} {"flagged":>8} {"false flags":>12}  taken for, mostly')
    rows = []
    for s in SKILLS:
        flagged, false, taken = held_out_rates(Z, skills, s)
        rows.append((flagged, false))
        print(f'{s:<16} {flagged:>8.2f} {false:>12.3f}  {taken}')
    f, ff = np.mean(rows, axis=0)
    print(f'{"mean":<16} {f:>8.2f} {ff:>12.3f}')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
