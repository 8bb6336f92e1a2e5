"""What each parameter may be, said once beside its dataclass, and the one-line refusal.

A parameter dataclass (nodes/params.py, and the core ones behind the segmenter's
parameters: SegmentationParams, JoinParams, FingerParams, ConditioningParams) lists what
each field allows in a class table, `ALLOWED: ClassVar = {'field': Integer(1, 100_000),
...}`, and calls `check_fields(self)` first in its `__post_init__`; what depends on two
fields (open above closed width) it checks after, with the same error. Every field of a
plain type (float, int, str, a tuple of them) must have its row: `check_fields` raises
TypeError for one without, so a new parameter cannot come without its range. A bool
field needs none (true or false is all it can be).

A refusal is a `ParameterError` (a ValueError), one line naming the parameter, the value
(shortened when long) and what is allowed:

    parameter window_cache_size = -5: must be an integer from 1 to 100000

ROS checks a value's type (by the default's) before we see it; the checks here take any
Python value and refuse what is not allowed with this line, never another exception.
A field whose parameter has another name says so in `PARAMETER_NAMES` (field -> name), or
a prefix for all in `PARAMETER_PREFIX` (FingerParams: gripper_).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .skills import SKILLS, UnknownSkillError, skill_id

#: ROS integer parameters are 64-bit.
INT64_MAX = 2**63 - 1
#: A path: Linux's PATH_MAX.
PATH_MAX = 4096


def shown_value(v: object) -> str:
    """`v` as a refusal quotes it: a tuple as the list ROS shows, a long string as its
    start and length, a long list as its first items and length."""
    if isinstance(v, tuple):
        v = list(v)
    if isinstance(v, str) and len(v) > 40:
        return f'{v[:20]!r}... ({len(v)} characters)'
    if isinstance(v, list):
        items = [shown_value(x) for x in v[:4]]
        text = '[' + ', '.join(items) + ']'
        if len(v) > 4 or len(text) > 80:
            return '[' + ', '.join(items[:2]) + f', ...] ({len(v)} items)'
        return text
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + '...'


class ParameterError(ValueError):
    """A parameter value that is not allowed; `str()` is the one line
    'parameter NAME = VALUE: must be ALLOWED'."""

    def __init__(self, name: str, value: object, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        super().__init__(f'parameter {name} = {shown_value(value)}: must be {allowed}')


def _num(x: float) -> str:
    """A bound as a message writes it: 100000, 0.5, 1e-06 never as 1e+05."""
    x = float(x)
    return str(int(x)) if x.is_integer() and abs(x) < 1e15 else repr(x)


class Allowed:
    """What one parameter may be: `what` says it after 'must be', `accepts` tests it."""

    @property
    def what(self) -> str:
        raise NotImplementedError

    def accepts(self, v: object) -> bool:
        raise NotImplementedError

    def check(self, name: str, v: object) -> None:
        """ParameterError naming `name` unless `v` is allowed."""
        if not self.accepts(v):
            raise ParameterError(name, v, self.what)


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class Boolean(Allowed):
    @property
    def what(self) -> str:
        return 'true or false'

    def accepts(self, v: object) -> bool:
        return isinstance(v, bool)


@dataclass(frozen=True)
class Integer(Allowed):
    """An integer from `lo` to `hi` (a bool is none)."""

    lo: int = 0
    hi: int = INT64_MAX

    @property
    def what(self) -> str:
        if self.hi >= INT64_MAX:
            return f'an integer of at least {self.lo}'
        return f'an integer from {self.lo} to {self.hi}'

    def accepts(self, v: object) -> bool:
        return isinstance(v, int) and not isinstance(v, bool) and self.lo <= v <= self.hi


@dataclass(frozen=True)
class Number(Allowed):
    """A finite number (never NaN or infinite): at least `lo` or above `above`, at most
    `hi` or below `below`; an integer is a number too (ROS gives a float)."""

    lo: float | None = None
    hi: float | None = None
    above: float | None = None
    below: float | None = None

    @property
    def what(self) -> str:
        low = (
            f'above {_num(self.above)}'
            if self.above is not None
            else f'of at least {_num(self.lo)}'
            if self.lo is not None
            else ''
        )
        high = (
            f'below {_num(self.below)}'
            if self.below is not None
            else f'at most {_num(self.hi)}'
            if self.hi is not None
            else ''
        )
        if low.startswith('of') and high.startswith('at'):
            return f'a number from {_num(self.lo or 0)} to {_num(self.hi or 0)}'
        if low and high:
            return f'a number {low} and {high}'
        return f'a finite number {low or high}'.rstrip()

    def accepts(self, v: object) -> bool:
        if not _is_number(v):
            return False
        x = float(typing.cast(float, v))
        return (
            math.isfinite(x)
            and (self.lo is None or x >= self.lo)
            and (self.hi is None or x <= self.hi)
            and (self.above is None or x > self.above)
            and (self.below is None or x < self.below)
        )


@dataclass(frozen=True)
class Text(Allowed):
    """A string of at most `max_len` characters (no NUL), non-empty unless `empty`;
    `noun` names what it is ('a path of at most 4096 characters')."""

    max_len: int = 256
    empty: bool = True
    noun: str = 'string'

    @property
    def what(self) -> str:
        kind = f'a {self.noun}' if self.empty else f'a non-empty {self.noun}'
        return f'{kind} of at most {self.max_len} characters'

    def accepts(self, v: object) -> bool:
        return (
            isinstance(v, str)
            and len(v) <= self.max_len
            and (self.empty or bool(v))
            and '\x00' not in v
        )


@dataclass(frozen=True)
class OneOf(Allowed):
    """One of `choices`: strings, or numbers (then any number equal to one)."""

    choices: tuple[str | float, ...] = ()

    @property
    def what(self) -> str:
        return 'one of ' + ', '.join(
            repr(c) if isinstance(c, str) else repr(float(c)) for c in self.choices
        )

    def accepts(self, v: object) -> bool:
        if isinstance(v, str):
            return v in self.choices
        return _is_number(v) and any(_is_number(c) and v == c for c in self.choices)


# A ROS 2 topic name as rcl takes it (design.ros2.org "Topic and Service name mapping"):
# tokens of letters, digits and underscores, none starting with a digit, separated by
# single slashes; absolute (/...), private (~/...) or relative. Substitutions ({node})
# are not taken: no kroco topic needs them.
_TOPIC = re.compile(r'~|(~/|/)?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*')
#: rmw takes a whole topic name of at most 255 characters, namespace included.
TOPIC_MAX = 200


class TopicName(Allowed):
    @property
    def what(self) -> str:
        return (
            'a ROS topic name: words of letters, digits and _ (none starting with a digit) '
            f'separated by /, at most {TOPIC_MAX} characters'
        )

    def accepts(self, v: object) -> bool:
        return isinstance(v, str) and len(v) <= TOPIC_MAX and _TOPIC.fullmatch(v) is not None


class SkillName(Allowed):
    """One of the eight skills, as `core.skills.skill_id` takes it (id or KROCO label)."""

    @property
    def what(self) -> str:
        return f'a skill ({", ".join(SKILLS)})'

    @property
    def plural(self) -> str:
        return f'skills ({", ".join(SKILLS)})'

    def accepts(self, v: object) -> bool:
        if not isinstance(v, str):
            return False
        try:
            skill_id(v)
        except UnknownSkillError:
            return False
        return True


@dataclass(frozen=True)
class Items(Allowed):
    """A list (a tuple in a dataclass) of `min_len` to `max_len` items, each `item`."""

    item: Allowed = dataclasses.field(default_factory=Number)
    min_len: int = 0
    max_len: int = 1000

    @property
    def what(self) -> str:
        n = (
            str(self.min_len)
            if self.min_len == self.max_len
            else f'{self.min_len} to {self.max_len}'
        )
        plural = getattr(self.item, 'plural', None)
        return (
            f'a list of {n} {plural}' if plural else f'a list of {n} items, each {self.item.what}'
        )

    def accepts(self, v: object) -> bool:
        return (
            isinstance(v, (list, tuple))
            and self.min_len <= len(v) <= self.max_len
            and all(self.item.accepts(x) for x in v)
        )

    def check(self, name: str, v: object) -> None:
        if self.accepts(v):
            return
        what = self.what
        if isinstance(v, (list, tuple)) and self.min_len <= len(v) <= self.max_len:
            bad = next(i for i, x in enumerate(v) if not self.item.accepts(x))
            what += f'; item {bad} ({shown_value(v[bad])}) is not'
        raise ParameterError(name, v, what)


#: Shared rows: a frame id, a path, a random seed.
FRAME_ID = Text(256)
PATH = Text(PATH_MAX, noun='path')
SEED = Integer(0)  # numpy's generators take no negative seed


def parameter_name(cls: type, field: str) -> str:
    """The parameter that sets `field` of the dataclass `cls` (its ALLOWED's key)."""
    names: Mapping[str, str] = getattr(cls, 'PARAMETER_NAMES', {})
    return names.get(field, getattr(cls, 'PARAMETER_PREFIX', '') + field)


@functools.cache
def _plain_fields(cls: type) -> tuple[tuple[str, bool], ...]:
    """(field, is bool) of each field of `cls` of a plain type (float, int, str, bool or a
    tuple of them): those a parameter sets."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        args = typing.get_args(tp) if typing.get_origin(tp) is tuple else (tp,)
        if all(a in (float, int, str, bool, Ellipsis) for a in args):
            out.append((f.name, tp is bool))
    return tuple(out)


def check_fields(obj: object) -> None:
    """Each field of the dataclass instance `obj` against its row of `ALLOWED`;
    ParameterError for the first refused. TypeError if a plain field has no row (a
    programming error: every parameter says what it allows)."""
    cls: Any = type(obj)
    allowed: Mapping[str, Allowed] = getattr(cls, 'ALLOWED', {})
    for name, is_bool in _plain_fields(cls):
        rule = allowed.get(name)
        if rule is None:
            if not is_bool:
                raise TypeError(f'{cls.__name__}.{name}: no row in ALLOWED')
            rule = Boolean()
        rule.check(parameter_name(cls, name), getattr(obj, name))


def check_table(values: Mapping[str, object], allowed: Mapping[str, Allowed]) -> None:
    """Each value of a flat parameter table whose name has a row in `allowed`."""
    for name, rule in allowed.items():
        if name in values:
            rule.check(name, values[name])


def allowed_text(cls: type) -> dict[str, str]:
    """Parameter name -> what it allows, for every plain field of `cls` (docs, ROS
    descriptors)."""
    allowed: Mapping[str, Allowed] = getattr(cls, 'ALLOWED', {})
    return {
        parameter_name(cls, name): (allowed[name] if name in allowed else Boolean()).what
        for name, _ in _plain_fields(cls)
    }
