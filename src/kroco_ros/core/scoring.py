"""Matching recognised windows to the teacher's ground truth, and scoring them.

A label belongs to the demonstration whose annotated contact interval it overlaps most.
Used by `kroco demo`, the offline labeller and the benchmarks alike.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Interval:
    key: int  # demo_id for truth, window_id for labels
    skill: str
    start: float  # s
    end: float  # s
    confidence: float = 1.0


def overlap(a: Interval, b: Interval) -> float:
    return max(0.0, min(a.end, b.end) - max(a.start, b.start))


def match(
    truth: list[Interval], labels: list[Interval]
) -> tuple[list[tuple[Interval, Interval | None]], list[Interval]]:
    """Pairs (truth, label or None) in truth order, and the labels that overlap no truth.
    Each truth takes the label overlapping it most; each label serves one truth."""
    used: set[int] = set()
    pairs = []
    for tr in sorted(truth, key=lambda i: i.start):
        best, best_ov = None, 0.0
        for j, lb in enumerate(labels):
            if j in used:
                continue
            ov = overlap(tr, lb)
            if ov > best_ov:
                best, best_ov = j, ov
        if best is not None:
            used.add(best)
        pairs.append((tr, labels[best] if best is not None else None))
    spurious = [lb for j, lb in enumerate(labels) if j not in used]
    return pairs, spurious


@dataclass(frozen=True)
class Score:
    demonstrations: int
    labelled: int
    correct: int
    spurious: int

    @property
    def accuracy(self) -> float:
        return self.correct / self.demonstrations if self.demonstrations else 0.0

    def summary(self) -> str:
        return (
            f'accuracy {self.accuracy * 100:.1f} % ({self.correct} of {self.demonstrations} '
            f'demonstrations recognised; {self.demonstrations - self.labelled} without a '
            f'window, {self.spurious} windows outside any demonstration)'
        )


def score(pairs: list[tuple[Interval, Interval | None]], spurious: list[Interval]) -> Score:
    labelled = sum(1 for _, lb in pairs if lb is not None)
    correct = sum(1 for tr, lb in pairs if lb is not None and lb.skill == tr.skill)
    return Score(len(pairs), labelled, correct, len(spurious))
