"""Checks of the fields a user can hand us in a file: one table per file kind.

A model file's metadata record and a dataset entry's attributes are checked here, field by
field, against the expected type and range before anything uses them, so a hand-edited or
damaged file ends in one line that names the field and what is wrong with it
(`FieldError`), never in a traceback from deep inside numpy or scikit-learn. A new field is
one row of a table: `Field(name, checker)`, where a checker returns the value as it is to
be used or raises `FieldError` saying what is wrong.

Fields that a table does not name are kept as they are (a newer kroco_ros may have added
them); only the named ones are checked.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any, TypeVar

from .recognition.features import FEATURE_NAMES, FEATURES_VERSION, RESAMPLE_HZ
from .skills import KROCO_LABEL_STRINGS, SKILLS, UnknownSkillError, skill_id

_MISSING = object()


class FieldError(ValueError):
    """A field of a file record with the wrong type or out of range: `field` names it
    (dotted for nested records), `str()` says 'field NAME: what is wrong'."""

    def __init__(self, what: str, field: str = ''):
        self.what = what
        self.field = field
        super().__init__(f'field {field}: {what}' if field else what)

    def inside(self, name: str) -> FieldError:
        return FieldError(self.what, f'{name}.{self.field}' if self.field else name)


# A checker returns the value it accepted, of whatever type it checks for.
Checker = Callable[[object], Any]


@dataclass(frozen=True)
class Field:
    name: str
    check: Checker
    required: bool = False


def _show(v: object) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + '...'


def _kind(v: object) -> str:
    return {bool: 'a boolean', int: 'an integer', float: 'a number', str: 'a string'}.get(
        type(v), f'a {type(v).__name__}'
    )


def integer(lo: int | None = None, hi: int | None = None) -> Checker:
    def check(v):
        # bool is an int to Python, never to a user; a float that is whole is accepted
        # (JSON writers differ on 3 vs 3.0).
        if isinstance(v, float) and math.isfinite(v) and v.is_integer():
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int):
            raise FieldError(f'expected an integer, got {_kind(v)} {_show(v)}')
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise FieldError(f'{v} is out of range [{lo}, {"inf" if hi is None else hi}]')
        return v

    return check


def number(lo: float | None = None, hi: float | None = None, above: float | None = None) -> Checker:
    """A finite number in [lo, hi] (and > `above`)."""

    def check(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise FieldError(f'expected a number, got {_kind(v)} {_show(v)}')
        v = float(v)
        if not math.isfinite(v):
            raise FieldError(f'expected a finite number, got {v}')
        if above is not None and not v > above:
            raise FieldError(f'{v:g} must be greater than {above:g}')
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise FieldError(f'{v:g} is out of range [{lo}, {"inf" if hi is None else hi}]')
        return v

    return check


def text(choices: Sequence[str] | None = None, max_len: int = 10_000) -> Checker:
    def check(v):
        if not isinstance(v, str):
            raise FieldError(f'expected a string, got {_kind(v)} {_show(v)}')
        if len(v) > max_len:
            raise FieldError(f'a string of {len(v)} characters, at most {max_len} expected')
        if choices is not None and v not in choices:
            raise FieldError(f'{_show(v)} is not one of {", ".join(map(repr, choices))}')
        return v

    return check


def boolean(v):
    if not isinstance(v, bool):
        raise FieldError(f'expected true or false, got {_kind(v)} {_show(v)}')
    return v


def either(what: str, *checkers: Checker) -> Checker:
    """The first checker that accepts the value; else 'expected <what>'."""

    def check(v):
        for c in checkers:
            try:
                return c(v)
            except FieldError:
                pass
        raise FieldError(f'expected {what}, got {_kind(v)} {_show(v)}')

    return check


def list_of(item: Checker, length: int | None = None, max_len: int = 100_000) -> Checker:
    def check(v):
        if not isinstance(v, list):
            raise FieldError(f'expected a list, got {_kind(v)} {_show(v)}')
        if length is not None and len(v) != length:
            raise FieldError(f'a list of {len(v)} items, expected {length}')
        if len(v) > max_len:
            raise FieldError(f'a list of {len(v)} items, at most {max_len} expected')
        out = []
        for i, x in enumerate(v):
            try:
                out.append(item(x))
            except FieldError as e:
                raise FieldError(f'item {i}: {e.what}') from None
        return out

    return check


def record(fields: Sequence[Field]) -> Checker:
    """A nested record (a JSON object) checked by its own table."""

    def check(v):
        if not isinstance(v, dict):
            raise FieldError(f'expected a record ({{...}}), got {_kind(v)} {_show(v)}')
        return check_record(v, fields)

    return check


def check_record(rec: dict, fields: Sequence[Field]) -> dict:
    """`rec` with every field of the table checked (and converted); FieldError naming the
    first bad field. Fields the table does not name are passed through unchanged."""
    out = dict(rec)
    for f in fields:
        v = rec.get(f.name, _MISSING)
        if v is _MISSING:
            if f.required:
                raise FieldError('missing', f.name)
            continue
        try:
            out[f.name] = f.check(v)
        except FieldError as e:
            raise e.inside(f.name) if e.field else FieldError(e.what, f.name) from None
    return out


# -- the skill model file (core/recognition/model_file.py) -----------------------------


def skill_name(v):
    if not isinstance(v, str):
        raise FieldError(f'expected a skill name, got {_kind(v)} {_show(v)}')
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
                f'features this kroco_ros computes (unknown: {_show(extra)}, '
                f'lacking: {_show(lacking)})'
            )
        raise FieldError(f'{why}; retrain it with `kroco train`')
    return names


def _same(value, what: str, base: Checker) -> Checker:
    def check(v):
        v = base(v)
        if v != value:
            raise FieldError(
                f'{_show(v)}, but this kroco_ros {what} {value!r}; retrain it with `kroco train`'
            )
        return v

    return check


def _format_is(name: str) -> Checker:
    def check(v):
        if v != name:
            raise FieldError(f'{_show(v)}, so not a kroco_ros model file (expected {name!r})')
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


#: Hyper-parameters of the SVM pipeline (svm.make_pipeline).
MODEL_HYPERPARAMETERS: tuple[Field, ...] = (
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


@cache
def model_metadata_fields() -> tuple[Field, ...]:
    """The table of a model file's metadata record (model.SkillModel.metadata)."""
    from .recognition.model_file import (  # model_file.py calls us: import at first use
        FORMAT,
        READS_FORMAT_VERSIONS,
    )

    return (
        Field('format', _format_is(FORMAT), required=True),
        Field('format_version', _one_of(READS_FORMAT_VERSIONS, 'reads format versions')),
        Field('kroco_ros_version', text(max_len=200)),
        Field('features_version', _same(FEATURES_VERSION, 'computes version', integer())),
        Field('resample_hz', _same(RESAMPLE_HZ, 'resamples at', number(above=0.0))),
        Field('feature_names', _same_features),
        Field('skills', list_of(skill_name, max_len=len(SKILLS))),
        Field('trained_on', text()),
        Field('n_training_windows', integer(1)),
        Field('model_version', integer(0)),
        Field('hyperparameters', record(MODEL_HYPERPARAMETERS)),
        Field('sklearn_version', text(max_len=200)),
        Field('n_corrections', integer(0)),
        Field('c_search', record((Field('grid', list_of(number(above=0.0))),))),
        Field('novelty', record(())),  # what the novelty was fitted with; refitted on load
    )


# -- a dataset entry's attributes (core/recognition/dataset.py) ------------------------


def label_string(v):
    v = text(max_len=200)(v)
    if v.strip():
        try:
            skill_id(v)
        except UnknownSkillError:
            raise FieldError(
                f'{_show(v)} is not a KROCO label string '
                f'({", ".join(map(repr, KROCO_LABEL_STRINGS.values()))})'
            ) from None
    return v


#: Attributes of one /data/<i> entry. `speed` is the teacher's pace factor (1 = nominal).
DATASET_ENTRY_FIELDS: tuple[Field, ...] = (
    Field('label', integer(0, len(SKILLS) - 1)),
    Field('label_string', label_string),
    Field('tool', text(max_len=1000)),
    Field('environment', text(max_len=1000)),
    Field('hash', text(max_len=200)),
    Field('speed', number(above=0.0, hi=100.0)),
)


T = TypeVar('T')


def typed_record(cls: type[T], values: Mapping[str, object], **given: object) -> T:
    """An instance of the dataclass `cls` from a parsed record (a YAML file, ROS parameter
    values): each field that `values` names is converted by the field's annotated type
    (float, int, str, bool, and tuples of them, nested), the `given` fields are passed as
    they are, and the others keep their defaults. TypeError or ValueError where a value
    does not convert (or the dataclass's own check refuses it)."""
    hints = typing.get_type_hints(cls)
    kwargs = {
        f.name: _as_type(hints[f.name], values[f.name])
        for f in dataclasses.fields(typing.cast(Any, cls))  # a dataclass, as documented
        if f.name in values and f.name not in given
    }
    return cls(**kwargs, **given)


def _as_type(tp, v):
    if typing.get_origin(tp) is tuple:
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if len(set(args)) != 1:
            raise TypeError(f'no conversion to {tp}: a tuple of one item type only')
        return tuple(_as_type(args[0], x) for x in v)  # its length: the dataclass checks it
    return tp(v) if tp in (float, int, str, bool) else v
