"""The skill model's file: an .npz archive without pickles, and the checks of what it holds.

Three arrays: `features`, the training windows' features (n, 33: Table I's 30 and three more); `skills`, the
skill of each window; `metadata`, a JSON record: format and format version, the kroco_ros,
features and scikit-learn versions, the resampling rate and feature names, the skills,
what the model was trained on, its model version, its hyper-parameters and novelty
measure, and whatever else the model carries (the C search, the number of corrections).
Format 3 adds optional arrays: `groups`, the group of each training window (its
environment, or `correction`), which held-out-group calibration holds out whole;
`prefix_features` and `prefix_skills`, the prefixes early recognition is trained on
(core/recognition/prefix.py), with the metadata record `typical_duration_s`; and the
metadata field `ask_below`, the confidence under which a label is a question to the
teacher (chosen on held-out groups by `kroco train`; 0 when never chosen).
Loading re-fits the model on those arrays (SkillModel.load), so a file does not depend on
scikit-learn's pickle format, and retraining on the teacher's corrections is just
re-fitting on more rows.

`read` checks a file before anything uses it: every metadata field by its row of
METADATA_FIELDS (core/validation.py's checkers), the arrays' types, shapes and values, so
a missing, damaged, hand-edited or incompatible file ends in one `ModelError` line that
names the file and what is wrong. SkillModel.load adds, in the same form, what only the
fit can tell: skills this kroco_ros does not know, metadata skills that are not those of
the training windows.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..skills import SKILLS, UnknownSkillError, skill_id
from ..validation import (
    Checker,
    Field,
    FieldError,
    boolean,
    check_record,
    either,
    integer,
    kind_of,
    list_of,
    number,
    record,
    shown,
    text,
)
from .features import FEATURE_NAMES, FEATURES_VERSION, N_FEATURES, RESAMPLE_HZ

FORMAT = 'kroco_ros skill model'
FORMAT_VERSION = 3
#: Older format versions this kroco_ros still reads. A file holds the training features and
#: skills, and loading re-fits the model on them, so a version 1 file (probabilities from
#: libsvm's internal Platt scaling) loads and gets this version's calibration and novelty.
READS_FORMAT_VERSIONS = (1, 2, 3)
#: The metadata fields SkillModel.metadata writes from the model itself; any other field
#: of a file is the model's extra metadata, kept through a load and the next save.
RESERVED_FIELDS = frozenset(
    {
        'format',
        'format_version',
        'kroco_ros_version',
        'features_version',
        'resample_hz',
        'feature_names',
        'skills',
        'trained_on',
        'n_training_windows',
        'model_version',
        'hyperparameters',
        'sklearn_version',
        'novelty',
        'typical_duration_s',
    }
)


class ModelError(Exception):
    """A model file that cannot be used: missing, corrupt or incompatible (one clear line)."""


# -- the metadata record's table -------------------------------------------------------


def _skill_name(v):
    if not isinstance(v, str):
        raise FieldError(f'expected a skill name, got {kind_of(v)} {shown(v)}')
    try:
        return skill_id(v)
    except UnknownSkillError as e:
        raise FieldError(str(e)) from None


def _same_features(v):
    names = list_of(text(max_len=200))(v)
    if names != list(FEATURE_NAMES):
        if sorted(names) == sorted(FEATURE_NAMES):
            i = next(i for i, (a, b) in enumerate(zip(names, FEATURE_NAMES)) if a != b)
            why = (
                f'the same {len(names)} features in another order (item {i} is {names[i]!r}, '
                f'this kroco_ros has {FEATURE_NAMES[i]!r} there)'
            )
        else:
            extra = sorted(set(names) - set(FEATURE_NAMES))
            lacking = sorted(set(FEATURE_NAMES) - set(names))
            why = (
                f'{len(names)} features that differ from the {len(FEATURE_NAMES)} Table I '
                f'features this kroco_ros computes (unknown: {shown(extra)}, '
                f'lacking: {shown(lacking)})'
            )
        raise FieldError(f'{why}; retrain it with `kroco train`')
    return names


def _same(value, what: str, base: Checker) -> Checker:
    def check(v):
        v = base(v)
        if v != value:
            raise FieldError(
                f'{shown(v)}, but this kroco_ros {what} {value!r}; retrain it with `kroco train`'
            )
        return v

    return check


def _format_is(name: str) -> Checker:
    def check(v):
        if v != name:
            raise FieldError(f'{shown(v)}, so not a kroco_ros model file (expected {name!r})')
        return v

    return check


def _one_of(values: Sequence[int], what: str) -> Checker:
    def check(v):
        v = integer()(v)
        if v not in values:
            raise FieldError(
                f'{v}, but this kroco_ros {what} {", ".join(map(str, values))}; '
                'retrain it with `kroco train`'
            )
        return v

    return check


#: Hyper-parameters of the SVM pipeline (svm.make_pipeline), as the metadata records them.
HYPERPARAMETER_FIELDS: tuple[Field, ...] = (
    Field('C', number(above=0.0, hi=1e12)),
    Field(
        'gamma',
        either("'scale', 'auto' or a number > 0", text(('scale', 'auto')), number(above=0.0)),
    ),
    Field('kernel', text(('rbf',))),
    Field('scaler', text(max_len=200)),
    # true in format 1 (libsvm's Platt scaling), a description of the calibration in 2
    Field('probability', either('true or a description', boolean, text(max_len=1000))),
    Field('random_state', integer(0)),
)


#: The table of a model file's metadata record (SkillModel.metadata writes it).
METADATA_FIELDS: tuple[Field, ...] = (
    Field('format', _format_is(FORMAT), required=True),
    Field('format_version', _one_of(READS_FORMAT_VERSIONS, 'reads format versions')),
    Field('kroco_ros_version', text(max_len=200)),
    Field('features_version', _same(FEATURES_VERSION, 'computes version', integer())),
    Field('resample_hz', _same(RESAMPLE_HZ, 'resamples at', number(above=0.0))),
    Field('feature_names', _same_features),
    Field('skills', list_of(_skill_name, max_len=len(SKILLS))),
    Field('trained_on', text()),
    Field('n_training_windows', integer(1)),
    Field('model_version', integer(0)),
    Field('hyperparameters', record(HYPERPARAMETER_FIELDS)),
    Field('sklearn_version', text(max_len=200)),
    Field('n_corrections', integer(0)),
    Field('c_search', record((Field('grid', list_of(number(above=0.0))),))),
    Field('novelty', record(())),  # what the novelty was fitted with; refitted on load
    Field('ask_below', number(0.0, 1.0)),
    Field('typical_duration_s', record(())),  # skill -> median window duration [s]
    Field('ask_calibration', record(())),  # how ask_below was chosen, with its figures
)


# -- writing and reading ---------------------------------------------------------------


def write(
    path: str | os.PathLike,
    metadata: dict,
    features: np.ndarray,
    skills: Sequence[str],
    groups: Sequence[str] | None = None,
    prefixes: tuple[np.ndarray, Sequence[str]] | None = None,
) -> Path:
    """Write a model file atomically: `path` holds the old file or the complete new one."""
    path = Path(path)
    buf = io.BytesIO()
    arrays: dict[str, np.ndarray] = {
        'metadata': np.array(json.dumps(metadata, indent=1)),
        'features': features,
        'skills': np.array(skills, dtype='U32'),
    }
    if groups is not None:
        arrays['groups'] = np.array(list(groups), dtype=str)
    if prefixes is not None:
        arrays['prefix_features'] = np.asarray(prefixes[0], dtype=np.float64)
        arrays['prefix_skills'] = np.array(list(prefixes[1]), dtype='U32')
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.getvalue())
    return path


def read(path: str | os.PathLike) -> tuple[dict, np.ndarray, list[str], dict]:
    """The checked metadata record, training features (n, 33), skills (n names) and the
    optional arrays (`groups`: n names; `prefixes`: (features (m, 30), m skills)) of a
    model file; ModelError (one line) if it is missing, corrupt or incompatible."""
    path = Path(path)
    if not path.exists():
        raise ModelError(f'{path}: no such model file')
    if path.is_dir():
        raise ModelError(f'{path}: is a directory, not a model file')
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {
                k: npz[k]
                for k in ('metadata', 'features', 'skills', *OPTIONAL_ARRAYS)
                if k in npz.files
            }
    except Exception as e:  # zipfile.BadZipFile, ValueError, OSError, EOFError, ...
        raise ModelError(
            f'{path}: not a kroco_ros model file or corrupt ({type(e).__name__}: {e})'
        ) from None
    missing = {'metadata', 'features', 'skills'} - set(arrays)
    if missing:
        raise ModelError(
            f'{path}: not a kroco_ros model file (missing {", ".join(sorted(missing))})'
        )
    try:
        meta = json.loads(str(arrays['metadata']))
    except (ValueError, TypeError, RecursionError) as e:  # RecursionError: [[[[...
        raise ModelError(f'{path}: corrupt metadata ({e})') from None
    meta = _check_metadata(path, meta)
    Z, labels = arrays['features'], arrays['skills']
    # The features are written as float64 (what fit and extract give): any other type was
    # cast on the way (an int8 copy labels badly with every number still in range).
    if Z.dtype != np.float64 or labels.dtype.kind not in 'US' or labels.ndim != 1:
        raise ModelError(
            f'{path}: corrupt: features of type {Z.dtype} and skills of type '
            f'{labels.dtype} {labels.shape} (written as float64 and a list of names)'
        )
    labels = [str(s) for s in labels.tolist()]
    if Z.ndim != 2 or Z.shape[1] != N_FEATURES or len(Z) != len(labels) or len(Z) == 0:
        raise ModelError(f'{path}: corrupt: features of shape {Z.shape} for {len(labels)} skills')
    if int(meta.get('n_training_windows', len(Z))) != len(Z):
        raise ModelError(
            f'{path}: corrupt: metadata says {meta["n_training_windows"]} '
            f'training windows, file holds {len(Z)}'
        )
    if not np.isfinite(Z).all():
        raise ModelError(f'{path}: corrupt: training features contain NaN or infinite values')
    return meta, Z, labels, _optional(path, arrays, len(Z))


#: The arrays a format 3 file may hold beside the three every file has.
OPTIONAL_ARRAYS = ('groups', 'prefix_features', 'prefix_skills')


def _names(path: Path, a: np.ndarray, what: str, n: int) -> list[str]:
    if a.dtype.kind not in 'US' or a.shape != (n,):
        raise ModelError(
            f'{path}: corrupt: {what} of type {a.dtype} {a.shape} for {n} rows '
            '(written as a list of names)'
        )
    return [str(g) for g in a.tolist()]


def _optional(path: Path, arrays: dict, n: int) -> dict:
    """The optional arrays, checked: groups (n names), prefixes (features, skills)."""
    out: dict = {}
    if 'groups' in arrays:
        out['groups'] = _names(path, arrays['groups'], 'groups', n)
    if ('prefix_features' in arrays) != ('prefix_skills' in arrays):
        raise ModelError(
            f'{path}: corrupt: prefix features without their skills, or skills without features'
        )
    if 'prefix_features' in arrays:
        P = arrays['prefix_features']
        if P.dtype != np.float64 or P.ndim != 2 or P.shape[1] != N_FEATURES or len(P) == 0:
            raise ModelError(f'{path}: corrupt: prefix features of type {P.dtype} {P.shape}')
        if not np.isfinite(P).all():
            raise ModelError(f'{path}: corrupt: prefix features contain NaN or infinite values')
        out['prefixes'] = (P, _names(path, arrays['prefix_skills'], 'prefix skills', len(P)))
    return out


def _check_metadata(path: Path, meta: object) -> dict:
    """The metadata record with every field checked by its row of METADATA_FIELDS."""
    if not isinstance(meta, dict):
        raise ModelError(f'{path}: corrupt metadata (not a JSON record)')
    try:
        return check_record(meta, METADATA_FIELDS)
    except FieldError as e:
        raise ModelError(f'{path}: metadata {e}') from None
