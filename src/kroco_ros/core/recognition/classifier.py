"""The classifier without ROS: labels contact windows and learns from the teacher.

The `kroco-classifier` node and `kroco label` without messages (paper Sec. IV, Fig. 3:
the robot suggests a skill, the teacher accepts or corrects it, which retrains it):

- `label(window, window_id)`: the skill, confidence, probabilities and model version; the
  window and its features are kept (the last `cache_size`, `remembered`) to be judged.
- `submit(window_id, skill, stamp_ns, reply, teacher=, withdraw=)`: returns at once; a
  worker checks the correction (or withdrawal), stores it durably (corrections.py), then
  calls `reply(Receipt)`: STORED (model version 0: none has it yet) or REFUSED and why;
  when its retraining ends, IN_MODEL with that version, or RETRAIN_FAILED once.
- retraining on a second worker: a burst of corrections is coalesced into one retraining
  on the base training set plus the latest verdict per stored window; the new model
  replaces the old in one assignment (labels never wait), saved atomically beside the
  store. `model_version` grows by one per retraining, never back (store_versions.py,
  also for `rollback(version)`: an earlier version's training set as a new version).
"""

from __future__ import annotations

import collections
import functools
import queue
import threading
from collections.abc import Callable
from pathlib import Path

from ..samples import Samples
from ..skills import MAX_SKILL_NAME, SKILLS, UnknownSkillError, shown, skill_id
from .corrections import CorrectionStore
from .labels import Label, Remembered
from .model import SkillModel
from .model_file import ModelError
from .prefix import prefix_rows
from .prefix_refit import PrefixRefits
from .receipt import IN_MODEL, MAX_TEACHER, REFUSED, RETRAIN_FAILED, STORED, Receipt
from .store_prefixes import prefix_set
from .store_rows import damaged_text
from .threads import lower_thread_priority, one_blas_thread
from .window_checks import BadWindow, check_window

_VERSION_KEY = 'model_version'  # the versions' high-water mark (store_versions.py)


class SkillClassifier:
    def __init__(
        self,
        model: SkillModel,
        store: CorrectionStore | None = None,
        *,
        retrain: bool = True,
        cache_size: int = 200,
        retrained_model_path: str | Path | None = None,
        warn: Callable[[str, str], None] = lambda kind, text: None,
        info: Callable[[str], None] = lambda text: None,
    ):
        self.base = model
        self.store = store
        self.retrain_enabled = bool(retrain and store is not None)
        self.cache_size = int(cache_size)
        self.retrained_model_path = (
            Path(retrained_model_path)
            if retrained_model_path
            else (store.path.with_name('model.npz') if store is not None else None)
        )
        self._warn, self._info = warn, info
        one_blas_thread()
        self._windows: collections.OrderedDict[int, Remembered] = collections.OrderedDict()
        self._lock = threading.Lock()
        self._idle = threading.Condition(self._lock)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._pending = 0  # corrections submitted, not yet answered
        self._retrain_wanted = False
        self._retraining_version = 0  # the version a running retraining will produce
        self._trained_up_to = -1  # the last store row the labelling model contains
        self._rollback_wanted = False  # a rollback retrains the same rows on another set
        self._stopping = False
        self.labelled = 0
        self.stored = 0
        self.refused = 0
        self.retrainings = 0
        self.retrain_failures = 0
        self.last_retrain_error = ''
        # Stored in this run, in no model yet: row -> (receipt, reply, failure told).
        self._awaiting: dict[int, tuple[Receipt, Callable[[Receipt], None] | None, bool]] = {}
        if store is not None:
            # Windows labelled before a restart can still be corrected.
            for wid, w, z, skill, version in store.remembered_windows(self.cache_size):
                self._windows[wid] = Remembered(w, z, skill, version)
            if self.retrained_model_path is not None:
                # Left by a kill in the middle of a save (atomic_path could not clean up);
                # the store's lock makes this classifier the only writer here.
                for tmp in self.retrained_model_path.parent.glob(
                    self.retrained_model_path.name + '.*.tmp'
                ):
                    tmp.unlink(missing_ok=True)
        high = int(store.meta(_VERSION_KEY) or 0) if store is not None else 0
        model.model_version = max(model.model_version, high)
        self.model = model  # replaced in one assignment by each retraining
        self._threads = []
        # A retrained model's prefix model is fitted on a thread of its own (prefix_refit.py).
        self._prefix_fits = PrefixRefits(warn, info) if self.retrain_enabled else None
        if store is not None:
            self._threads.append(threading.Thread(target=self._correction_loop, daemon=True))
        if self.retrain_enabled and store is not None:  # (enabled only with a store)
            self._threads.append(threading.Thread(target=self._retrain_loop, daemon=True))
            self._retrain_wanted = len(store) > 0
        for t in self._threads:
            t.start()

    # -- labelling ----------------------------------------------------------------------
    def label(self, window: Samples, window_id: int) -> Label:
        """Label one window and remember it; BadWindow if it cannot be measured."""
        check_window(window)
        model = self.model  # one model for the whole label, whatever a retraining does
        try:
            verdict = model.label(window)
        except ValueError as e:
            if not window.all_finite():
                raise BadWindow('nan', 'NaN or infinite values') from None
            raise BadWindow('measure', str(e)) from None
        skill, z = verdict.skill, verdict.features
        seen = Remembered(window, z, skill, model.model_version)
        with self._lock:
            self._windows[int(window_id)] = seen
            self._windows.move_to_end(int(window_id))
            while len(self._windows) > self.cache_size:
                self._windows.popitem(last=False)
        if self.store is not None:
            self._queue.put((int(window_id), seen))  # kept on disk by the worker
        self.labelled += 1
        return Label(
            int(window_id),
            skill,
            verdict.confidence,
            tuple(model.classes_),
            verdict.probabilities,
            int(model.model_version),
            verdict.novelty,
            verdict.unfamiliar,
        )

    def remembered(self, window_id: int) -> Samples | None:
        """The samples of a labelled window still in memory (the last `cache_size`)."""
        with self._lock:
            return getattr(self._windows.get(int(window_id)), 'window', None)

    # -- corrections --------------------------------------------------------------------
    def submit(
        self,
        window_id: int,
        skill: str,
        stamp_ns: int,
        reply: Callable[[Receipt], None],
        *,
        teacher: str = '',
        withdraw: bool = False,
    ) -> None:
        """Queue a correction (never blocks); `reply(receipt)` is called from the worker,
        once when it is stored or refused and once more when the retraining meant to
        contain it succeeds (IN_MODEL) or fails (RETRAIN_FAILED)."""
        with self._lock:
            self._pending += 1
        self._queue.put((int(window_id), str(skill), int(stamp_ns), reply, str(teacher), withdraw))

    def correct(
        self,
        window_id: int,
        skill: str,
        stamp_ns: int = 0,
        *,
        teacher: str = '',
        withdraw: bool = False,
        reply: Callable[[Receipt], None] | None = None,
    ) -> Receipt:
        """Check and store one correction (or withdrawal) now, blocking: it waits for the
        disk. The later receipt (IN_MODEL, RETRAIN_FAILED) goes to `reply`."""
        who = shown(teacher)
        refuse = functools.partial(self._refuse, window_id, skill, stamp_ns, who, withdraw)
        if len(teacher) > MAX_TEACHER:
            return refuse(f'teacher name of {len(teacher)} characters (at most {MAX_TEACHER})')
        if self.store is None:
            return refuse('this classifier keeps no corrections')
        if withdraw:
            return self._withdraw(window_id, stamp_ns, teacher, refuse, reply)
        try:
            name = skill_id(skill) if len(skill) > MAX_SKILL_NAME or skill.strip() else ''
        except UnknownSkillError:
            return refuse(f'unknown skill {shown(skill)!r} (one of {", ".join(SKILLS)})')
        if not name:
            return refuse('empty skill')
        with self._lock:
            seen = self._windows.get(window_id)
        if seen is None:
            return refuse(
                f'unknown window {window_id} (the last {self.cache_size} labelled windows '
                'can be corrected)'
            )
        try:
            row = self.store.add(
                seen.window,
                seen.features,
                name,
                window_id=window_id,
                stamp_ns=stamp_ns,
                predicted=seen.skill,
                model_version=seen.model_version,
                teacher=teacher,
                prefixes=prefix_rows(seen.window),  # cut once, for early recognition's model
            )
        except Exception as e:  # OSError, sqlite3.Error: a full disk, a read-only store
            self._warn('store', f'correction of window {window_id} could not be stored: {e}')
            return refuse(f'could not be stored: {e}')
        confirmed = name == seen.skill
        verdict = 'accepted' if confirmed else f'corrected from {seen.skill}'
        self._info(f'window {window_id}: {name} {verdict}' + (f' by {who}' if teacher else ''))
        return self._stored(
            Receipt(window_id, stamp_ns, name, True, confirmed, '', 0, STORED, who), row, reply
        )

    def _withdraw(self, window_id, stamp_ns, teacher, refuse, reply) -> Receipt:
        assert self.store is not None  # (checked by correct)
        try:
            row = self.store.withdraw(window_id, stamp_ns=stamp_ns, teacher=teacher)
        except Exception as e:
            self._warn('store', f'withdrawal for window {window_id} could not be stored: {e}')
            return refuse(f'could not be stored: {e}')
        if row is None:
            return refuse(f'window {window_id} has no stored verdict to withdraw')
        self._info(f'window {window_id}: verdict withdrawn')
        receipt = Receipt(window_id, stamp_ns, '', True, False, '', 0, STORED, shown(teacher), True)
        return self._stored(receipt, row, reply)

    def _stored(self, receipt: Receipt, row: int, reply) -> Receipt:
        """Count a stored correction, want a retraining, and await the model that has it."""
        with self._lock:
            self.stored += 1
            if self.retrain_enabled:
                self._awaiting[row] = (receipt, reply, False)
                self._retrain_wanted = True
                self._idle.notify_all()
        if not self.retrain_enabled:
            return receipt.later(STORED, 0, 'retraining is off: no model will contain it')
        return receipt

    def _refuse(
        self, window_id: int, skill: str, stamp_ns: int, teacher: str, withdraw: bool, reason: str
    ) -> Receipt:
        self.refused += 1
        if not reason.startswith('could not be stored'):
            self._warn('refused', f'correction for window {window_id} refused: {reason}')
        # The skill as named, unless a sender's string is far too long to be one: a refusal
        # never carries a payload back.
        return Receipt(
            window_id, stamp_ns, shown(skill), False, False, reason, 0, REFUSED, teacher, withdraw
        )

    def _correction_loop(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            if len(item) == 2:
                self._keep_window(*item)
                continue
            if len(item) == 3:  # a later receipt: after its correction's first, always
                _, receipt, reply = item
            else:
                window_id, skill, stamp_ns, reply, teacher, withdraw = item
                receipt = self.correct(
                    window_id, skill, stamp_ns, teacher=teacher, withdraw=withdraw, reply=reply
                )
            try:
                reply(receipt)
            except Exception as e:  # (a node shut down under it): the worker goes on
                self._warn('reply', f'receipt for window {receipt.window_id} not sent: {e}')
            finally:
                with self._lock:
                    self._pending -= 1
                    self._idle.notify_all()

    def _keep_window(self, window_id: int, seen: Remembered) -> None:
        assert self.store is not None  # queued only when there is a store
        try:
            self.store.remember_window(
                window_id,
                seen.window,
                seen.features,
                seen.skill,
                seen.model_version,
                keep=self.cache_size,
            )
        except Exception as e:  # a full disk: the window stays correctable until a restart
            self._warn('keep', f'window {window_id} not kept for after a restart: {e}')

    # -- retraining ---------------------------------------------------------------------
    def _retrain_loop(self) -> None:
        assert self.store is not None  # started only with a store
        lower_thread_priority()  # labels first: a retraining only takes what they leave
        while True:
            with self._lock:
                while not (self._retrain_wanted or self._stopping):
                    self._idle.wait()
                if self._stopping:
                    return
                self._retrain_wanted = False
                up_to = self.store.last_id()  # everything stored so far, coalesced
                if up_to == self._trained_up_to and not self._rollback_wanted:
                    self._idle.notify_all()  # a row stored as the last retraining began:
                    continue  # that model has it already
                self._rollback_wanted = False
                version = self.model.model_version + 1
                self._retraining_version = version
            try:
                self._retrain(up_to, version)
            finally:
                with self._lock:
                    self._retraining_version = 0
                    self._idle.notify_all()

    def _retrain(self, up_to: int, version: int) -> None:
        assert self.store is not None  # called by the retraining thread only
        try:
            Z, skills = self.store.training_set(up_to)
            self._report_damaged()
            P = prefix_set(self.store, up_to) if self.base.prefixes_ is not None else None
            now = self.model.prefix_labeller()  # None at start: the file's, once fitted
            new = self.base.retrained(
                Z, skills, P, standby=self.base.prefixes_ if now is None else now
            )
        except (ValueError, ModelError) as e:
            self._warn('retrain', f'retraining failed, the current model stays: {e}')
            self._failed(up_to, str(e))
            return
        new.model_version = version
        try:
            self.store.record_version(version, up_to)  # before anyone sees the version
        except Exception as e:
            self._warn('version', f'model version {version} could not be recorded: {e}')
        self.model = new
        self._trained_up_to = up_to
        self.retrainings += 1
        self._info(f'retrained on {len(skills)} corrections: model version {version}')
        self._in_model(up_to, version)
        p = new.prefixes_  # the file's own are fitted once, at start (the node's thread)
        if self._prefix_fits is not None and p is not None and p is not self.base.prefixes_:
            self._prefix_fits.want(new)  # after the receipts: the final model comes first
        if self.retrained_model_path is not None:
            try:
                new.save(self.retrained_model_path)
            except OSError as e:
                self._warn('save', f'retrained model not saved to {self.retrained_model_path}: {e}')

    def _in_model(self, up_to: int, version: int) -> None:
        """Tell each correction the new model contains that it does."""
        with self._lock:
            done = {k: v for k, v in self._awaiting.items() if k <= up_to}
            for k in done:
                del self._awaiting[k]
        for receipt, reply, _ in done.values():
            self._later(reply, receipt.later(IN_MODEL, version))

    def _later(self, reply, receipt: Receipt) -> None:
        """A later receipt, through the worker's queue: after its first, and waited for."""
        if reply is None:
            return
        with self._lock:
            self._pending += 1
        self._queue.put(('later', receipt, reply))

    def _failed(self, up_to: int, error: str) -> None:
        """Count a failed retraining and tell the corrections it was to contain, once each
        (they stay stored, and the next retraining tries again)."""
        with self._lock:
            self.retrain_failures += 1
            self.last_retrain_error = error
            tell = [(k, v) for k, v in self._awaiting.items() if k <= up_to and not v[2]]
            for k, (receipt, reply, _) in tell:
                self._awaiting[k] = (receipt, reply, True)
        for _, (receipt, reply, _) in tell:
            self._later(reply, receipt.later(RETRAIN_FAILED, 0, f'retraining failed: {error}'))

    def rollback(self, version: int, timeout: float = 60.0) -> tuple[bool, str, int]:
        """Return to the training set of an earlier version (0: the model file without any
        correction): (ok, why not, the version now labelling). The corrections stored after
        it are left out from then on, kept in the store; the model made again gets a new
        version number. Waits for that retraining (up to `timeout`)."""
        why = self._cannot_roll_back(version, timeout)
        if not why:
            before = self.model.model_version
            with self._lock:
                self._retrain_wanted = self._rollback_wanted = True
                self._idle.notify_all()
            if not self.wait_idle(timeout, False) or self.model.model_version == before:
                why = f'the retraining did not finish: {self.last_retrain_error or "timeout"}'
        v = self.model.model_version
        if not why:
            self._info(f'rolled back to the training set of version {version}: version {v}')
        return not why, why, v

    def _cannot_roll_back(self, version: int, timeout: float) -> str:
        """Why a rollback to `version` cannot be made ('' once it is stored)."""
        if self.store is None or not self.retrain_enabled:
            return 'this classifier does not retrain on corrections'
        known = self.store.versions()
        if version != 0 and version not in known:
            return f'no model version {version} to return to (0 or one of {shown(str(known))})'
        if not self.wait_idle(timeout, False):
            return 'corrections are still being stored or learnt; try again'
        try:
            self.store.roll_back_to(version)
        except Exception as e:  # a disk that refuses
            return f'the rollback could not be stored: {e}'
        return ''

    def _report_damaged(self) -> None:
        assert self.store is not None
        new = self.store.new_damaged()
        if new:
            self._warn('damaged', damaged_text(new, 'left out of training'))

    # -- control ------------------------------------------------------------------------
    def wait_idle(self, timeout: float | None = None, prefixes: bool = True) -> bool:
        """Wait until every submitted correction is answered (its later receipt too) and
        no retraining is wanted or running, nor (with `prefixes`) the fit of a retrained
        model's prefix model (prefix_refit.py; a rollback does not wait for it). True
        when idle."""
        with self._lock:
            if not self._idle.wait_for(self._is_idle, timeout):
                return False
        return not prefixes or self._prefix_fits is None or self._prefix_fits.wait(timeout)

    def _is_idle(self) -> bool:
        return self._pending == 0 and not self._retrain_wanted and not self._retraining_version

    def close(self, timeout: float = 10.0) -> None:
        """Let a running retraining finish (its receipts are still sent), answer the
        corrections already submitted, stop."""
        with self._lock:
            self._stopping = True
            self._idle.notify_all()
        for t in self._threads[1:]:  # the retraining worker first: it queues receipts
            t.join(timeout)
        if self._prefix_fits is not None:
            self._prefix_fits.close(timeout)
        if self.store is not None:
            self._queue.put(None)
        for t in self._threads[:1]:
            t.join(timeout)
