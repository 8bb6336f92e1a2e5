"""Datasets in the KROCO HDF5 layout (docs/contract.md "Data files").

`/data/<i>`: one N x 15 float array per labelled interaction at 50 Hz (columns as
`samples.KROCO_COLUMNS`), with attributes `label` (class id), `label_string` (KROCO's
name, e.g. "press and slide", "hand-over"), `tool`, `environment`, `hash`; `/labels`:
the class id of every entry in order. The published KROCO file and this project's own
simulated datasets are read by the same `read_dataset`.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..samples import GRASP_UNKNOWN, KROCO_RATE_HZ, Samples
from ..skills import KROCO_LABEL_STRINGS, SKILLS, UnknownSkillError, skill_id
from ..validation import Field, FieldError, check_record, integer, number, shown, text


class DatasetError(Exception):
    """A dataset that cannot be read as KROCO layout; the message says what and where."""


def _label_string(v):
    v = text(max_len=200)(v)
    if v.strip():
        try:
            skill_id(v)
        except UnknownSkillError:
            raise FieldError(
                f'{shown(v)} is not a KROCO label string '
                f'({", ".join(map(repr, KROCO_LABEL_STRINGS.values()))})'
            ) from None
    return v


#: The `family` of an entry with no teaching-style family other than the defaults, and
#: of every entry of a dataset made before families existed (docs/simulation.md).
PLAIN_FAMILY = 'plain'

#: Attributes of one /data/<i> entry, checked before the entry is read (core/validation.py's
#: checkers). `speed` is the teacher's pace factor (1 = nominal); `family` the entry's
#: teaching-style families other than the defaults, joined by '+' (e.g. 'wall+search'),
#: or 'plain'.
DATASET_ENTRY_FIELDS: tuple[Field, ...] = (
    Field('label', integer(0, len(SKILLS) - 1)),
    Field('label_string', _label_string),
    Field('tool', text(max_len=1000)),
    Field('environment', text(max_len=1000)),
    Field('hash', text(max_len=200)),
    Field('speed', number(above=0.0, hi=100.0)),
    Field('family', text(max_len=1000)),
)


@dataclass
class Interaction:
    """One labelled interaction (a demonstration) of a dataset."""

    key: str  # its name under /data
    skill: str  # skill id
    samples: Samples
    tool: str = ''
    environment: str = ''
    attrs: dict = field(default_factory=dict)  # any further attributes, kept as read

    @property
    def family(self) -> str:
        """Its teaching-style families other than the defaults ('a+b'), or 'plain' (also
        when the entry has no `family` attribute: datasets made before families)."""
        return str(self.attrs.get('family', '')).strip() or PLAIN_FAMILY

    @property
    def family_values(self) -> tuple[str, ...]:
        """The non-default family values of `family`, none for 'plain'."""
        return family_values(self.family)


def family_values(family: str) -> tuple[str, ...]:
    """The non-default values a `family` attribute names ('wall+search' -> both)."""
    return tuple(v for v in family.split('+') if v and v != PLAIN_FAMILY)


@dataclass
class Dataset:
    interactions: list[Interaction]
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (key, why) not read
    path: str = ''

    def __len__(self) -> int:
        return len(self.interactions)


def _sort_key(name: str):
    return (0, int(name)) if name.isdigit() else (1, name)


def read_dataset(
    path: str | os.PathLike, rate_hz: float = KROCO_RATE_HZ, strict: bool = False
) -> Dataset:
    """Read a KROCO-layout file. Entries that cannot be used are listed in `skipped`
    (never silently lost); with `strict`, the first one raises DatasetError instead."""
    import h5py

    path = Path(path)
    if not path.exists():
        raise DatasetError(f'{path}: no such file')
    if path.is_dir():
        raise DatasetError(f'{path}: is a directory, not a KROCO-layout HDF5 file')
    if not h5py.is_hdf5(path):
        raise DatasetError(f'{path}: not an HDF5 file, so not a KROCO-layout dataset')
    try:
        f = h5py.File(path, 'r')
    except OSError as e:
        # HDF5's own text is a stack of library internals: name only its first line.
        raise DatasetError(f'{path}: unreadable HDF5 file ({_first_line(e)})') from None
    out = Dataset([], [], str(path))
    with f:
        try:
            if 'data' not in f or not isinstance(f['data'], h5py.Group):
                raise DatasetError(f'{path}: no /data group, so not in the KROCO layout')
            keys = sorted(f['data'].keys(), key=_sort_key)
        except (OSError, RuntimeError, KeyError, ValueError) as e:
            raise DatasetError(f'{path}: corrupt HDF5 file ({_first_line(e)})') from None
        for key in keys:
            try:
                out.interactions.append(_read_interaction(key, f['data'], rate_hz))
            except (DatasetError, UnknownSkillError, FieldError) as e:
                if strict:
                    raise DatasetError(f'{path}: /data/{key}: {e}') from None
                out.skipped.append((key, str(e)))
    return out


def _first_line(e: Exception) -> str:
    lines = str(e).strip().splitlines()
    return f'{type(e).__name__}: {lines[0][:200]}' if lines else type(e).__name__


def _read_interaction(key: str, group, rate_hz: float) -> Interaction:
    import h5py

    try:
        node = group[key]
        if not isinstance(node, h5py.Dataset):
            raise DatasetError('is a group, not an N x 15 array')
        if node.dtype.kind not in 'fiu':
            raise DatasetError(f'holds values of type {node.dtype}, expected numbers')
        if node.ndim != 2 or node.shape[1] != 15:
            raise DatasetError(f'has shape {node.shape}, expected N x 15')
        rows = np.asarray(node[()], dtype=np.float64)
        attrs = {k: _attr(v) for k, v in node.attrs.items()}
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as e:
        raise DatasetError(f'unreadable ({_first_line(e)})') from None
    attrs = check_record(attrs, DATASET_ENTRY_FIELDS)
    if 'label_string' in attrs and str(attrs['label_string']).strip():
        skill = skill_id(str(attrs['label_string']))
    elif 'label' in attrs:
        skill = skill_id(attrs['label'])
    else:
        raise DatasetError('has neither a label nor a label_string attribute')
    if 'label' in attrs and attrs['label'] != SKILLS.index(skill):
        raise DatasetError(
            f'label {attrs["label"]} disagrees with label_string {attrs.get("label_string")!r}'
        )
    finite = np.isfinite(rows)
    finite[:, 13] |= rows[:, 14] == GRASP_UNKNOWN  # no gripper source: width NaN (contract)
    if not finite.all():
        bad = int((~finite).any(axis=1).sum())
        raise DatasetError(f'has {bad} rows with NaN or infinite values')
    return Interaction(
        key,
        skill,
        Samples.from_kroco(rows, rate_hz),
        str(attrs.get('tool', '')),
        str(attrs.get('environment', '')),
        attrs,
    )


def _attr(v):
    if isinstance(v, bytes):
        return v.decode('utf-8', 'replace')
    if isinstance(v, np.generic):
        return v.item()
    return v


def interaction_hash(rows: np.ndarray) -> str:
    return hashlib.sha1(np.ascontiguousarray(rows, dtype=np.float64).tobytes()).hexdigest()


def write_dataset(
    path: str | os.PathLike,
    interactions: list[Interaction],
    attrs: dict | None = None,
    dtype=np.float64,
) -> None:
    """Write interactions in the KROCO layout, atomically: the file at `path` is either
    the old one or the complete new one, never half-written.

    `dtype=np.float32` halves the file (the reader converts back to float64); the hash
    is then of the values as stored.
    """
    import h5py

    with atomic_path(path) as tmp, h5py.File(tmp, 'w') as f:
        for k, v in (attrs or {}).items():
            f.attrs[k] = v
        g = f.create_group('data')
        labels = []
        for i, it in enumerate(interactions):
            rows = it.samples.to_kroco().astype(dtype).astype(np.float64)
            d = g.create_dataset(
                str(i),
                data=rows.astype(dtype),
                compression='gzip',
                compression_opts=4,
                shuffle=True,
            )
            label = SKILLS.index(it.skill)
            labels.append(label)
            for k, v in it.attrs.items():
                if k not in ('label', 'label_string', 'tool', 'environment', 'hash'):
                    d.attrs[k] = v
            d.attrs['label'] = label
            d.attrs['label_string'] = KROCO_LABEL_STRINGS[it.skill]
            d.attrs['tool'] = it.tool
            d.attrs['environment'] = it.environment
            d.attrs['hash'] = interaction_hash(rows)
        f.create_dataset('labels', data=np.asarray(labels, dtype=np.int64))
