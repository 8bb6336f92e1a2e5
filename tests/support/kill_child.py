"""A classifier process for tests/processes/test_classifier_kill.py: labels windows, sends itself
corrections as fast as they are answered, prints every receipt and retraining as a JSON
line (flushed) until it is killed.

    python kill_child.py MODEL STORE_DIR ROUND
"""

import json
import sys
import threading
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/, for support

from kroco_ros.core.recognition.classifier import SkillClassifier
from kroco_ros.core.recognition.corrections import CorrectionStore
from kroco_ros.core.recognition.model import SkillModel
from kroco_ros.core.recognition.receipt import REFUSED, STORED
from support.windows import synthetic_window


def main() -> None:
    model_path, store_dir, rnd = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
    out_lock = threading.Lock()

    def emit(**kw):
        with out_lock:
            print(json.dumps(kw), flush=True)

    store = CorrectionStore(store_dir / 'corrections.sqlite')
    c = SkillClassifier(
        SkillModel.load(model_path),
        store,
        cache_size=100,
        info=lambda t: emit(info=t, version=c.model.model_version if 'retrained' in t else 0),
    )
    rng = np.random.default_rng(rnd)
    kinds = ('press', 'press_and_slide', 'contour')
    for i in range(30):
        c.label(synthetic_window(kinds[i % 3], rng), rnd * 1000 + i)
        emit(labelled=rnd * 1000 + i)
    answered = threading.Semaphore(0)

    def reply(r):
        emit(window_id=r.window_id, stamp=r.stamp_ns, stored=r.stored, version=r.model_version)
        if r.status in (REFUSED, STORED):  # the first answer (a second says in which model)
            answered.release()

    k = 0
    while True:  # until killed
        # Corrections of this round's windows and of the previous round's (from before
        # the restart), skills at random: corrections, acceptances and contradictions.
        wid = (rnd - (k % 2)) * 1000 + int(rng.integers(30))
        c.submit(wid, kinds[int(rng.integers(3))], rnd * 1_000_000 + k, reply)
        k += 1
        answered.acquire()


if __name__ == '__main__':
    main()
