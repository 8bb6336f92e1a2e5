"""What kroco-foxglove shows, message by message: JSON Schemas and the JSON of each.

Foxglove decodes JSON messages with a JSON Schema without any plugin; the names below
(`kroco.SkillLabel`, ...) are the schema names a client sees in the advertise message.
Times are `{"sec", "nsec"}` objects, as Foxglove's own schemas write a time, so its
panels take them for times. Contact windows are summarised (id, start, end, open, the
number of samples, the peak force): their samples are the wrench and pose already shown.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable

_TIME = {
    'type': 'object',
    'properties': {'sec': {'type': 'integer'}, 'nsec': {'type': 'integer'}},
}
_XYZ = {
    'type': 'object',
    'properties': {k: {'type': 'number'} for k in 'xyz'},
}


def _object(title: str, **fields) -> dict:
    return {'title': title, 'type': 'object', 'properties': fields}


_NUM = {'type': 'number'}
_INT = {'type': 'integer'}
_STR = {'type': 'string'}
_BOOL = {'type': 'boolean'}

#: schema name -> JSON Schema, for each JSON channel.
SCHEMAS: dict[str, dict] = {
    'kroco.Wrench': _object(
        'kroco.Wrench', timestamp=_TIME, frame_id=_STR, force=_XYZ, torque=_XYZ
    ),
    'kroco.Gripper': _object(
        'kroco.Gripper', timestamp=_TIME, width=_NUM, grasp_status=_INT, status=_STR
    ),
    'kroco.ContactWindow': _object(
        'kroco.ContactWindow',
        timestamp=_TIME,
        id=_INT,
        start=_TIME,
        end=_TIME,
        duration_s=_NUM,
        open=_BOOL,
        first_sample=_INT,
        samples=_INT,
        peak_force=_NUM,
    ),
    'kroco.SkillLabel': _object(
        'kroco.SkillLabel',
        timestamp=_TIME,
        window_id=_INT,
        start=_TIME,
        end=_TIME,
        skill=_STR,
        confidence=_NUM,
        unfamiliar=_BOOL,
        novelty=_NUM,
        provisional=_BOOL,
        progress=_NUM,
        model_version=_INT,
        probabilities={'type': 'object', 'additionalProperties': _NUM},
    ),
    'kroco.SkillCorrectionReceipt': _object(
        'kroco.SkillCorrectionReceipt',
        timestamp=_TIME,
        window_id=_INT,
        skill=_STR,
        teacher=_STR,
        withdraw=_BOOL,
        stored=_BOOL,
        confirmed=_BOOL,
        status=_STR,
        model_version=_INT,
        reason=_STR,
    ),
    'kroco.SkillInstance': _object(
        'kroco.SkillInstance',
        timestamp=_TIME,
        window_id=_INT,
        skill=_STR,
        corrected=_BOOL,
        model_version=_INT,
        start=_TIME,
        end=_TIME,
        force=_NUM,
        distance=_NUM,
        angle=_NUM,
        duration_s=_NUM,
        unknown={'type': 'array', 'items': _STR},
    ),
    # What a client publishes (the bridge's client channel `/skill_corrections`).
    'kroco.SkillCorrection': _object(
        'kroco.SkillCorrection',
        window_id=_INT,
        skill=_STR,
        teacher=_STR,
        withdraw=_BOOL,
        token=_STR,
    ),
}

_GRASP = {-2: 'unknown', -1: 'no_object', 0: 'moving', 1: 'holding'}
_RECEIPT = {0: 'refused', 1: 'stored', 2: 'in_model', 3: 'retrain_failed'}


def schema_bytes(name: str) -> bytes:
    return json.dumps(SCHEMAS[name]).encode()


def stamp(ns: int) -> dict:
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def _t(t) -> dict:
    return {'sec': int(t.sec), 'nsec': int(t.nanosec)}


def _num(x: float) -> float | None:
    """JSON has no NaN: an unknown number is null."""
    x = float(x)
    return x if math.isfinite(x) else None


def _xyz(v: Iterable[float]) -> dict:
    return dict(zip('xyz', map(_num, v), strict=True))


def wrench_json(ns: int, force, torque, frame: str) -> dict:
    return {
        'timestamp': stamp(ns),
        'frame_id': frame,
        'force': _xyz(force),
        'torque': _xyz(torque),
    }


def gripper_json(ns: int, width: float, status: int) -> dict:
    return {
        'timestamp': stamp(ns),
        'width': _num(width),
        'grasp_status': int(status),
        'status': _GRASP.get(int(status), str(status)),
    }


def window_json(m) -> dict:
    start_ns = m.start.sec * 10**9 + m.start.nanosec
    end_ns = m.end.sec * 10**9 + m.end.nanosec
    force = list(m.force)
    peak = max((math.hypot(*force[i : i + 3]) for i in range(0, len(force) - 2, 3)), default=0.0)
    return {
        'timestamp': _t(m.header.stamp),
        'id': int(m.id),
        'start': _t(m.start),
        'end': _t(m.end),
        'duration_s': (end_ns - start_ns) * 1e-9,
        'open': bool(m.open),
        'first_sample': int(m.first_sample),
        'samples': len(m.t),
        'peak_force': _num(peak),
    }


def label_json(m) -> dict:
    return {
        'timestamp': _t(m.header.stamp),
        'window_id': int(m.window_id),
        'start': _t(m.start),
        'end': _t(m.end),
        'skill': m.skill,
        'confidence': _num(m.confidence),
        'unfamiliar': bool(m.unfamiliar),
        'novelty': _num(m.novelty),
        'provisional': bool(m.provisional),
        'progress': _num(m.progress),
        'model_version': int(m.model_version),
        'probabilities': {s: _num(p) for s, p in zip(m.skills, m.probabilities, strict=False)},
    }


def receipt_json(m) -> dict:
    return {
        'timestamp': _t(m.header.stamp),
        'window_id': int(m.window_id),
        'skill': m.skill,
        'teacher': m.teacher,
        'withdraw': bool(m.withdraw),
        'stored': bool(m.stored),
        'confirmed': bool(m.confirmed),
        'status': _RECEIPT.get(int(m.status), str(m.status)),
        'model_version': int(m.model_version),
        'reason': m.reason,
    }


def instance_json(m) -> dict:
    return {
        'timestamp': _t(m.header.stamp),
        'window_id': int(m.window_id),
        'skill': m.skill,
        'corrected': bool(m.corrected),
        'model_version': int(m.model_version),
        'start': _t(m.start),
        'end': _t(m.end),
        'force': _num(m.force),
        'distance': _num(m.distance),
        'angle': _num(m.angle),
        'duration_s': _num(m.duration_s),
        'unknown': list(m.unknown),
    }


class CorrectionError(ValueError):
    """A client's correction message that is not one (the reason)."""


def parse_correction(data: bytes, token: str) -> tuple[int, str, str, bool]:
    """A client's correction JSON -> (window_id, skill, teacher, withdraw). With a token
    set, the message's `token` field must equal it. CorrectionError says why not."""
    try:
        doc = json.loads(data)
    except (UnicodeDecodeError, ValueError) as e:
        raise CorrectionError(f'not JSON ({e})') from None
    if not isinstance(doc, dict):
        raise CorrectionError('not a JSON object')
    if token and doc.get('token') != token:
        raise CorrectionError('no token or a wrong one (the bridge is served with a token)')
    window_id, skill = doc.get('window_id'), doc.get('skill', '')
    teacher, withdraw = doc.get('teacher', ''), doc.get('withdraw', False)
    if isinstance(window_id, bool) or not isinstance(window_id, int) or window_id < 0:
        raise CorrectionError(f'window_id must be a whole number >= 0, not {window_id!r}')
    if window_id >= 2**32:
        raise CorrectionError(f'window_id {window_id} is out of range')
    if not isinstance(skill, str) or not isinstance(teacher, str):
        raise CorrectionError('skill and teacher must be strings')
    if not isinstance(withdraw, bool):
        raise CorrectionError('withdraw must be true or false')
    if not withdraw and not skill:
        raise CorrectionError('no skill (and not a withdrawal)')
    return window_id, skill, teacher, withdraw
