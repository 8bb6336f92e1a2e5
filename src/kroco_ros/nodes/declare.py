"""Declaring a node's parameters on it: the ROS side of nodes/params.py's tables.

`declare(node, Params)` declares every field on the node, with its default (a tuple as a
ROS array) and what it allows (the descriptor's additional_constraints, `ros2 param
describe`), and returns the dataclass filled with what the node got; `declare_checked`
does the same for a table of names and defaults with a `make` of its own (the
segmenter's, the conditioning's). A value of another type than the default's is a
ValueError naming the parameter; later changes are checked and refused
(`refuse_changes`). rclpy is imported only inside the functions: `kroco launch` reads
the tables without loading ROS.
"""

from __future__ import annotations

import typing
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from kroco_ros.core.parameters import allowed_text, shown_value
from kroco_ros.core.validation import parameter_defaults

P = TypeVar('P')

R = TypeVar('R')


def build(cls: type[P], values: Mapping[str, object]) -> P:
    """`cls` from parameter values (ROS arrays as tuples); ValueError if it refuses one."""
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for k, v in values.items():
        if k in hints:  # a ROS array as the tuple of the field; anything else as it is
            kwargs[k] = tuple(v) if typing.get_origin(hints[k]) is tuple and _is_list(v) else v
    return cls(**kwargs)


def _is_list(v: object) -> typing.TypeGuard[list | tuple]:
    return isinstance(v, (list, tuple))


def declare(node, cls: type[P]) -> P:
    """Declare every field of the parameter dataclass `cls` on `node` (a ROS node) and
    return `cls` with the values the node got; ValueError for a value of the wrong type
    or one that the dataclass refuses. Later changes are refused (`refuse_changes`)."""
    return declare_checked(
        node, parameter_defaults(cls()), lambda values: build(cls, values), allowed_text(cls)
    )


def declare_checked(
    node,
    table: Mapping[str, object],
    make: Callable[[dict[str, Any]], R],
    constraints: Mapping[str, str] | None = None,
) -> R:
    """Declare the parameters of `table` (name -> default) on `node`, make the node's
    configuration of the values it got (`make`, ValueError for a value it refuses), and
    refuse later changes of them checked by the same `make`. `constraints`: what each
    allows, for the descriptors."""
    values = declare_table(node, table, constraints)
    made = make(values)
    refuse_changes(node, values, make)
    return made


def declare_table(
    node, table: Mapping[str, object], constraints: Mapping[str, str] | None = None
) -> dict[str, Any]:
    """Declare each parameter of `table` (name -> default) on `node`; the values it got.
    ValueError, naming the parameter and the type it needs, for a value of another type."""
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.exceptions import InvalidParameterTypeException

    out: dict[str, Any] = {}
    for name, default in table.items():
        descriptor = ParameterDescriptor(additional_constraints=(constraints or {}).get(name, ''))
        try:
            out[name] = node.declare_parameter(name, default, descriptor).value
        except InvalidParameterTypeException:
            # rclpy keeps the value it was given only among the node's overrides.
            given = getattr(node, '_parameter_overrides', {}).get(name)
            value = f' = {shown_value(given.value)}' if given is not None else ''
            raise ValueError(
                f'parameter {name}{value}: must be {kind_of_default(default)}, '
                f'like its default {shown_value(default)}'
            ) from None
        if isinstance(out[name], (list, tuple)) or type(out[name]).__name__ == 'array':
            out[name] = list(out[name])
    return out


#: Why a good value set while the node runs is refused all the same.
READ_AT_START = 'read at start-up; restart the node to change it'


def refuse_changes(node, current: Mapping[str, Any], make: Callable[[dict[str, Any]], object]):
    """Check every later set of the parameters in `current` (SetParameters, `ros2 param
    set`) by `make`: a value it refuses is refused with its one line as the reason, and a
    good one that differs from the node's is refused too (READ_AT_START), since the node
    read it at start-up and would not apply it. Either way the node keeps the value it has.
    Parameters of other tables (another call's, rclpy's use_sim_time) pass. ROS itself
    refuses a value of the wrong type before this sees it."""
    from rcl_interfaces.msg import SetParametersResult

    def on_set(parameters) -> SetParametersResult:
        ours = [p for p in parameters if p.name in current]
        if not ours:
            return SetParametersResult(successful=True)
        new = dict(current)
        for p in ours:
            new[p.name] = _plain(p.value)
        try:
            make(new)
        except Exception as e:  # ValueError by design; nothing else may stop the node
            return SetParametersResult(successful=False, reason=' '.join(str(e).split()))
        for p in ours:
            if new[p.name] != current[p.name]:
                return SetParametersResult(
                    successful=False,
                    reason=f'parameter {p.name} = {shown_value(new[p.name])}: {READ_AT_START}',
                )
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return on_set


def _plain(v):
    """A parameter value as the tables hold it: an array (rclpy: array.array, list) as a
    list."""
    return v if isinstance(v, (bool, int, float, str)) or v is None else list(v)


_KINDS = {
    bool: ('a boolean (true or false)', 'booleans'),
    int: ('an integer', 'integers'),
    float: ('a number with a decimal point', 'numbers with a decimal point'),
    str: ('a string', 'strings'),
}


def kind_of_default(default: object) -> str:
    """What a message calls the ROS type of a parameter with this default."""
    if isinstance(default, list):
        return f'a list of {_KINDS[type(default[0])][1]}' if default else 'a list'
    return _KINDS[type(default)][0]
