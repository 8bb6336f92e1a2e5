"""What the kill tests share (tests/processes/test_classifier_kill.py against the core classifier,
tests/processes/test_classifier_node_kill.py against the node): a saved base model, an empty store
folder, and the random kill points, reproducible with KROCO_KILL_SEED."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from support.windows import press_slide_model


@dataclass
class KillSetup:
    rng: np.random.Generator  # for the windows, drawn on after the base model's
    model_path: Path  # the base model the killed classifier starts from
    store_dir: Path  # empty: the correction store and the retrained model go here
    kill_rng: np.random.Generator  # when and where to kill


def kill_setup(tmp_path: Path, pairs: int) -> KillSetup:
    """A base model of `pairs` presses and slides saved under `tmp_path`, and the rest."""
    rng = np.random.default_rng(0)
    model_path = tmp_path / 'base.npz'
    press_slide_model(rng, pairs).save(model_path)
    store_dir = tmp_path / 'store'
    store_dir.mkdir()
    kill_rng = np.random.default_rng(int(os.environ.get('KROCO_KILL_SEED', '1')))
    return KillSetup(rng, model_path, store_dir, kill_rng)
