"""Fitting a retrained model's prefix model (early recognition, issue 22) off the
retraining thread, after the final model is in use and its receipts are sent.

A retraining on corrections whose windows bring prefix rows (store_prefixes.py) makes a
model whose prefixes are not fitted yet (SkillModel.retrained); the prefix model it had
before labels open windows meanwhile (Prefixes.standby). Fitting it is an SVM fit on
some 5,000 rows and more, seconds where the final model's fit takes tens of ms, so it
has a thread of its own at the retraining's lower priority: a retraining never waits for
it, and when retrainings come faster than prefix models can be fitted only the latest
model's is (the ones it replaced are no longer used).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from .threads import lower_thread_priority


class PrefixRefits:
    def __init__(
        self,
        warn: Callable[[str, str], None] = lambda kind, text: None,
        info: Callable[[str], None] = lambda text: None,
    ):
        self._warn, self._info = warn, info
        self._cv = threading.Condition()
        self._wanted: Any = None  # the latest model (a SkillModel) whose prefix model to fit
        self._busy = False
        self._stopping = False
        self.fits = 0  # prefix models fitted
        self.last_fit_s = 0.0  # how long the last took
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def want(self, model) -> None:
        """Fit this model's prefix model (SkillModel.prefix_model) soon; a model wanted
        earlier and not started yet is let go."""
        with self._cv:
            self._wanted = model
            self._cv.notify_all()

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until no prefix model is wanted or being fitted. True when so."""
        with self._cv:
            return self._cv.wait_for(lambda: self._wanted is None and not self._busy, timeout)

    def close(self, timeout: float = 10.0) -> None:
        """Stop after the fit running now, if any."""
        with self._cv:
            self._stopping = True
            self._wanted = None
            self._cv.notify_all()
        self._thread.join(timeout)

    def _loop(self) -> None:
        lower_thread_priority()  # labels first, as the retraining's
        while True:
            with self._cv:
                while self._wanted is None and not self._stopping:
                    self._cv.wait()
                if self._stopping:
                    return
                model, self._wanted, self._busy = self._wanted, None, True
            t0 = time.perf_counter()
            try:
                model.prefix_model()
                self.fits += 1
                self.last_fit_s = time.perf_counter() - t0
                self._info(
                    f'model version {model.model_version}: prefix model fitted on '
                    f'{len(model.prefixes_.skills)} prefixes in {self.last_fit_s:.1f} s'
                )
            except Exception as e:  # the model before goes on labelling open windows
                self._warn(
                    'retrain',
                    f'model version {model.model_version}: its prefix model could not be '
                    f'fitted, the one before labels open windows: {e}',
                )
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()
