"""Matching recognised windows to the teacher's ground truth by overlap, and scoring them.

A label belongs to the demonstration whose annotated contact interval it overlaps most.
The only place that matches by overlap: `kroco demo` and `kroco watch`, the console, the
offline labeller (also live windows to offline ones) and the benchmarks all use it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol, TypeVar


class Span(Protocol):
    @property
    def start(self) -> float: ...
    @property
    def end(self) -> float: ...


S = TypeVar('S', bound=Span)


@dataclass(frozen=True)
class Annotation:
    """The teacher's ground truth for one demonstration (a SkillAnnotation message)."""

    demo_id: int
    skill: str
    start: float  # when the contact interaction began [s]
    end: float  # when it ended [s]
    tool: str = ''
    environment: str = ''


@dataclass(frozen=True)
class Interval:
    """A recognised contact window: its label over its time span."""

    key: int  # window_id
    skill: str
    start: float  # s
    end: float  # s
    confidence: float = 1.0


def overlap(a: Span, b: Span) -> float:
    return max(0.0, min(a.end, b.end) - max(a.start, b.start))


def most_overlapping(span: Span, candidates: Iterable[S], same_start: bool = False) -> S | None:
    """The candidate overlapping `span` most (the first of equals), None if none overlaps.
    `same_start`: a candidate with no overlap that starts where `span` starts also counts
    (one-sample windows have no length)."""
    best, best_ov = None, 0.0
    for c in candidates:
        ov = min(span.end, c.end) - max(span.start, c.start)
        if ov > best_ov or (same_start and ov == best_ov == 0 and c.start == span.start):
            best, best_ov = c, ov
    return best


def match(
    truth: list[Annotation], labels: list[Interval]
) -> tuple[list[tuple[Annotation, Interval | None]], list[Interval]]:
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


def score(pairs: list[tuple[Annotation, Interval | None]], spurious: list[Interval]) -> Score:
    labelled = sum(1 for _, lb in pairs if lb is not None)
    correct = sum(1 for tr, lb in pairs if lb is not None and lb.skill == tr.skill)
    return Score(len(pairs), labelled, correct, len(spurious))
