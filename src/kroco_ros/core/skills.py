"""The eight contact skills of the paper (its Sec. III-A), in KROCO class order."""

from __future__ import annotations

import numpy as np

#: Skill ids; the index is the KROCO class id (docs/contract.md, "Skills").
SKILLS: tuple[str, ...] = (
    'touch',
    'press',
    'press_and_slide',
    'contour',
    'insert',
    'hand_over',
    'turn',
    'push',
)

#: KROCO's label_string for each skill id (they contain spaces and a hyphen).
KROCO_LABEL_STRINGS: dict[str, str] = {
    'touch': 'touch',
    'press': 'press',
    'press_and_slide': 'press and slide',
    'contour': 'contour',
    'insert': 'insert',
    'hand_over': 'hand-over',
    'turn': 'turn',
    'push': 'push',
}

_FROM_LABEL_STRING = {v: k for k, v in KROCO_LABEL_STRINGS.items()}


#: No skill name (id or KROCO label string) is longer; a sender's longer string is
#: refused without reading it further, and never echoed whole.
MAX_SKILL_NAME = 64


def shown(text: str, limit: int = MAX_SKILL_NAME) -> str:
    """`text` as a message may repeat it: whole when short, else its start and length."""
    return text if len(text) <= limit else f'{text[: limit // 2]}... ({len(text)} characters)'


class UnknownSkillError(ValueError):
    """A skill name that is not one of the eight."""

    def __init__(self, name: object):
        what = repr(shown(name)) if isinstance(name, str) else repr(name)
        super().__init__(f'unknown skill {what}; valid skills: {", ".join(SKILLS)}')
        self.name = shown(name) if isinstance(name, str) else name


def skill_id(name: str | int | np.integer) -> str:
    """Normalise a skill given as id, KROCO label string or class index to its id.

    A class index is any integer, numpy's too (np.int64 from an argmax, np.int8 from a
    stored array); a bool is not an index."""
    if isinstance(name, (int, np.integer)) and not isinstance(name, bool):
        if 0 <= name < len(SKILLS):
            return SKILLS[int(name)]
        raise UnknownSkillError(int(name))
    if isinstance(name, str) and len(name) > 4 * MAX_SKILL_NAME:  # even with white space
        raise UnknownSkillError(name)
    text = str(name).strip()
    if text in SKILLS:
        return text
    if text in _FROM_LABEL_STRING:
        return _FROM_LABEL_STRING[text]
    lowered = text.lower().replace('-', '_').replace(' ', '_')
    if lowered in SKILLS:
        return lowered
    raise UnknownSkillError(name)
