"""Skill instances: what defines one recognised skill, read from its contact window, for
doing it again (docs/skills.md). Pure numpy; the message conversions are in
kroco_ros.messages.instances."""

from .extract import extract
from .instance import NEEDS, PARAMETERS, SkillInstance

__all__ = ['NEEDS', 'PARAMETERS', 'SkillInstance', 'extract']
