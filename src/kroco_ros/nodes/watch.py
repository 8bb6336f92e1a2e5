"""A console view of the graph: each recognised skill beside the teacher's truth.

Subscribes to `skill_labels` and `annotations`; prints one line per demonstration once
its label is in (or once it is clearly missed), and scores the session at the end with
core.recognition.scoring, the same matching the offline labeller and the benchmarks use.
A label less confident than the model's ask threshold (asked of the classifier,
GetModelInfo.ask_below) is a question to the teacher: marked `?`, and counted at the end
beside the accuracy of the labels told.

While a contact goes on, the classifier's provisional labels say the skill so far
(`window 12: press? 40 %`: how far into a typical press the contact is). With a status
line (`kroco watch` on a terminal, StatusLine) they are written over each other in place,
then the window's final label; without one (`kroco demo`, a log) a line is printed when a
window's provisional skill is first said or changes. They are never scored.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

from rclpy.node import Node

from kroco_msgs.msg import SkillAnnotation, SkillLabel
from kroco_ros.core.recognition.scoring import (
    Annotation,
    Interval,
    Score,
    match,
    most_overlapping,
    score,
)
from kroco_ros.messages.convert import time_to_ns
from kroco_ros.messages.qos import BURST_QOS
from kroco_ros.messages.topics import ANNOTATIONS, SKILL_LABELS


def _s(t) -> float:
    return time_to_ns(t) * 1e-9


class StatusLine:
    """One line of a terminal rewritten in place (`show`), kept below the lines printed
    (`say`) meanwhile."""

    def __init__(self, out=None):
        self.out = out if out is not None else sys.stdout
        self.text = ''

    def show(self, text: str) -> None:
        self.text = text
        self.out.write('\r\x1b[K' + text)
        self.out.flush()

    def say(self, line: str) -> None:
        self.out.write('\r\x1b[K' + line + '\n' + self.text)
        self.out.flush()


def so_far(m) -> str:
    """A provisional label as the teacher reads it: `window 12: press? 40 % (0.62)`."""
    return f'window {m.window_id}: {m.skill}? {round(100 * m.progress)} % ({m.confidence:.2f})'


class Watcher(Node):
    def __init__(
        self,
        say=print,
        wait_label_s: float = 3.0,
        status: Callable[[str], None] | None = None,
        **kwargs,
    ):
        super().__init__('kroco_watch', **kwargs)
        self.say = say
        self.status = status  # a line rewritten in place, or None: provisional lines printed
        self._so_far: dict[int, str] = {}  # window id -> provisional skill last printed
        self.wait_label_s = wait_label_s
        self.truth: list[Annotation] = []
        self.labels: list[Interval] = []
        self._pending: list[tuple[float, Annotation]] = []  # (received at, truth)
        self._shown: set[int] = set()  # window ids already printed
        self.t0: float | None = None
        self.create_subscription(SkillLabel, SKILL_LABELS, self._on_label, BURST_QOS)
        self.create_subscription(SkillAnnotation, ANNOTATIONS, self._on_annotation, 50)
        self.create_timer(0.1, self._report)
        self.ask_below = 0.0  # until the classifier says its model's
        self.provisional = 0  # provisional labels seen (not scored)
        from .model_info import ask_when_known

        ask_when_known(self, self._set_ask_below)

    def _set_ask_below(self, threshold: float) -> None:
        self.ask_below = threshold

    def _rel(self, t: float) -> float:
        if self.t0 is None:
            self.t0 = t
        return t - self.t0

    def _on_label(self, m: SkillLabel) -> None:
        if m.provisional:  # a window still open: its final label is what is scored
            self.provisional += 1
            if self.status is not None:
                self.status(so_far(m))
            elif self._so_far.get(m.window_id) != m.skill:
                self._so_far[m.window_id] = m.skill
                self.say(so_far(m))
            return
        self._so_far.pop(m.window_id, None)
        if self.status is not None:
            asked = ' ?' if m.confidence < self.ask_below else ''
            self.status(f'window {m.window_id}: {m.skill} ({m.confidence:.2f}){asked}')
        self.labels.append(Interval(m.window_id, m.skill, _s(m.start), _s(m.end), m.confidence))

    def _on_annotation(self, m: SkillAnnotation) -> None:
        tr = Annotation(m.demo_id, m.skill, _s(m.start), _s(m.end), m.tool, m.environment)
        self.truth.append(tr)
        self._pending.append((time.monotonic(), tr))

    def _report(self, final: bool = False) -> None:
        now = time.monotonic()
        keep = []
        for received, tr in self._pending:
            lb = most_overlapping(tr, (lb for lb in self.labels if lb.key not in self._shown))
            if lb is not None:
                self._shown.add(lb.key)
                mark = 'ok' if lb.skill == tr.skill else 'WRONG'
                asked = '?' if lb.confidence < self.ask_below else ' '
                self.say(
                    f'demo {tr.demo_id:3d} at {self._rel(tr.start):7.2f} s  truth {tr.skill:16s} '
                    f'recognised {lb.skill:16s} {lb.confidence:4.2f} {asked} {mark}'
                )
            elif final or now - received > self.wait_label_s:
                self.say(
                    f'demo {tr.demo_id:3d} at {self._rel(tr.start):7.2f} s  truth {tr.skill:16s} '
                    f'no contact window recognised  MISSED'
                )
            else:
                keep.append((received, tr))
        self._pending = keep

    def finish(self) -> Score:
        self._report(final=True)
        pairs, spurious = match(self.truth, self.labels)
        for lb in spurious:
            self.say(
                f'window {lb.key} at {self._rel(lb.start):7.2f} s recognised {lb.skill} '
                'outside any demonstration'
            )
        found = [(tr, lb) for tr, lb in pairs if lb is not None]
        if self.ask_below > 0.0 and found:
            told = [(tr, lb) for tr, lb in found if lb.confidence >= self.ask_below]
            right = sum(tr.skill == lb.skill for tr, lb in told)
            self.say(
                f'asked {len(found) - len(told)} of {len(found)} labels (confidence below '
                f'{self.ask_below:.2f}); of the {len(told)} told, {right} right'
            )
        return score(pairs, spurious)
