"""The teacher's corrections, kept as a KROCO-layout dataset so they are training data.

Every correction is written to disk before anything else happens with it, atomically
(core.dataset.write_dataset), so a crash never loses one or leaves a half-written file.
Windows are stored at KROCO's 50 Hz (core.samples.resample) like any dataset entry.
"""

from __future__ import annotations

import threading
from pathlib import Path

from .dataset import DatasetError, Interaction, read_dataset, write_dataset
from .samples import KROCO_RATE_HZ, Samples, resample
from .skills import skill_id


class CorrectionStore:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._lock = threading.Lock()
        self._items: list[Interaction] = []
        self.warning = ''
        if self.path.exists():
            try:
                self._items = read_dataset(self.path).interactions
            except DatasetError as e:
                # Never overwrite what we cannot read: keep it aside, start a new file.
                aside = self.path.with_suffix(self.path.suffix + '.unreadable')
                self.path.rename(aside)
                self.warning = f'{e}; moved aside to {aside}'

    def __len__(self) -> int:
        return len(self._items)

    def add(self, window: Samples, skill: str, **attrs) -> None:
        rows = resample(window, KROCO_RATE_HZ)
        item = Interaction(
            key=str(len(self._items)),
            skill=skill_id(skill),
            samples=rows,
            tool='',
            environment='',
            attrs={'source': 'correction', **{k: v for k, v in attrs.items() if v is not None}},
        )
        with self._lock:
            items = self._items + [item]
            write_dataset(self.path, items, attrs={'kind': 'kroco_ros corrections'})
            self._items = items

    def windows(self) -> tuple[list[Samples], list[str]]:
        with self._lock:
            return [it.samples for it in self._items], [it.skill for it in self._items]
