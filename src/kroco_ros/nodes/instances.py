"""The classifier's `skill_instances`: what each labelled skill is, for doing it again.

One `SkillInstance` (core/instances, docs/skills.md) after each final label, read from the
closed window under the label's skill; and one more each time a stored correction gives
the window another skill than its last instance had (`corrected` true), or a withdrawal
takes the window back to the model's skill. It runs on the thread that labelled or stored
(the labelling thread, the corrections worker), after the label or receipt went out, so a
label never waits for it; a window that cannot be read gets a warning and no instance.
"""

from __future__ import annotations

import collections
import threading
from dataclasses import dataclass, replace

from kroco_msgs.msg import SkillInstance
from kroco_ros.core.instances import extract
from kroco_ros.core.recognition.receipt import STORED, Receipt
from kroco_ros.messages.instances import instance_to_msg
from kroco_ros.messages.qos import BURST_QOS
from kroco_ros.messages.topics import SKILL_INSTANCES


@dataclass(frozen=True)
class _Published:
    skill: str  # of the window's last instance
    model_skill: str  # the final label's
    model_version: int
    start: object  # builtin_interfaces/Time: the contact window's own start and end
    end: object
    frame_id: str


class InstancePublishing:
    """Owned by the classifier node; `remembered(window_id)` gives a labelled window's
    samples (the core classifier's memory, which corrections use too)."""

    def __init__(self, node, remembered, keep: int):
        self.node = node
        self.remembered = remembered
        self.keep = max(1, int(keep))
        self.pub = node.create_publisher(SkillInstance, SKILL_INSTANCES, BURST_QOS)
        self._windows: collections.OrderedDict[int, _Published] = collections.OrderedDict()
        self._lock = threading.Lock()
        self.published = 0

    def labelled(self, msg, window, label) -> None:
        """After the final label of closed window `msg` (its samples `window`)."""
        seen = _Published(
            label.skill,
            label.skill,
            int(label.model_version),
            msg.start,
            msg.end,
            msg.header.frame_id,
        )
        self._publish(msg.id, window, seen, corrected=False)

    def receipt(self, r: Receipt) -> None:
        """After a receipt went out: a stored verdict that changes the window's skill."""
        if r.status != STORED or not r.stored:
            return
        with self._lock:
            seen = self._windows.get(r.window_id)
        if seen is None:  # labelled before a restart, or long ago: its label is gone too
            return
        skill = seen.model_skill if r.withdraw else r.skill
        if skill == seen.skill:
            return
        kept = self.remembered(r.window_id)
        if kept is None:
            return
        self._publish(
            r.window_id, kept, replace(seen, skill=skill), corrected=skill != seen.model_skill
        )

    def _publish(self, window_id: int, window, seen: _Published, corrected: bool) -> None:
        try:
            inst = extract(
                window,
                seen.skill,
                window_id=window_id,
                model_version=seen.model_version,
                corrected=corrected,
                frame_id=seen.frame_id,
            )
        except ValueError as e:
            self.node.limiter.warn('instance', f'window {window_id}: no skill instance: {e}')
            return
        out = instance_to_msg(inst, self.node.get_clock().now().nanoseconds)
        out.start, out.end = seen.start, seen.end  # exact: the window's sample times are floats
        with self._lock:
            self._windows[window_id] = seen
            self._windows.move_to_end(window_id)
            while len(self._windows) > self.keep:
                self._windows.popitem(last=False)
        if not self.node.context.ok():
            return
        self.pub.publish(out)
        self.published += 1
