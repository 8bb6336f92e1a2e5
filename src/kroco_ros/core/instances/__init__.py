"""Skill instances: what defines one recognised skill, read from its contact window, for
doing it again (docs/skills.md). Pure numpy; the message conversions are in
kroco_ros.messages.instances."""

from .extract import extract
from .instance import NEEDS, PARAMETERS, SkillInstance
from .yaml_form import (
    InstanceFileError,
    from_yaml_dict,
    read_instances,
    to_yaml_dict,
    write_instances,
)

__all__ = [
    'NEEDS',
    'PARAMETERS',
    'InstanceFileError',
    'SkillInstance',
    'extract',
    'from_yaml_dict',
    'read_instances',
    'to_yaml_dict',
    'write_instances',
]
