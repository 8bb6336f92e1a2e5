"""`kroco corrections export|info` and `kroco train --corrections`, on a store a classifier
filled: the corrections become a KROCO-layout dataset and training data."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

from kroco_ros.core.recognition.classifier import SkillClassifier
from kroco_ros.core.recognition.corrections import CorrectionStore
from kroco_ros.core.recognition.dataset import read_dataset
from kroco_ros.core.recognition.model import SkillModel
from support.processes import KROCO
from support.windows import press_slide_model, receipts, synthetic_window

SHIPPED = Path(__file__).resolve().parents[2] / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'


def _kroco(*args):
    return subprocess.run([KROCO, *args], capture_output=True, text=True, timeout=600)


def test_export_info_and_train_with_the_corrections(tmp_path):
    rng = np.random.default_rng(0)
    model = press_slide_model(rng, 5)
    store_path = tmp_path / 'corrections.sqlite'
    store = CorrectionStore(store_path)
    c = SkillClassifier(model, store, retrain=False)
    for i in range(3):
        c.label(synthetic_window('contour', rng, rate=1000.0), i)
    assert all(r.stored for r in receipts(c, [(i, 'contour', i) for i in range(3)]))
    c.close()
    # Readers work beside a classifier that holds the store.
    r = _kroco('corrections', 'info', '--store', str(store_path))
    assert r.returncode == 0 and '3 corrections' in r.stdout and 'contour: 3' in r.stdout
    r = _kroco('corrections', 'export', '--store', str(store_path), '-o', str(tmp_path / 'c.h5'))
    assert r.returncode == 0, r.stderr
    store.close()
    ds = read_dataset(tmp_path / 'c.h5')
    assert [it.skill for it in ds.interactions] == ['contour'] * 3
    assert ds.interactions[0].samples.to_kroco().shape[1] == 15
    r = _kroco(
        'train',
        str(SHIPPED),
        '--corrections',
        str(store_path),
        '--C',
        '100',
        '-o',
        str(tmp_path / 'm.npz'),
        '--quiet',
    )
    assert r.returncode == 0, r.stderr
    m = SkillModel.load(tmp_path / 'm.npz')
    assert m.trained_on.endswith('+ 3 corrections')
    assert m.training_skills_.count('contour') >= 3
    r = _kroco('corrections', 'info', '--store', str(tmp_path / 'none.sqlite'))
    assert r.returncode == 2 and 'no such corrections store' in r.stderr
