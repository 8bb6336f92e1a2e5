"""A new teacher, played from held-out groups: does a correction count? (issue 19, item 3)

    .venv/bin/python bench/bench_new_teacher.py [DATASET] [--reps 10] [--per-group 20]
        [--strategies today,memory,last] [--json OUT] [--plot OUT.png]

For each group of the dataset (an environment, a tool, a teaching-style family; groups
with fewer than three skills merged with the next smallest of their kind until each has
three), a model is trained on every window outside the group and one more group held
out beside it. Then `--per-group` windows drawn from the group are streamed in random
order, `--reps` times over (each with a fresh model): each label the model gives is
checked, a wrong one is corrected with the true skill and the model updated as the
strategy does, and the mistakes are counted by position in the stream. On the second
held-out group (never corrected) the accuracy is measured before and after the session:
"nothing else changes".

Strategies (each a `Learner` below):
- today: what the classifier does now, `SkillModel.retrained` on every correction;
- memory: core.recognition.adaptation.CorrectionMemory on top of the unchanged model;
- last: a baseline that names the skill of the teacher's last correction (the model's
  label before the first one).

Prints per strategy: mean mistakes per group of windows, mistakes in the second half,
groups with a mistake in their second half, the accuracy change on the other group,
and the update cost.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))

from machine import describe  # noqa: E402

from kroco_ros.core.recognition.adaptation import CorrectionMemory  # noqa: E402
from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel, default_model_path  # noqa: E402
from kroco_ros.core.recognition.training import windows_from_dataset  # noqa: E402

DATASET = ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'


def merged_groups(kind: str, values: list[str], skills: list[str], min_skills: int = 3):
    """{group name: window indices}: each value of `kind` a group (for `family`, each
    non-default family value: the windows that have it, as leave-one-family-out holds
    them out; the plain ones are never a group); one with fewer than
    `min_skills` skills is merged with a group that adds a skill it lacks (of those, the
    one of the fewest skills, then the smallest), until each has enough. So a group stays a few environments of a few
    skills, and every skill keeps other environments in training."""
    groups: dict[str, set[int]] = defaultdict(set)
    for i, v in enumerate(values):
        if kind == 'family':  # a window's families: each of its non-default values
            for part in v.split('+'):
                if part != 'plain':
                    groups[part].add(i)
        else:
            groups[v].add(i)

    def kinds(ix) -> set[str]:
        return {skills[i] for i in ix}

    while len(groups) > 1:
        a = min(groups, key=lambda n: (len(kinds(groups[n])), len(groups[n]), n))
        have = kinds(groups[a])
        if len(have) >= min_skills:
            break
        b = max(
            (n for n in groups if n != a),
            key=lambda n: (
                bool(kinds(groups[n]) - have),  # adds a skill it lacks,
                -len(kinds(groups[n])),  # itself of the fewest skills,
                -len(groups[n]),  # the smallest
                n,
            ),
        )
        groups[f'{a}+{b}'] = groups.pop(a) | groups.pop(b)
    return {f'{kind}:{name}': np.array(sorted(ix)) for name, ix in sorted(groups.items())}


class Learner:
    name = ''

    def __init__(self, model: SkillModel):
        self.model = model

    def predict(self, z: np.ndarray) -> str:
        return str(self.model.predict(z[None, :])[0])

    def correct(self, z: np.ndarray, skill: str) -> None:
        raise NotImplementedError


class Today(Learner):
    name = 'today'

    def __init__(self, model):
        super().__init__(model)
        self.base, self.Z, self.s = model, [], []

    def correct(self, z, skill):
        self.Z.append(z)
        self.s.append(skill)
        self.model = self.base.retrained(np.array(self.Z), self.s)


class Memory(Learner):
    name = 'memory'

    def __init__(self, model):
        super().__init__(model)
        self.memory = CorrectionMemory(model)

    def predict(self, z):
        return self.memory.label(z[None, :])[0]

    def correct(self, z, skill):
        self.memory.add(z[None, :], [skill])


class Last(Learner):
    name = 'last'

    def __init__(self, model):
        super().__init__(model)
        self.last: str | None = None

    def predict(self, z):
        return self.last if self.last is not None else super().predict(z)

    def correct(self, z, skill):
        self.last = skill


LEARNERS = {c.name: c for c in (Today, Memory, Last)}


def run(args) -> dict:
    tw = windows_from_dataset(read_dataset(args.dataset))
    Z, skills = tw.features, list(tw.skills)
    C = SkillModel.load(default_model_path()).C_
    kinds = {'environment': tw.environments, 'tool': tw.tools}
    families = getattr(tw, 'families', None)
    if families and len(set(families)) > 1:
        kinds['family'] = families
    groups: dict[str, np.ndarray] = {}
    for kind, values in kinds.items():
        groups.update(merged_groups(kind, list(values), skills))
    names = list(groups)
    rng = np.random.default_rng(args.seed)
    out: dict = {'dataset': str(args.dataset), 'machine': describe(), 'C': C, 'groups': {}}
    per = {
        s: {
            'mistakes': [],
            'by_position': np.zeros(args.per_group),
            'delta': [],
            'cost': [],
            'second_half_repeats': 0,  # its skill was corrected earlier in the same run
        }
        for s in args.strategies
    }
    for gi, g in enumerate(names):
        ix = groups[g]
        # The other group held out beside it: the next one of the same kind.
        kind = g.split(':')[0]
        same = [n for n in names if n.split(':')[0] == kind and n != g]
        other = groups[same[gi % len(same)]] if same else np.array([], int)
        other = np.setdiff1d(other, ix)
        train = np.setdiff1d(np.arange(len(skills)), np.union1d(ix, other))
        if len({skills[i] for i in train}) < 2:
            continue
        model = SkillModel(C=C, trained_on='held out').fit(Z[train], [skills[i] for i in train])
        before = (
            float(np.mean(model.predict(Z[other]) == np.array(skills)[other]))
            if len(other)
            else float('nan')
        )
        out['groups'][g] = {'windows': len(ix), 'skills': sorted({skills[i] for i in ix})}
        for s in args.strategies:
            for _ in range(args.reps):
                learner = LEARNERS[s](model)
                order = rng.permutation(ix)[: args.per_group]
                wrong = np.zeros(args.per_group)
                corrected: set[str] = set()
                for k, i in enumerate(order):
                    if learner.predict(Z[i]) != skills[i]:
                        wrong[k] = 1
                        if k >= len(order) // 2 and skills[i] in corrected:
                            per[s]['second_half_repeats'] += 1
                        corrected.add(skills[i])
                        t0 = time.perf_counter()
                        learner.correct(Z[i], skills[i])
                        per[s]['cost'].append(time.perf_counter() - t0)
                per[s]['mistakes'].append(
                    (g, int(wrong.sum()), int(wrong[len(order) // 2 :].sum()))
                )
                per[s]['by_position'][: len(order)] += wrong[: len(order)]
                if len(other):
                    after = np.mean([learner.predict(Z[i]) == skills[i] for i in other])
                    per[s]['delta'].append(float(after) - before)
        print(f'  {g}: {len(ix)} windows, {len(out["groups"][g]["skills"])} skills', flush=True)
    out['strategies'] = {}
    for s, r in per.items():
        m = np.array([x[1] for x in r['mistakes']])
        second = np.array([x[2] for x in r['mistakes']])
        runs = len(m)
        by_group: dict[str, list[int]] = defaultdict(list)
        for g, n, _ in r['mistakes']:
            by_group[g].append(n)
        out['strategies'][s] = {
            'per_group': {g: float(np.mean(v)) for g, v in by_group.items()},
            'mean_mistakes': float(m.mean()),
            'mean_second_half': float(second.mean()),
            'runs_with_second_half_mistakes': int((second > 0).sum()),
            # Second-half mistakes on a skill the teacher had corrected before in the run
            # (a correction that did not carry over), of all second-half mistakes; the
            # rest are a skill's first mistake, which no correction had a chance to fix.
            'second_half_after_a_correction': int(r['second_half_repeats']),
            'second_half_total': int(second.sum()),
            'runs': runs,
            'by_position': (r['by_position'] / max(1, runs)).tolist(),
            'other_group_delta_mean': float(np.mean(r['delta'])) if r['delta'] else None,
            'other_group_delta_worst': float(np.min(r['delta'])) if r['delta'] else None,
            'update_ms_p50': float(np.median(r['cost']) * 1e3) if r['cost'] else None,
            'update_ms_max': float(np.max(r['cost']) * 1e3) if r['cost'] else None,
        }
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('dataset', nargs='?', default=str(DATASET))
    ap.add_argument('--reps', type=int, default=10)
    ap.add_argument('--per-group', type=int, default=20)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--strategies', default='today,memory,last')
    ap.add_argument('--json')
    ap.add_argument('--plot')
    args = ap.parse_args(argv)
    args.strategies = args.strategies.split(',')
    r = run(args)
    print(
        f'bench_new_teacher: {r["dataset"]}, {len(r["groups"])} groups, {args.reps} reps '
        f'of {args.per_group} windows; {r["machine"]}'
    )
    for s, x in r['strategies'].items():
        print(
            f'  {s:7s} mistakes per group {x["mean_mistakes"]:.2f} (second half '
            f'{x["mean_second_half"]:.2f}; {x["runs_with_second_half_mistakes"]}/{x["runs"]} '
            f'runs with one; {x["second_half_after_a_correction"]} of {x["second_half_total"]} '
            'after a correction of the same skill), other group '
            f'{x["other_group_delta_mean"]:+.3f} '
            f'(worst {x["other_group_delta_worst"]:+.3f}), update p50 {x["update_ms_p50"] or 0:.1f} ms'
        )
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=1))
    if args.plot:
        import matplotlib

        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.5))
        for s, x in r['strategies'].items():
            ax.plot(np.arange(1, args.per_group + 1), x['by_position'], marker='o', label=s)
        ax.set_xlabel('window of the new teacher (in the order shown)')
        ax.set_ylabel('share labelled wrong')
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
    return 0


if __name__ == '__main__':
    sys.exit(main())
