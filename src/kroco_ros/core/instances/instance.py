"""A skill instance: what defines one recognised (or corrected) skill, read from its contact
window, so that a controller can do it again (docs/skills.md; the message
kroco_msgs/SkillInstance holds the same fields).

Vectors are in the window's base frame; a parameter the window does not give is NaN (a
vector: all zeros) and, if the skill needs it (`NEEDS`), named in `unknown` with the
reason. Parameters a skill does not use are NaN (zeros) without a reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from ..skills import SKILLS

#: The parameters each skill needs: what `unknown` is checked against (docs/skills.md).
_ALWAYS = ('duration_s', 'time_limit_s')
_ALONG = ('contact_normal', 'motion_direction', 'force')  # a force held along a motion
NEEDS: dict[str, tuple[str, ...]] = {
    'touch': ('contact_normal', 'motion_direction', 'threshold', *_ALWAYS),
    'press': ('contact_normal', 'force', 'hold_s', *_ALWAYS),
    'press_and_slide': (*_ALONG, 'distance', 'path', *_ALWAYS),
    'contour': (*_ALONG, 'path', *_ALWAYS),
    'insert': (*_ALONG, 'distance', *_ALWAYS),
    'hand_over': ('motion_direction', 'threshold', *_ALWAYS),
    'turn': ('rotation_axis', 'angle', 'torque', *_ALWAYS),
    'push': (*_ALONG, 'distance', 'path', *_ALWAYS),
}
assert set(NEEDS) == set(SKILLS)

#: The scalar parameters, in the message's order.
SCALARS = (
    'force',
    'hold_s',
    'torque',
    'threshold',
    'distance',
    'angle',
    'duration_s',
    'time_limit_s',
)
#: The direction parameters (unit vectors, or zeros when not given).
VECTORS = ('contact_normal', 'motion_direction', 'rotation_axis')
#: Every parameter `unknown` may name.
PARAMETERS = VECTORS + SCALARS + ('path',)

_NAN = float('nan')


def _zeros() -> np.ndarray:
    return np.zeros(3)


@dataclass(frozen=True, eq=False)
class SkillInstance:
    """One skill instance. Arrays are made float64 and read-only; `==` compares every
    field, NaN equal to NaN (a round trip through YAML or a message is exact)."""

    window_id: int
    skill: str
    start_ns: int = 0  # the contact window's first and last sample [ns]
    end_ns: int = 0
    corrected: bool = False
    model_version: int = 0
    frame_id: str = ''  # the base frame the vectors are in
    # The task frame: origin at the tool centre point at the first contact, z along
    # contact_normal, x along motion_direction where there is one (docs/skills.md).
    task_position: np.ndarray = field(default_factory=_zeros)
    task_orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    contact_normal: np.ndarray = field(default_factory=_zeros)
    motion_direction: np.ndarray = field(default_factory=_zeros)
    rotation_axis: np.ndarray = field(default_factory=_zeros)
    force: float = _NAN
    hold_s: float = _NAN
    torque: float = _NAN
    threshold: float = _NAN
    distance: float = _NAN
    angle: float = _NAN
    duration_s: float = _NAN
    time_limit_s: float = _NAN
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (M, 3) task frame [m]
    path_t: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (M,) s since first contact
    grasp_start: int = -2  # GripperState grasp_status at the first and the last sample
    grasp_end: int = -2
    unknown: dict[str, str] = field(default_factory=dict)  # parameter -> why

    def __post_init__(self) -> None:
        shapes = {
            'task_position': (3,),
            'task_orientation': (4,),
            'contact_normal': (3,),
            'motion_direction': (3,),
            'rotation_axis': (3,),
        }
        for name, shape in shapes.items():
            a = np.array(getattr(self, name), dtype=np.float64).reshape(-1)
            if a.shape != shape:
                raise ValueError(f'SkillInstance.{name} has {a.size} values, expected {shape[0]}')
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        path = np.array(self.path, dtype=np.float64).reshape(-1, 3)
        path_t = np.array(self.path_t, dtype=np.float64).reshape(-1)
        if len(path) != len(path_t):
            raise ValueError(
                f'SkillInstance.path has {len(path)} points but path_t {len(path_t)} times'
            )
        path.flags.writeable = path_t.flags.writeable = False
        object.__setattr__(self, 'path', path)
        object.__setattr__(self, 'path_t', path_t)
        for name in SCALARS:
            object.__setattr__(self, name, float(getattr(self, name)))
        for name in (
            'window_id',
            'start_ns',
            'end_ns',
            'model_version',
            'grasp_start',
            'grasp_end',
        ):
            object.__setattr__(self, name, int(getattr(self, name)))
        object.__setattr__(self, 'corrected', bool(self.corrected))
        object.__setattr__(self, 'unknown', {str(k): str(v) for k, v in self.unknown.items()})

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SkillInstance):
            return NotImplemented
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray):
                if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
                    return False
            elif isinstance(a, float):
                if not (a == b or (math.isnan(a) and math.isnan(b))):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]

    @property
    def needs(self) -> tuple[str, ...]:
        """The parameters this instance's skill needs (`NEEDS`)."""
        return NEEDS.get(self.skill, ())

    def known(self, name: str) -> bool:
        """Whether parameter `name` was read (finite, a non-zero vector, a non-empty path)."""
        v = getattr(self, name)
        if name == 'path':
            return len(v) > 0
        if isinstance(v, np.ndarray):
            return bool(np.any(v != 0.0))
        return math.isfinite(v)
