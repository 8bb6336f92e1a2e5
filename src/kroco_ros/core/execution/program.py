"""A task program: a taught session as a sequence a person can read and edit
(docs/execution.md): free motions to a pose, gripper commands and skill instances (in
their YAML form, docs/skills.md).

```yaml
program: 1
frame_id: ''
scene: {environment: table, tool: gripper}   # where it was taught (a hint, not used)
steps:
- move: {position: [0.5, 0.0, 0.06], orientation: [1.0, 0.0, 0.0, 0.0]}
- gripper: 0.0
- skill: {window_id: 1, skill: press, ...}
```
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ..atomic import atomic_path
from ..commanding import unit_quaternion
from ..instances.instance import SkillInstance
from ..instances.yaml_form import (
    InstanceFileError,
    _Dumper,
    from_yaml_dict,
    read_text,
    to_yaml_dict,
)
from ..samples import Samples
from .controllers import ExecutionLimits

VERSION = 1


VIA_TOL_M = 0.005  # a program's free motion keeps within this of the taught one


class ProgramError(ValueError):
    """A program file that cannot be read: one line, naming the line and the field."""


@dataclass(frozen=True)
class Move:
    """A free motion of the tool centre point to a pose (base frame), at most `speed`."""

    position: np.ndarray
    orientation: np.ndarray
    speed: float = math.nan  # [m/s]; NaN: the executor's max_speed


@dataclass(frozen=True)
class Gripper:
    """The fingers to a width, 0 open .. 1 closed."""

    width: float


Step = Move | Gripper | SkillInstance


@dataclass
class Program:
    steps: list[Step] = field(default_factory=list)
    frame_id: str = ''
    scene: dict[str, str] = field(default_factory=dict)

    @property
    def skills(self) -> list[SkillInstance]:
        return [s for s in self.steps if isinstance(s, SkillInstance)]


# ---------------------------------------------------------------------- writing
def _step_dict(step: Step) -> dict:
    if isinstance(step, Move):
        d: dict = {'position': step.position.tolist(), 'orientation': step.orientation.tolist()}
        if math.isfinite(step.speed):
            d['speed'] = float(step.speed)
        return {'move': d}
    if isinstance(step, Gripper):
        return {'gripper': float(step.width)}
    return {'skill': to_yaml_dict(step)}


def dumps(program: Program) -> str:
    doc = {
        'program': VERSION,
        'frame_id': program.frame_id,
        'scene': dict(program.scene),
        'steps': [_step_dict(s) for s in program.steps],
    }
    head = '# kroco task program (docs/execution.md): run it with `kroco execute`\n'
    return head + yaml.dump(doc, Dumper=_Dumper, sort_keys=False, width=1000)


def write_program(path: str | os.PathLike, program: Program) -> None:
    text = dumps(program)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding='utf-8')


# ---------------------------------------------------------------------- reading
def _vector(v, n: int, name: str) -> np.ndarray:
    if (
        not isinstance(v, list)
        or len(v) != n
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
    ):
        raise ProgramError(f'{name} must be a list of {n} numbers')
    a = np.array(v, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ProgramError(f'{name} must be finite')
    return a


def _move(d) -> Move:
    if not isinstance(d, dict) or set(d) - {'position', 'orientation', 'speed'}:
        raise ProgramError('move must be a mapping of position, orientation and speed')
    for k in ('position', 'orientation'):
        if k not in d:
            raise ProgramError(f'move: missing {k}')
    p = _vector(d['position'], 3, 'move.position')
    q = unit_quaternion(_vector(d['orientation'], 4, 'move.orientation'))
    if q is None:
        raise ProgramError('move.orientation must be a unit quaternion x y z w')
    speed = d.get('speed')
    if speed is None:
        speed = math.nan
    elif isinstance(speed, bool) or not isinstance(speed, (int, float)) or not speed > 0:
        raise ProgramError(f'move.speed must be a positive number [m/s], got {speed!r}')
    return Move(p, q, float(speed))


def _step(d) -> Step:
    if not isinstance(d, dict) or len(d) != 1:
        raise ProgramError('a step must be one of move:, gripper:, skill:')
    ((kind, value),) = d.items()
    if kind == 'move':
        return _move(value)
    if kind == 'gripper':
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ProgramError(f'gripper must be a width 0 (open) .. 1 (closed), got {value!r}')
        if not 0.0 <= value <= 1.0:
            raise ProgramError(f'gripper must be within 0 (open) and 1 (closed), got {value!r}')
        return Gripper(float(value))
    if kind == 'skill':
        try:
            return from_yaml_dict(value)
        except InstanceFileError as e:
            raise ProgramError(f'skill: {e}') from None
    raise ProgramError(f'unknown step {kind!r} (move, gripper, skill)')


def loads(text: str, name: str = '<program>') -> Program:
    """A program from its YAML text; ProgramError names the line and the field."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise ProgramError(f'{name}: not valid YAML{where}') from None
    if not isinstance(doc, dict) or 'steps' not in doc:
        raise ProgramError(f'{name}: not a program (a mapping with steps:)')
    extra = sorted(str(k) for k in doc if k not in ('program', 'frame_id', 'scene', 'steps'))
    if extra:
        raise ProgramError(f'{name}: unknown keys {", ".join(extra)}')
    if doc.get('program', VERSION) != VERSION:
        raise ProgramError(f'{name}: program version {doc["program"]!r}, this reads {VERSION}')
    steps = doc['steps']
    if not isinstance(steps, list):
        raise ProgramError(f'{name}: steps must be a list')
    lines = _step_lines(node, len(steps))
    out: list[Step] = []
    for k, d in enumerate(steps):
        try:
            out.append(_step(d))
        except ProgramError as e:
            raise ProgramError(f'{name}: line {lines[k]}: step {k + 1}: {e}') from None
    scene = doc.get('scene') or {}
    if not isinstance(scene, dict):
        raise ProgramError(f'{name}: scene must be a mapping')
    frame = doc.get('frame_id') or ''
    return Program(out, str(frame), {str(k): str(v) for k, v in scene.items()})


def _step_lines(node, n: int) -> list[int]:
    for key, value in getattr(node, 'value', []):
        if getattr(key, 'value', None) == 'steps' and isinstance(value, yaml.SequenceNode):
            return [item.start_mark.line + 1 for item in value.value]
    return [0] * n


def read_program(path: str | os.PathLike) -> Program:
    path = Path(path)
    return loads(read_text(path, ProgramError), str(path))


# ---------------------------------------------------------------------- from a session
def _pose_at(window: Samples, p: np.ndarray) -> np.ndarray:
    k = int(np.argmin(np.linalg.norm(window.position - p, axis=1)))
    return np.asarray(window.orientation[k], dtype=float)


def approach_pose(inst: SkillInstance, window: Samples, clearance_m: float) -> Move:
    """Where a skill's approach starts: clearance_m off the taught first contact, back
    along the approach (the touch's approach, else the normal), with the tool's taught
    orientation there. An insert's approach is its axis; a hand-over's pose is where it
    was taught (nothing to run into: the person comes to the tool)."""
    along = inst.skill in ('touch', 'insert')
    d = np.asarray(inst.motion_direction if along else np.zeros(3))
    back = -d if d.any() else np.asarray(inst.contact_normal)
    if not back.any():
        back = np.array([0.0, 0.0, 1.0])
    clearance = 0.0 if inst.skill == 'hand_over' else clearance_m
    p = inst.task_position + clearance * back / np.linalg.norm(back)
    return Move(p, _pose_at(window, inst.task_position))


def _simplified(points: np.ndarray, tol: float) -> list[int]:
    """The indices of `points` a polyline through them keeps within `tol` (Ramer, Douglas
    and Peucker), the first and the last always."""
    keep = {0, len(points) - 1}
    stack = [(0, len(points) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        seg = points[b] - points[a]
        n = float(np.linalg.norm(seg))
        rel = points[a + 1 : b] - points[a]
        if n > 1e-9:
            rel = rel - np.outer(rel @ seg / n**2, seg)
        d = np.linalg.norm(rel, axis=1)
        k = int(np.argmax(d))
        if d[k] > tol:
            keep.add(a + 1 + k)
            stack += [(a, a + 1 + k), (a + 1 + k, b)]
    return sorted(keep)


def free_path(inst: SkillInstance, window: Samples, clearance_m: float) -> list[Move]:
    """The taught free motion before the first contact, as via poses (kept within 5 mm),
    up to where it comes within 1.5 x clearance_m of the contact: a straight move from
    elsewhere could pass through the object (round a box to its far side)."""
    if not len(window):
        return []
    d = np.linalg.norm(window.position - inst.task_position, axis=1)
    at = np.flatnonzero(d < 0.001)
    if not len(at):
        return []
    p = np.asarray(window.position[: at[0] + 1], dtype=float)
    far = np.flatnonzero(d[: at[0] + 1] > 1.5 * clearance_m)
    if not len(far):
        return []
    p = p[: far[-1] + 1]
    keep = _simplified(p, VIA_TOL_M)[1:]  # the first: where the tool already was
    return [Move(p[k], np.asarray(window.orientation[k], dtype=float)) for k in keep]


def program_from_session(
    taught: list[tuple[SkillInstance, Samples]],
    frame_id: str = '',
    scene: dict[str, str] | None = None,
    clearance_m: float = ExecutionLimits().clearance_m,
) -> Program:
    """The program of a taught session: per window, moves along its taught free motion
    (what the window holds of it) to its approach pose, a gripper command where the
    finger width changed since the window before, the skill."""
    steps: list[Step] = []
    width = math.nan
    for inst, window in taught:
        w0 = float(window.gripper_width[0]) if len(window) else math.nan
        steps += free_path(inst, window, clearance_m)
        steps.append(approach_pose(inst, window, clearance_m))
        if math.isfinite(w0) and not (abs(w0 - width) < 0.2):
            steps.append(Gripper(round(min(max(w0, 0.0), 1.0), 3)))
        steps.append(inst)
        width = float(window.gripper_width[-1]) if len(window) else math.nan
    return Program(steps, frame_id, dict(scene or {}))
