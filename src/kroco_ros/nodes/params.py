"""Each node's ROS parameters: one frozen dataclass a node, whose fields are the names,
types and defaults, each in this one place (the segmenter's are messages/sensors.py
PARAMETERS and core/conditioning PARAMETERS, made from the core dataclasses the same way).

`declare(node, Params)` declares every field on the node, with its default (a tuple as a
ROS array), and returns the dataclass filled with what the node got: a `--ros-args -p`
or `--params-file` override where given. A value of another type than the field's (ROS
types a parameter by its default: `rate_hz:=250` is an integer, not a double) is a
ValueError naming the parameter, as are the dataclasses' own checks, so that
nodes/runner.py ends the process with one line (exit 2), not a traceback.

No rclpy at import: `kroco launch` reads defaults from here without loading ROS.
"""

from __future__ import annotations

import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from kroco_ros.core.skills import SKILLS
from kroco_ros.core.validation import parameter_defaults, shown

P = TypeVar('P')


@dataclass(frozen=True)
class ClassifierParams:
    """kroco-classifier (nodes/classifier.py)."""

    model_path: str = ''  # the model file; empty: the shipped default model
    retrain_on_corrections: bool = True  # retrain the model on each stored correction
    corrections_path: str = ''  # the store; empty: $XDG_DATA_HOME/kroco_ros/corrections.sqlite
    retrained_model_path: str = ''  # the retrained model; empty: model.npz beside the store
    window_cache_size: int = 200  # labelled windows remembered for corrections to name


@dataclass(frozen=True)
class DriverSceneParams:
    """kroco-driver's first parameter (nodes/driver.py): which of the two below follow."""

    scene: str = 'skills'  # 'ballbox': the ball-in-box task; anything else: teaching


@dataclass(frozen=True)
class TeachingDriverParams:
    """kroco-driver teaching the skills (scene 'skills', nodes/driver.py)."""

    rate_hz: float = 250.0  # sample rate of wrench, pose and gripper [Hz]
    joint_state_rate_hz: float = 50.0  # rate of joint_states [Hz]
    skills: tuple[str, ...] = SKILLS  # the skills demonstrated, in this order
    seed: int = 0  # the scripted teacher's (and the real-arm style's) random seed
    repeat: bool = False  # keep demonstrating the sequence
    frame_id: str = 'base'  # header.frame_id of the messages
    realtime: bool = True  # pace the simulation by the wall clock
    start_delay_s: float = 1.0  # before sample 0, for subscribers to discover us [s]
    wait_for_graph_s: float = 0.0  # first wait up to this for segmenter, classifier; 0: none
    exit_when_done: bool = False  # end the process once the demonstrations are done
    max_duration_s: float = 0.0  # stop after this much simulated time [s]; 0: no limit
    sensor_style: str = 'kroco'  # 'real_arm': publish as real drivers do (sim/teaching/real_arm.py)

    def __post_init__(self) -> None:
        if self.sensor_style not in ('kroco', 'real_arm'):
            raise ValueError(f"sensor_style {self.sensor_style!r}: choose 'kroco' or 'real_arm'")


@dataclass(frozen=True)
class BallBoxDriverParams:
    """kroco-driver in the ball-in-box task (scene 'ballbox', nodes/ballbox_driver.py)."""

    ball_start: tuple[float, ...] = (-0.8, -0.8)  # x, y as fractions of the free half-width
    seed: int = 0  # the scene's random seed (sensor noise)
    command_timeout_s: float = 0.1  # the arm stops when no command came for this long [s]
    max_duration_s: float = 60.0  # the run ends after this much simulated time [s]
    after_out_s: float = 0.5  # and this long after the ball left the box [s]
    frame_id: str = 'base'  # header.frame_id of the messages
    exit_when_done: bool = False  # end the process once the run has ended
    start_delay_s: float = 1.0  # before sample 0, for subscribers to discover us [s]

    def __post_init__(self) -> None:
        start = list(self.ball_start)
        if len(start) != 2 or not all(-1.0 <= v <= 1.0 for v in start):
            raise ValueError(f'ball_start must be two fractions in [-1, 1], not {start}')


@dataclass(frozen=True)
class PolicyParams:
    """kroco-policy (nodes/policy.py)."""

    model_path: str = ''  # the policy file (`kroco policy train`); needed
    tare: tuple[float, ...] = (0.0,)  # six numbers: the reading at rest with the payload alone
    input_timeout_s: float = 0.1  # command zero when no wrench came for this long [s]


def declare(node, cls: type[P]) -> P:
    """Declare every field of the parameter dataclass `cls` on `node` (a ROS node) and
    return `cls` with the values the node got; ValueError for a value of the wrong type
    or one that the dataclass refuses."""
    values = declare_table(node, parameter_defaults(cls()))
    hints = typing.get_type_hints(cls)
    return cls(
        **{
            k: tuple(v) if typing.get_origin(hints[k]) is tuple else v  # a ROS array
            for k, v in values.items()
        }
    )


def declare_table(node, table: Mapping[str, object]) -> dict[str, Any]:
    """Declare each parameter of `table` (name -> default) on `node`; the values it got.
    ValueError, naming the parameter and the type it needs, for a value of another type."""
    from rclpy.exceptions import InvalidParameterTypeException

    out: dict[str, Any] = {}
    for name, default in table.items():
        try:
            out[name] = node.declare_parameter(name, default).value
        except InvalidParameterTypeException:
            raise ValueError(
                f'parameter {name} must be {_kind(default)}, like its default {shown(default)}'
            ) from None
    return out


_KINDS = {
    bool: ('a boolean (true or false)', 'booleans'),
    int: ('an integer', 'integers'),
    float: ('a number with a decimal point', 'numbers with a decimal point'),
    str: ('a string', 'strings'),
}


def _kind(default: object) -> str:
    """What a message calls the ROS type of a parameter with this default."""
    if isinstance(default, list):
        return f'a list of {_KINDS[type(default[0])][1]}' if default else 'a list'
    return _KINDS[type(default)][0]
