"""kroco-classifier: names the skill of every contact window, and learns from the teacher.

A thin adapter around `core.recognition.classifier.SkillClassifier` (which holds the window memory,
the corrections worker, retraining and the version rule): subscribes to
`contact_windows` and publishes one `skill_labels` message per window; takes the
teacher's verdicts on `skill_corrections` (the same skill as the label means "accepted")
and answers each with a `skill_correction_receipts` message once it is durably stored,
or refused and why (paper Sec. IV, Fig. 3: the user's label feeds back). The correction
callback only queues: the store's fsync and the retraining run on the core's workers.
So does the window callback: windows wait in an inbox bounded in windows and in bytes
(core/inbox.py; a window may hold 100,000 samples) for the labelling thread, so a burst
from a replay or a recovering segmenter waits there instead of overflowing the
middleware's queue unseen; a window the full inbox refuses is counted, warned about
once per run of refusals, and reported. At the end it reports windows labelled and
dropped, corrections stored and refused, and the model version, at INFO through
`<node>.report` (nodes/runner.py).
"""

from __future__ import annotations

import threading

from rclpy.node import Node

from kroco_msgs.msg import ContactWindow, SkillCorrection, SkillCorrectionReceipt, SkillLabel
from kroco_msgs.srv import GetModelInfo, RollbackModel
from kroco_ros.core.inbox import Inbox
from kroco_ros.core.recognition.classifier import BadWindow, SkillClassifier
from kroco_ros.core.recognition.corrections import CorrectionStore, StoreError, default_store_path
from kroco_ros.core.recognition.model import SkillModel, default_model_path
from kroco_ros.core.recognition.model_file import ModelError
from kroco_ros.core.recognition.open_windows import MAX_OPEN, OpenWindows
from kroco_ros.core.recognition.receipt import Receipt
from kroco_ros.core.recognition.threads import lower_thread_priority
from kroco_ros.core.recognition.window_checks import check_window
from kroco_ros.messages.convert import (
    WindowFormatError,
    msg_to_window,
    still_window,
    warm_up_serialization,
)
from kroco_ros.messages.qos import ALL_KEPT, BURST_QOS
from kroco_ros.messages.topics import (
    CONTACT_WINDOWS,
    SKILL_CORRECTION_RECEIPTS,
    SKILL_CORRECTIONS,
    SKILL_LABELS,
)
from kroco_ros.nodes.instances import InstancePublishing
from kroco_ros.nodes.params import ClassifierParams, declare
from kroco_ros.nodes.runner import report_logger, run_node
from kroco_ros.nodes.warn import WarningLimiter


class Classifier(Node):
    def __init__(self, **kwargs):
        super().__init__('kroco_classifier', **kwargs)
        params = declare(self, ClassifierParams)  # nodes/params.py
        model_path = params.model_path or str(default_model_path())
        store_path = params.corrections_path or str(default_store_path())
        self.limiter = WarningLimiter(self.get_logger())

        model = SkillModel.load(model_path)  # ModelError ends the process with one line
        self.store = CorrectionStore(store_path)  # StoreError: one line too
        if self.store.warning:
            self.get_logger().warning(f'corrections store: {self.store.warning}')
        if self.store.imported:
            self.get_logger().info(f'imported {self.store.imported} corrections (earlier format)')
        self.core = SkillClassifier(
            model,
            self.store,
            retrain=params.retrain_on_corrections,
            cache_size=params.window_cache_size,
            retrained_model_path=params.retrained_model_path or None,
            warn=lambda kind, text: self.limiter.warn(kind, text),
            info=self.get_logger().info,
        )
        self.get_logger().info(
            f'model {model_path}: {len(model.classes_)} skills, version {model.model_version}, '
            f'trained on {model.n_training_windows_} windows; {len(self.store)} corrections '
            f'in {store_path}'
        )
        self.pub = self.create_publisher(SkillLabel, SKILL_LABELS, BURST_QOS)
        self.receipts = self.create_publisher(
            SkillCorrectionReceipt, SKILL_CORRECTION_RECEIPTS, ALL_KEPT
        )
        self.instances = (
            InstancePublishing(self, self.core.remembered, params.window_cache_size)
            if params.publish_instances
            else None
        )
        model.label(still_window())  # first-call costs before the first window
        # The prefix model is fitted on first use (a second or two of CPU): in the
        # background and at the retraining's lower priority, so neither the first open
        # window nor the other nodes starting beside this one wait for it.
        threading.Thread(target=_fit_prefix_model, args=(model,), daemon=True).start()
        warm_up_serialization(SkillLabel(skills=list(model.classes_)))
        self.inbox: Inbox[ContactWindow] = Inbox(WINDOW_INBOX, WINDOW_INBOX_BYTES)
        self._labelling = threading.Thread(target=self._label_loop, daemon=True)
        self._labelling.start()
        self.create_subscription(ContactWindow, CONTACT_WINDOWS, self._on_window, BURST_QOS)
        self.create_subscription(SkillCorrection, SKILL_CORRECTIONS, self._on_correction, ALL_KEPT)
        self.create_service(GetModelInfo, '~/get_model_info', self._on_model_info)
        self.create_service(RollbackModel, '~/rollback_model', self._on_rollback)
        self.open_updates = 0  # open windows' updates received
        self.provisional = 0  # provisional labels published
        self.open = OpenWindows()
        self._open_lock = threading.Lock()  # open windows: the labeller's, seen by corrections
        self._held: dict[int, list[SkillCorrection]] = {}  # open window -> its corrections
        self._closing: dict[int, int] = {}  # closed windows queued, not yet labelled

    @property
    def model(self) -> SkillModel:
        return self.core.model

    def _on_window(self, msg: ContactWindow) -> None:
        if not msg.open:
            with self._open_lock:  # its updates still queued are skipped: the final is here
                self._closing[msg.id] = self._closing.get(msg.id, 0) + 1
        queued, first = self.inbox.put(msg, _window_bytes(msg))
        if not queued and not msg.open:
            self._closed_done(msg.id)
        if first:
            self.get_logger().warning(
                f'window {msg.id} dropped: {len(self.inbox)} windows wait to be labelled, '
                f'at most {WINDOW_INBOX} or {WINDOW_INBOX_BYTES >> 20} MiB; the windows '
                'dropped until labelling catches up are counted in the final report'
            )

    def _label_loop(self) -> None:
        while (msg := self.inbox.get()) is not None:
            try:
                self._label(msg)
            except Exception as e:
                self.limiter.warn('label', f'window {msg.id} not labelled: {e}')

    def _label(self, msg: ContactWindow) -> None:
        if msg.open:
            self.open_updates += 1
            with self._open_lock:
                behind = msg.id in self._closing
            if not behind:  # a provisional label after its final one would say nothing
                self._label_open(msg)
            return
        self._closed_done(msg.id)
        try:
            window = msg_to_window(msg)
            label = self.core.label(window, msg.id)
        except (WindowFormatError, BadWindow) as e:
            self.limiter.warn(getattr(e, 'kind', 'format'), f'window {msg.id} dropped: {e}')
            self._closed(msg.id)  # corrections held for it are refused: unknown window
            return
        self._closed(msg.id)
        self.pub.publish(
            self._label_msg(msg, label, list(label.skills), label.model_version, False, 1.0)
        )
        ask = (
            f', unfamiliar (novelty {label.novelty:.1f}): ask the teacher'
            if label.unfamiliar
            else ''
        )
        self.get_logger().info(f'window {msg.id}: {label.skill} ({label.confidence:.2f}){ask}')
        if self.instances is not None:  # after the label: it never waits for the instance
            self.instances.labelled(msg, window, label)

    def _closed_done(self, window_id: int) -> None:
        with self._open_lock:
            left = self._closing.pop(window_id, 1) - 1
            if left > 0:
                self._closing[window_id] = left

    def _label_open(self, msg: ContactWindow) -> None:
        """A provisional label of an open window's samples so far, by the model's prefix
        model (core/recognition/prefix.py); its final label comes with the closed window,
        which holds every sample, from the final model as always."""
        try:
            part = msg_to_window(msg)
            with self._open_lock:
                so_far = self.open.update(msg.id, msg.first_sample, part)
        except WindowFormatError as e:
            self.limiter.warn('format', f'window {msg.id} update dropped: {e}')
            return
        if so_far is None:
            self.limiter.warn(
                'open', f'window {msg.id}: an update was lost; no provisional label until it closes'
            )
            return
        model = self.core.model
        try:
            check_window(so_far)
            got = model.label_prefix(so_far)
        except ValueError:  # (BadWindow too) too short or damaged so far: the final decides
            return
        if got is None:  # no prefixes in the model file, or their model is still being fitted
            return
        label, skills, progress = got
        self.pub.publish(self._label_msg(msg, label, skills, model.model_version, True, progress))
        self.provisional += 1

    def _label_msg(self, msg, label, skills, version: int, provisional: bool, progress: float):
        """The SkillLabel of window `msg` (a closed window's final label, or an open
        one's provisional label) from a core label or WindowLabel."""
        out = SkillLabel()
        out.header.stamp = self.get_clock().now().to_msg()
        out.header.frame_id = msg.header.frame_id
        out.window_id = msg.id
        out.start, out.end = msg.start, msg.end
        out.skill = label.skill
        out.skills = skills
        out.probabilities = label.probabilities.tolist()
        out.confidence = label.confidence
        out.model_version = int(version)
        out.novelty = label.novelty
        out.unfamiliar = label.unfamiliar
        out.provisional = provisional
        out.progress = progress
        return out

    def _closed(self, window_id: int) -> None:
        """The window is closed (and remembered, if it could be labelled): the corrections
        the teacher sent while it was open go to the core now, in their order."""
        with self._open_lock:
            self.open.close(window_id)
            held = self._held.pop(window_id, [])
        for m in held:
            self._submit(m)

    def _on_correction(self, msg: SkillCorrection) -> None:
        # A correction of a window still open (an answer to a provisional label) waits for
        # its closed form: it applies to the window the final label names (at most
        # HELD_PER_WINDOW per window; beyond, the oldest goes on and is refused).
        go = [msg]
        with self._open_lock:
            if msg.window_id in self.open and not msg.withdraw:
                held = self._held.setdefault(msg.window_id, [])
                held.append(msg)
                go = [held.pop(0)] if len(held) > HELD_PER_WINDOW else []
                if len(self._held) > MAX_OPEN:  # a window that never closed: let it go
                    go += self._held.pop(next(iter(self._held)))
        for m in go:
            self._submit(m)

    def _submit(self, msg: SkillCorrection) -> None:
        stamp = msg.header.stamp
        self.core.submit(
            msg.window_id,
            msg.skill,
            stamp.sec * 1_000_000_000 + stamp.nanosec,
            self._send,
            teacher=msg.teacher,
            withdraw=msg.withdraw,
        )

    def _send(self, r: Receipt) -> None:
        out = SkillCorrectionReceipt()
        out.header.stamp = self.get_clock().now().to_msg()
        out.window_id = r.window_id
        out.correction_stamp.sec, out.correction_stamp.nanosec = divmod(r.stamp_ns, 1_000_000_000)
        out.skill = r.skill
        out.stored = r.stored
        out.confirmed = r.confirmed
        out.reason = r.reason
        out.model_version = r.model_version
        out.status = r.status
        out.teacher = r.teacher
        out.withdraw = r.withdraw
        if not self.context.ok():
            # Stopping (SIGINT, SIGTERM): the context is shut before close() lets the last
            # retraining's receipts out; the corrections are stored, the receipts cannot go.
            return
        self.receipts.publish(out)
        if self.instances is not None:
            self.instances.receipt(r)

    def _on_model_info(self, request, response):
        m = self.core.model
        response.skills = list(m.classes_)
        response.feature_names = list(m.feature_names)
        response.model_version = int(m.model_version)
        response.training_windows = int(m.n_training_windows_)
        response.trained_on = str(m.trained_on)
        c = self.core
        response.corrections_stored = self.store.n_counted()
        response.corrections_in_model = int((m.extra_metadata or {}).get('n_corrections', 0))
        response.damaged_rows = len(self.store.damaged)
        response.retrain_failures = c.retrain_failures
        response.last_retrain_error = c.last_retrain_error
        response.versions = [0, *self.store.versions()]
        response.ask_below = float(m.ask_below)
        return response

    def _on_rollback(self, request, response):
        # Waits for the retraining (well under a second with 1,000 corrections); the
        # windows that arrive meanwhile wait in the middleware's queue (BURST_QOS).
        response.ok, response.message, response.model_version = self.core.rollback(
            int(request.model_version), timeout=ROLLBACK_WAIT_S
        )
        if not response.ok:
            self.get_logger().warning(
                f'rollback to version {request.model_version}: {response.message}'
            )
        return response

    def close(self) -> None:
        self.inbox.close()  # the windows already queued are still labelled
        self._labelling.join(30.0)
        self.core.close()
        self.store.close()
        c = self.core
        dropped = (
            f', dropped {self.inbox.dropped} (the inbox was full)' if self.inbox.dropped else ''
        )
        report_logger(self).info(
            f'labelled {c.labelled} windows{dropped} ({self.provisional} provisional labels of '
            f'{self.open_updates} open updates), stored {c.stored} corrections '
            f'({c.refused} refused), model version {c.model.model_version}'
        )


#: Corrections of one open window held until it closes.
HELD_PER_WINDOW = 100
#: The longest a rollback waits for the corrections being stored and its retraining.
ROLLBACK_WAIT_S = 20.0
#: The labelling inbox: a burst of a thousand windows (a replay at speed, a segmenter
#: catching up) waits whole; 256 MiB holds 2 million samples, 20 of the longest windows.
WINDOW_INBOX = 2000
WINDOW_INBOX_BYTES = 256 << 20
# Bytes a window sample holds (t, position, orientation, force, torque, width, status).
_SAMPLE_BYTES = 8 * (1 + 3 + 4 + 3 + 3 + 1) + 1


def _fit_prefix_model(model: SkillModel) -> None:
    lower_thread_priority()
    model.prefix_model()


def _window_bytes(msg: ContactWindow) -> int:
    return len(msg.gripper_width) * _SAMPLE_BYTES


def main(args=None) -> None:
    run_node(
        'kroco-classifier',
        Classifier,
        args=args,
        startup_errors=(ModelError, StoreError, ValueError),
    )


if __name__ == '__main__':
    main()
