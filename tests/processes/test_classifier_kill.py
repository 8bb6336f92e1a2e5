"""Restart loses nothing: a classifier SIGKILLed at random moments (while it stores,
retrains or saves its model) comes back with every correction it sent a receipt for, a
model that loads and a model version that never went back."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from kroco_ros.core.recognition.classifier import SkillClassifier
from kroco_ros.core.recognition.corrections import CorrectionStore
from kroco_ros.core.recognition.model import SkillModel
from support.killutil import kill_setup  # the tests' folder is on sys.path, as for conftest

HERE = Path(__file__).resolve().parent


def test_sigkill_at_random_points_loses_no_receipted_correction(tmp_path):
    setup = kill_setup(tmp_path, pairs=10)
    model_path, store_dir, kill_rng = setup.model_path, setup.store_dir, setup.kill_rng
    receipted: set[int] = set()
    highest_version = 0
    rounds = 8
    for rnd in range(1, rounds + 1):
        child = subprocess.Popen(
            [
                sys.executable,
                str(HERE.parent / 'support' / 'kill_child.py'),
                str(model_path),
                str(store_dir),
                str(rnd),
            ],
            stdout=subprocess.PIPE,
            text=True,
        )
        # The kill point: after a random number of receipts, or right after a retraining
        # is announced (its model save is then under way), plus a random extra delay.
        trigger = 'retrained' if rnd % 2 else 'receipt'
        n_before = int(kill_rng.integers(1, 25))
        seen = 0
        for line in child.stdout:
            ev = json.loads(line)
            if 'stamp' in ev:
                if ev['stored']:
                    receipted.add(ev['stamp'])
                seen += trigger == 'receipt'
            if 'info' in ev and 'retrained' in ev['info']:
                highest_version = max(highest_version, ev['version'])
                seen += trigger == 'retrained'
            if seen >= n_before if trigger == 'receipt' else seen >= 1:
                break
        time.sleep(float(kill_rng.uniform(0, 0.05)))  # a random moment, not a wait
        child.send_signal(signal.SIGKILL)
        rest, _ = child.communicate()
        for line in rest.splitlines():  # receipts printed before the kill landed
            ev = json.loads(line)
            if ev.get('stored'):
                receipted.add(ev['stamp'])
            if 'info' in ev and 'retrained' in ev['info']:
                highest_version = max(highest_version, ev['version'])
        assert child.returncode == -signal.SIGKILL

        # Back: every receipted correction is there, the saved model loads, the version
        # does not go back, and no temporary file is left behind.
        store = CorrectionStore(store_dir / 'corrections.sqlite')
        assert not store.warning
        stamps = {c.stamp_ns for c in store.corrections(with_windows=False)}
        assert receipted <= stamps, f'round {rnd}: lost {sorted(receipted - stamps)}'
        if (store_dir / 'model.npz').exists():
            SkillModel.load(store_dir / 'model.npz')
        c = SkillClassifier(SkillModel.load(model_path), store, retrain=False)
        assert c.model.model_version >= highest_version
        assert not list(store_dir.glob('*.tmp'))
        c.close()
        store.close()
    assert len(receipted) >= rounds
