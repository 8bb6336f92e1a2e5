"""Skill instances as YAML (docs/skills.md, docs/contract.md "Data files"): a list of
mappings with the fields of SkillInstance, vectors as `[x, y, z]`, the task frame as
`position` and `orientation`, a missing value as `.nan`, `unknown` as a mapping from the
parameter to why. A person can read and edit it; a round trip is exact (floats are
written with Python's shortest round-trip repr)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import yaml

from ..atomic import atomic_path
from ..skills import UnknownSkillError, skill_id
from .instance import PARAMETERS, SCALARS, VECTORS, SkillInstance

_INTS = ('window_id', 'start_ns', 'end_ns', 'model_version', 'grasp_start', 'grasp_end')
#: The keys of one instance's mapping, in the order written.
KEYS = (
    'window_id',
    'skill',
    'corrected',
    'model_version',
    'frame_id',
    'start_ns',
    'end_ns',
    'task_frame',
    *VECTORS,
    *SCALARS,
    'path',
    'path_t',
    'grasp_start',
    'grasp_end',
    'unknown',
)
_HEADER = (
    '# kroco skill instances (docs/skills.md): one mapping per instance; vectors in the\n'
    '# base frame (frame_id), path in the task frame from the first contact; .nan: not\n'
    '# given by the window (the reason under `unknown`).\n'
)


class InstanceFileError(ValueError):
    """A skill-instance YAML file or mapping that cannot be read (one line: where, what)."""


def to_yaml_dict(inst: SkillInstance) -> dict:
    """The YAML mapping of one instance (plain Python types; NaN stays a float NaN)."""
    d: dict = {
        'window_id': inst.window_id,
        'skill': inst.skill,
        'corrected': inst.corrected,
        'model_version': inst.model_version,
        'frame_id': inst.frame_id,
        'start_ns': inst.start_ns,
        'end_ns': inst.end_ns,
        'task_frame': {
            'position': inst.task_position.tolist(),
            'orientation': inst.task_orientation.tolist(),
        },
    }
    for k in VECTORS:
        d[k] = getattr(inst, k).tolist()
    for k in SCALARS:
        d[k] = float(getattr(inst, k))
    d['path'] = inst.path.tolist()
    d['path_t'] = inst.path_t.tolist()
    d['grasp_start'] = inst.grasp_start
    d['grasp_end'] = inst.grasp_end
    d['unknown'] = dict(inst.unknown)
    return d


def _floats(value, n: int | None, name: str) -> list[float]:
    if not isinstance(value, list) or (n is not None and len(value) != n):
        want = f'a list of {n} numbers' if n else 'a list of numbers'
        raise InstanceFileError(f'{name} must be {want}, got {_shown(value)}')
    return [_float(v, name) for v in value]


def _float(v, name: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InstanceFileError(f'{name} must be a number or .nan, got {_shown(v)}')
    return float(v)


def _shown(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + '...'


def from_yaml_dict(d) -> SkillInstance:
    """One instance from its YAML mapping. InstanceFileError for anything that does not
    fit: a missing window_id or skill, an unknown key, a value of the wrong kind."""
    if not isinstance(d, dict):
        raise InstanceFileError(f'an instance must be a mapping, got {_shown(d)}')
    extra = sorted(str(k) for k in d if k not in KEYS)
    if extra:
        raise InstanceFileError(f'unknown keys {", ".join(extra)}')
    for k in ('window_id', 'skill'):
        if k not in d:
            raise InstanceFileError(f'missing {k}')
    kw: dict = {}
    for k in _INTS:
        if k in d:
            v = d[k]
            if isinstance(v, bool) or not isinstance(v, int):
                raise InstanceFileError(f'{k} must be an integer, got {_shown(v)}')
            kw[k] = v
    try:
        kw['skill'] = skill_id(d['skill']) if isinstance(d['skill'], str) else None
    except UnknownSkillError as e:
        raise InstanceFileError(str(e)) from None
    if kw['skill'] is None:
        raise InstanceFileError(f'skill must be a skill id, got {_shown(d["skill"])}')
    if 'corrected' in d:
        if not isinstance(d['corrected'], bool):
            raise InstanceFileError(
                f'corrected must be true or false, got {_shown(d["corrected"])}'
            )
        kw['corrected'] = d['corrected']
    if 'frame_id' in d:
        kw['frame_id'] = '' if d['frame_id'] is None else str(d['frame_id'])
    if 'task_frame' in d:
        tf = d['task_frame']
        if not isinstance(tf, dict) or set(tf) - {'position', 'orientation'}:
            raise InstanceFileError('task_frame must be a mapping of position and orientation')
        if 'position' in tf:
            kw['task_position'] = _floats(tf['position'], 3, 'task_frame.position')
        if 'orientation' in tf:
            kw['task_orientation'] = _floats(tf['orientation'], 4, 'task_frame.orientation')
    for k in VECTORS:
        if k in d:
            kw[k] = _floats(d[k], 3, k)
    for k in SCALARS:
        if k in d:
            kw[k] = _float(d[k], k)
    path = d.get('path') or []
    if not isinstance(path, list):
        raise InstanceFileError(f'path must be a list of [x, y, z], got {_shown(path)}')
    kw['path'] = np.array([_floats(p, 3, 'path point') for p in path]).reshape(-1, 3)
    kw['path_t'] = _floats(d.get('path_t') or [], None, 'path_t')
    if len(kw['path_t']) != len(kw['path']):
        raise InstanceFileError(
            f'path has {len(kw["path"])} points but path_t {len(kw["path_t"])} times'
        )
    unknown = d.get('unknown') or {}
    if not isinstance(unknown, dict) or any(k not in PARAMETERS for k in unknown):
        raise InstanceFileError(
            f'unknown must map parameters ({", ".join(PARAMETERS)}) to why, got {_shown(unknown)}'
        )
    kw['unknown'] = {str(k): '' if v is None else str(v) for k, v in unknown.items()}
    try:
        return SkillInstance(**kw)
    except (TypeError, ValueError) as e:
        raise InstanceFileError(str(e)) from None


class _Dumper(yaml.SafeDumper):
    """Lists of numbers in flow style ([x, y, z]); everything else in block style."""


def _represent_list(dumper: yaml.SafeDumper, data: list):
    flat = all(not isinstance(v, (list, dict)) for v in data)
    return dumper.represent_sequence('tag:yaml.org,2002:seq', data, flow_style=flat)


_Dumper.add_representer(list, _represent_list)


def dumps(instances: list[SkillInstance]) -> str:
    """The YAML text of `instances` (what write_instances writes)."""
    docs = [to_yaml_dict(i) for i in instances]
    body = yaml.dump(docs, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=1000)
    return _HEADER + body


def write_instances(path: str | os.PathLike, instances: list[SkillInstance]) -> None:
    """Write `instances` to `path` as YAML, atomically (the old file or the new one)."""
    text = dumps(list(instances))
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding='utf-8')


def read_text(path: Path, error: type[Exception]) -> str:
    """The text of a file a person wrote or edits (instances, a task program); `error`,
    one line, for one that is missing or unreadable."""
    try:
        return path.read_text(encoding='utf-8')
    except FileNotFoundError:
        raise error(f'{path}: no such file') from None
    except (OSError, UnicodeDecodeError) as e:
        raise error(f'{path}: unreadable ({type(e).__name__})') from None


def read_instances(path: str | os.PathLike) -> list[SkillInstance]:
    """The instances of a YAML file. InstanceFileError (a ValueError), one line, for a
    file that is missing, unreadable, not YAML or not a list of instances."""
    path = Path(path)
    text = read_text(path, InstanceFileError)
    try:
        docs = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise InstanceFileError(f'{path}: not valid YAML{where}') from None
    if not isinstance(docs, list):
        raise InstanceFileError(f'{path}: not a list of skill instances')
    out = []
    for k, d in enumerate(docs):
        try:
            out.append(from_yaml_dict(d))
        except InstanceFileError as e:
            raise InstanceFileError(f'{path}: instance {k + 1}: {e}') from None
    return out
