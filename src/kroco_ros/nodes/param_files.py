"""A ROS 2 parameter file checked as the nodes will check it, without ROS (`kroco launch`).

Each node's start-up checks (nodes/params.py `node_tables`) run on the values a file gives
it, so `kroco launch --params-file bad.yaml` refuses the file in one line before it starts
any node, instead of a node ending with that line after the others are up. The node stays
the judge: this reads the file with PyYAML, whose YAML 1.1 differs from ROS's parser in
corners (`1e3` is a string to PyYAML, a double to ROS; `yes` a boolean to PyYAML), so
values whose type the two may read differently are left for the node to check.

Which sections apply to a node is ROS's rule: the node's fully qualified name
(`/kroco_classifier`, `/left/kroco_classifier`) against each section's name, nested
mappings joined by `/`, `*` one part, `**` any number, in the file's order.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path

from kroco_ros.core.parameters import shown_value
from kroco_ros.nodes.params import kind_of_default, node_tables


class ParamFileError(ValueError):
    """A parameter file that does not parse, or gives a node a value it would refuse."""


def read_param_file(path: str | Path) -> dict:
    """The file's document (a mapping); ParamFileError naming the file if it is no
    YAML or no mapping."""
    import yaml

    from kroco_ros.core.validation import yaml_problem

    try:
        doc = yaml.safe_load(Path(path).read_text(encoding='utf-8'))
    except OSError as e:
        raise ParamFileError(f'{path}: cannot be read ({e.strerror})') from None
    except UnicodeDecodeError as e:
        raise ParamFileError(f'{path}: not text ({e.reason})') from None
    except yaml.YAMLError as e:
        raise ParamFileError(f'{path} is not YAML: {yaml_problem(e)}') from None
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ParamFileError(f'{path}: not a ROS parameter file (node names, then ros__parameters)')
    return doc


def sections(doc: Mapping, fqn: str) -> dict[str, object]:
    """The parameters the document `doc` gives the node of full name `fqn`, merged in the
    file's order."""
    out: dict[str, object] = {}
    for pattern, params in _sections(doc, ''):
        if _matches(pattern, fqn):
            out.update(params)
    return out


def _sections(doc: Mapping, prefix: str):
    for key, value in doc.items():
        if not isinstance(value, dict):
            continue
        name = f'{prefix}/{str(key).strip("/")}'
        params = value.get('ros__parameters')
        if isinstance(params, dict):
            yield name, _flat(params, '')
        yield from _sections({k: v for k, v in value.items() if k != 'ros__parameters'}, name)


def _flat(params: Mapping, prefix: str) -> dict[str, object]:
    """ros__parameters with nested mappings as dotted names, as ROS reads them."""
    out: dict[str, object] = {}
    for k, v in params.items():
        if isinstance(v, dict):
            out.update(_flat(v, f'{prefix}{k}.'))
        else:
            out[f'{prefix}{k}'] = v
    return out


def _matches(pattern: str, fqn: str) -> bool:
    parts = []
    for part in pattern.strip('/').split('/'):
        parts.append(
            '(/[^/]+)*' if part == '**' else '/' + ('[^/]+' if part == '*' else re.escape(part))
        )
    return re.fullmatch(''.join(parts), fqn) is not None


def check_node(node: str, values: Mapping[str, object]) -> None:
    """The start-up checks of the node `node` (its ROS name) on `values`, a section of a
    parameter file as PyYAML reads it: ValueError with the line the node would end with.
    Names the node does not declare are left alone (ROS ignores them). A value of another
    type than its default's is refused where ROS surely refuses it too (an integer for a
    number with a decimal point, as `rate_hz: 250`, a word for a number, a list for a
    single value); other type differences are left to the node."""
    for table, make, _ in node_tables(node, values):
        given = {}
        for name, value in values.items():
            if name not in table:
                continue
            default = table[name]
            if _surely_wrong_type(default, value):
                raise ValueError(
                    f'parameter {name} = {shown_value(value)}: must be '
                    f'{kind_of_default(default)}, like its default {shown_value(default)}'
                )
            if _same_kind(default, value):
                given[name] = value
        make({**table, **given})


def _yaml_kind(v: object) -> type | None:
    """The ROS type ROS's parser surely gives `v` as PyYAML read it, or None if unsure."""
    if isinstance(v, int) and not isinstance(v, bool):
        return int
    if isinstance(v, float) and math.isfinite(v):
        return float  # PyYAML's .nan and .inf are strings to ROS's parser (strtod)
    if isinstance(v, str):
        try:
            float(v)  # '1e3', 'nan': numbers to ROS's parser (strtol, strtod)
        except ValueError:
            return str
    return None


def _surely_wrong_type(default: object, value: object) -> bool:
    if isinstance(default, list) != isinstance(value, list):
        return value is not None
    if isinstance(default, list) and isinstance(value, list):
        kinds = {_yaml_kind(x) for x in value}
        sure = bool(default and value) and len(kinds) == 1 and None not in kinds
        return sure and kinds != {type(default[0])}
    kind = _yaml_kind(value)
    return kind is not None and kind is not type(default)


def _same_kind(default: object, value: object) -> bool:
    if isinstance(default, list):
        item = type(default[0]) if default else object
        return isinstance(value, list) and all(type(x) is item for x in value)
    return type(value) is type(default)
