"""The two paths the held-back scoring takes (issue 8, "Done when"), through the project's
own commands and with the shipped default model: demonstrations simulated independently
of the shipped data (another seed) as a KROCO-layout HDF5 at 50 Hz, one demonstration per
entry, scored by `kroco evaluate --model`; and the same demonstrations as a rosbag2
recording of the contract's topics at 200 Hz, labelled by `kroco label`. (A bag recorded
from the live graph with the simulated driver at 200 Hz is bags/teaching_session:
tests/processes/test_label_sample.py labels and replays it.)"""

from __future__ import annotations

import json
import subprocess

import h5py
import numpy as np
import pytest

pytest.importorskip('pybullet')

from kroco_ros.bags.reader import BagReader
from kroco_ros.core.recognition.model import default_model_path
from kroco_ros.core.skills import SKILLS
from support.processes import KROCO

SEED = 90210  # neither the shipped dataset's (0) nor the sample session's (1)
PER_SKILL = 2

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group('heldback')]  # one simulation


def _run(args, timeout=900):
    out = subprocess.run([KROCO, *map(str, args)], capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


@pytest.fixture(scope='module')
def heldback(tmp_path_factory):
    d = tmp_path_factory.mktemp('heldback')
    common = ['--per-skill', PER_SKILL, '--seed', SEED, '--quiet']
    _run(['simulate', '-o', d / 'at50.h5', *common])  # sensed at 50 Hz
    # Sensed at 200 Hz: the file box-filtered to 50 Hz, the bag the whole 200 Hz stream.
    _run(['simulate', '-o', d / 'at200.h5', *common, '--rate', 200, '--bag', d / 'bag'])
    return d


@pytest.mark.parametrize('name', ['at50.h5', 'at200.h5'])
def test_a_50_hz_file_is_scored_by_kroco_evaluate(heldback, name):
    path = heldback / name
    with h5py.File(path) as f:
        assert len(f['data']) == PER_SKILL * len(SKILLS)
    r = json.loads(
        _run(['evaluate', path, '--model', default_model_path(), '--json', '--no-k-best'])
    )
    assert r['n_windows'] == PER_SKILL * len(SKILLS)

    # Measured with the default model of issue 8's data: 16 of 16 on both files.
    assert r['given_model']['accuracy_on_dataset'] >= 14 / 16


def test_a_200_hz_bag_is_labelled_by_kroco_label(heldback, tmp_path):
    bag = heldback / 'bag'
    log = np.array([t for _, t, _ in BagReader(bag).messages(['wrench'])], dtype=np.int64)
    rate = (len(log) - 1) / ((log[-1] - log[0]) * 1e-9)
    assert abs(rate - 200.0) < 2.0, rate
    _run(['label', bag, '--model', default_model_path(), '--json', tmp_path / 'l.json'])
    doc = json.loads((tmp_path / 'l.json').read_text())
    windows = [w for w in doc['windows'] if w['truth']]
    assert len(windows) == PER_SKILL * len(SKILLS)
    hits = sum(w['skill'] == w['truth'] for w in windows)
    assert hits >= 14, [(w['truth'], w['skill']) for w in windows]  # measured: 16 of 16
