"""kroco-classifier: names the skill of every contact window, and learns from the teacher.

Subscribes to `contact_windows`, publishes one `skill_labels` message per window with the
model's class probabilities. Takes the teacher's verdicts on `skill_corrections` (the
same skill as the label means "accepted"): each is first saved to the corrections
dataset (KROCO layout, written atomically), then the model is retrained in the
background on its training set plus every correction, and the new model, with a higher
`model_version`, takes over (paper Sec. IV, Fig. 3: the user's label feeds back).
"""

from __future__ import annotations

import collections
import os
import threading
from pathlib import Path

from rclpy.node import Node

from kroco_msgs.msg import ContactWindow, SkillCorrection, SkillLabel
from kroco_msgs.srv import GetModelInfo
from kroco_ros.core.corrections import CorrectionStore
from kroco_ros.core.model import ModelError, SkillModel, default_model_path
from kroco_ros.core.skills import UnknownSkillError, skill_id
from kroco_ros.nodes.convert import (
    WindowFormatError,
    msg_to_window,
    still_window,
    warm_up_serialization,
)
from kroco_ros.nodes.runner import run_node
from kroco_ros.nodes.warn import WarningLimiter


def default_corrections_path() -> Path:
    base = os.environ.get('XDG_DATA_HOME') or os.path.expanduser('~/.local/share')
    return Path(base) / 'kroco_ros' / 'corrections.h5'


class Classifier(Node):
    def __init__(self, **kwargs):
        super().__init__('kroco_classifier', **kwargs)
        p = self.declare_parameter
        model_path = str(p('model_path', '').value) or str(default_model_path())
        self.retrain = bool(p('retrain_on_corrections', True).value)
        corrections = str(p('corrections_path', '').value) or str(default_corrections_path())
        self.retrained_model_path = str(p('retrained_model_path', '').value)
        self.cache_size = int(p('window_cache_size', 200).value)
        self.limiter = WarningLimiter(self.get_logger())

        self.model = SkillModel.load(model_path)  # ModelError ends the process with one line
        self.get_logger().info(
            f'model {model_path}: {len(self.model.skills)} skills, version '
            f'{self.model.model_version}, trained on {self.model.n_training_windows} windows'
        )
        self.store = CorrectionStore(corrections)
        if self.store.warning:
            self.get_logger().warning(f'corrections file: {self.store.warning}')
        self._windows: collections.OrderedDict[int, object] = collections.OrderedDict()
        self._lock = threading.Lock()
        self._retrain_wanted = threading.Event()
        self._stopping = threading.Event()
        self.labelled = 0
        self.corrections = 0

        self.pub = self.create_publisher(SkillLabel, 'skill_labels', 10)
        self.model.predict(still_window())  # first-call costs before the first window
        warm_up_serialization(SkillLabel(skills=list(self.model.skills)))
        self.create_subscription(ContactWindow, 'contact_windows', self._on_window, 10)
        self.create_subscription(SkillCorrection, 'skill_corrections', self._on_correction, 10)
        self.create_service(GetModelInfo, '~/get_model_info', self._on_model_info)
        self._worker = threading.Thread(target=self._retrain_loop, name='retrain', daemon=True)
        self._worker.start()
        if self.retrain and len(self.store):
            self.get_logger().info(f'{len(self.store)} corrections from {corrections}: retraining')
            self._retrain_wanted.set()

    # -- labelling -------------------------------------------------------------------
    def _on_window(self, msg: ContactWindow) -> None:
        try:
            window = msg_to_window(msg)
        except WindowFormatError as e:
            self.limiter.warn('format', f'window {msg.id} dropped: {e}')
            return
        if len(window) < 2 or window.duration <= 0:
            self.limiter.warn(
                'short', f'window {msg.id} dropped: {len(window)} sample(s), too short to measure'
            )
            return
        if not window.finite_mask().all():
            self.limiter.warn('nan', f'window {msg.id} dropped: NaN or infinite values')
            return
        model = self.model
        try:
            verdict = model.label(window)
        except ValueError as e:
            self.limiter.warn('predict', f'window {msg.id} dropped: {e}')
            return
        out = SkillLabel()
        out.header.stamp = self.get_clock().now().to_msg()
        out.header.frame_id = msg.header.frame_id
        out.window_id = msg.id
        out.start, out.end = msg.start, msg.end
        skill = out.skill = verdict.skill
        out.skills = list(model.skills)
        out.probabilities = [float(v) for v in verdict.probabilities]
        out.confidence = verdict.confidence
        out.unfamiliar, out.novelty = verdict.unfamiliar, verdict.novelty
        out.model_version = int(model.model_version)
        self.pub.publish(out)
        self.labelled += 1
        with self._lock:
            self._windows[msg.id] = (window, skill)
            while len(self._windows) > self.cache_size:
                self._windows.popitem(last=False)
        self.get_logger().info(
            f'window {msg.id}: {skill} ({out.confidence:.2f})'
            + (
                f', unfamiliar (novelty {out.novelty:.1f}): ask the teacher'
                if out.unfamiliar
                else ''
            )
        )

    # -- corrections -----------------------------------------------------------------
    def _on_correction(self, msg: SkillCorrection) -> None:
        try:
            skill = skill_id(msg.skill)
        except UnknownSkillError as e:
            self.limiter.warn('skill', f'correction for window {msg.window_id} ignored: {e}')
            return
        with self._lock:
            entry = self._windows.get(msg.window_id)
        if entry is None:
            self.limiter.warn(
                'unknown',
                f'correction for unknown window {msg.window_id} ignored '
                f'(the last {self.cache_size} labelled windows are kept)',
            )
            return
        window, predicted = entry
        # Saved first: a correction is never lost, whatever happens to retraining.
        self.store.add(
            window,
            skill,
            window_id=msg.window_id,
            predicted=predicted,
            model_version=self.model.model_version,
        )
        self.corrections += 1
        verdict = 'accepted' if skill == predicted else f'corrected from {predicted}'
        self.get_logger().info(f'window {msg.window_id}: {skill} {verdict}')
        if self.retrain:
            self._retrain_wanted.set()

    def _retrain_loop(self) -> None:
        base = self.model
        while not self._stopping.is_set():
            if not self._retrain_wanted.wait(timeout=0.2):
                continue
            self._retrain_wanted.clear()
            try:
                windows, skills = self.store.windows()
                features = [base.features(w) for w in windows]
                new = base.retrained(features, skills)
                new.model_version = max(new.model_version, self.model.model_version + 1)
            except (ValueError, ModelError) as e:
                self.limiter.warn('retrain', f'retraining failed, the current model stays: {e}')
                continue
            self.model = new
            self.get_logger().info(
                f'retrained on {len(skills)} corrections: model version {new.model_version}'
            )
            if self.retrained_model_path:
                new.save(self.retrained_model_path)

    def _on_model_info(self, request, response):
        m = self.model
        response.skills = list(m.skills)
        response.feature_names = list(m.feature_names)
        response.model_version = int(m.model_version)
        response.training_windows = int(m.n_training_windows)
        response.trained_on = str(m.trained_on)
        return response

    def close(self) -> None:
        self._stopping.set()
        self._worker.join(timeout=10.0)
        print(
            f'[kroco_classifier] labelled {self.labelled} windows, took {self.corrections} '
            f'corrections, model version {self.model.model_version}',
            flush=True,
        )


def main(args=None) -> None:
    run_node('kroco-classifier', Classifier, args=args, startup_errors=(ModelError, ValueError))


if __name__ == '__main__':
    main()
