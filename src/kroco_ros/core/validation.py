"""Checks of what a user hands us in a file, and typed records made from it.

Field tables: a file record (a model file's metadata, a dataset entry's attributes) is
checked field by field, against the expected type and range, before anything uses it, so
a hand-edited or damaged file ends in one line that names the field and what is wrong
with it (`FieldError`), never in a traceback from deep inside numpy or scikit-learn. Each
file kind keeps its table beside its reader (core/recognition/model_file.py,
core/recognition/dataset.py); a new field is one row of it: `Field(name, checker)`, where
a checker returns the value as it is to be used or raises `FieldError` saying what is
wrong. This module holds the checkers of plain values (`integer`, `number`, `text`,
`boolean`, `either`, `list_of`, nested `record`) and `check_record`. Fields that a table
does not name are kept as they are (a newer kroco_ros may have added them); only the named
ones are checked.

Typed records: `typed_record` makes a dataclass from a parsed record (a YAML file, ROS
parameter values), converting each value by the field's annotated type; `parameter_defaults`
goes the other way, a parameter dataclass's defaults as ROS parameters.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from .parameters import ParameterError, parameter_name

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


def shown(v: object) -> str:
    """`v` as a message quotes it: its repr, cut to 60 characters."""
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + '...'


def kind_of(v: object) -> str:
    """What a message calls the type of `v`: 'a boolean', 'an integer', 'a list'..."""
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
            raise FieldError(f'expected an integer, got {kind_of(v)} {shown(v)}')
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise FieldError(f'{v} is out of range [{lo}, {"inf" if hi is None else hi}]')
        return v

    return check


def number(lo: float | None = None, hi: float | None = None, above: float | None = None) -> Checker:
    """A finite number in [lo, hi] (and > `above`)."""

    def check(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise FieldError(f'expected a number, got {kind_of(v)} {shown(v)}')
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
            raise FieldError(f'expected a string, got {kind_of(v)} {shown(v)}')
        if len(v) > max_len:
            raise FieldError(f'a string of {len(v)} characters, at most {max_len} expected')
        if choices is not None and v not in choices:
            raise FieldError(f'{shown(v)} is not one of {", ".join(map(repr, choices))}')
        return v

    return check


def boolean(v):
    if not isinstance(v, bool):
        raise FieldError(f'expected true or false, got {kind_of(v)} {shown(v)}')
    return v


def either(what: str, *checkers: Checker) -> Checker:
    """The first checker that accepts the value; else 'expected <what>'."""

    def check(v):
        for c in checkers:
            try:
                return c(v)
            except FieldError:
                pass
        raise FieldError(f'expected {what}, got {kind_of(v)} {shown(v)}')

    return check


def list_of(item: Checker, length: int | None = None, max_len: int = 100_000) -> Checker:
    def check(v):
        if not isinstance(v, list):
            raise FieldError(f'expected a list, got {kind_of(v)} {shown(v)}')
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
            raise FieldError(f'expected a record ({{...}}), got {kind_of(v)} {shown(v)}')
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


def yaml_problem(e: Exception) -> str:
    """What PyYAML said of a file it could not parse, on one line: the problem and where
    ("expected ',' or ']', but got '<stream end>' (line 4, column 1), while parsing a flow
    sequence from line 3, column 22")."""
    problem = getattr(e, 'problem', None)
    if not problem:
        return ' '.join(str(e).split())
    text = str(problem)
    mark = getattr(e, 'problem_mark', None)
    if mark is not None:
        text += f' (line {mark.line + 1}, column {mark.column + 1})'
    context, start = getattr(e, 'context', None), getattr(e, 'context_mark', None)
    if context:
        text += f', {context}' + (
            f' from line {start.line + 1}, column {start.column + 1}' if start else ''
        )
    return text


T = TypeVar('T')


def typed_record(cls: type[T], values: Mapping[str, object], **given: object) -> T:
    """An instance of the dataclass `cls` from a parsed record (a YAML file, ROS parameter
    values): each field that `values` names is converted by the field's annotated type
    (float, int, str, bool, and tuples of them, nested), the `given` fields are passed as
    they are, and the others keep their defaults. A value that does not convert is a
    ParameterError naming its parameter (core/parameters.py), as is one the dataclass's
    own check refuses; TypeError for a field type there is no conversion to."""
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for f in dataclasses.fields(typing.cast(Any, cls)):  # a dataclass, as documented
        if f.name in values and f.name not in given:
            v = values[f.name]
            try:
                kwargs[f.name] = _as_type(hints[f.name], v)
            except (TypeError, ValueError, OverflowError):
                raise ParameterError(
                    parameter_name(cls, f.name), v, _type_text(hints[f.name])
                ) from None
    return cls(**kwargs, **given)


def parameter_defaults(
    defaults: object, prefix: str = '', skip: tuple[str, ...] = ()
) -> dict[str, object]:
    """The defaults of a parameter dataclass (the instance `defaults`) as ROS parameters:
    `prefix` + field name -> the default, a tuple as a list (a ROS array parameter); `skip`
    names fields that are no parameter. TypeError where a default is not of its field's
    annotated type (float, int, str, bool, or a tuple of one of them): ROS types a
    parameter by its default, so a `0` for a float field would declare an integer."""
    hints = typing.get_type_hints(type(defaults))
    out: dict[str, object] = {}
    for f in dataclasses.fields(typing.cast(Any, defaults)):
        if f.name in skip:
            continue
        value, tp = getattr(defaults, f.name), hints[f.name]
        if typing.get_origin(tp) is tuple:
            item = next(a for a in typing.get_args(tp) if a is not Ellipsis)
            ok = isinstance(value, tuple) and all(type(x) is item for x in value)
        else:
            ok = type(value) is tp
        if not ok:
            raise TypeError(f'{type(defaults).__name__}.{f.name}: default {value!r} is no {tp}')
        out[prefix + f.name] = list(value) if isinstance(value, tuple) else value
    return out


_KIND = {float: 'a number', int: 'an integer', str: 'a string', bool: 'true or false'}
_KINDS = {float: 'numbers', int: 'integers', str: 'strings', bool: 'booleans'}


def _type_text(tp) -> str:
    """What a refusal says a value of the annotated type `tp` must be."""
    if typing.get_origin(tp) is tuple:
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        return f'a list of {_KINDS.get(args[0], "items")}'
    return _KIND.get(tp, str(tp))


def _as_type(tp, v):
    if typing.get_origin(tp) is tuple:
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if len(set(args)) != 1:
            raise TypeError(f'no conversion to {tp}: a tuple of one item type only')
        if not isinstance(v, (list, tuple)):
            raise ValueError('not a list')
        return tuple(_as_type(args[0], x) for x in v)  # its length: the dataclass checks it
    if tp is bool:
        if not isinstance(v, bool):  # bool('false') is True: no conversion
            raise ValueError('not a boolean')
        return v
    if tp in (float, int) and isinstance(v, bool):
        raise ValueError('a boolean is no number')
    if tp is int and isinstance(v, float) and not v.is_integer():
        raise ValueError('not a whole number')  # int(2.7) would quietly be 2
    if tp is str and not isinstance(v, str):
        raise ValueError('not a string')
    return tp(v) if tp in (float, int, str) else v
