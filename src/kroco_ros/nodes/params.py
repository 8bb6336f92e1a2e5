"""Each node's ROS parameters: one frozen dataclass a node, whose fields are the names,
types and defaults, each in this one place, with what each may be in its `ALLOWED` table
(core/parameters.py). The segmenter's are messages/sensors.py PARAMETERS and
core/conditioning PARAMETERS, made from the core dataclasses the same way.

`declare(node, Params)` declares every field on the node, with its default (a tuple as a
ROS array) and what it allows (the descriptor's additional_constraints, `ros2 param
describe`), and returns the dataclass filled with what the node got: a `--ros-args -p`
or `--params-file` override where given. A value of another type than the field's (ROS
types a parameter by its default: `rate_hz:=250` is an integer, not a double) is a
ValueError naming the parameter, as is a value out of its range, so that nodes/runner.py
ends the process with one line (exit 2), not a traceback:

    kroco-classifier: error: parameter window_cache_size = -5: must be an integer from 1 to 100000

While the node runs, a parameter set through its SetParameters service is checked the same
way (`refuse_changes`): a bad value is refused with that line as the reason, and a good
one too, since the nodes read their parameters once, at start-up ('read at start-up;
restart the node to change it'): the node goes on with the value it has.

`node_tables(node_name)` lists each node's tables with the checks its start-up runs on
them; nodes/param_files.py runs those on a parameter file, without ROS (`kroco launch`).

No rclpy at import: `kroco launch` reads defaults from here without loading ROS.
"""

from __future__ import annotations

import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

from kroco_ros.core.parameters import (
    FRAME_ID,
    PATH,
    SEED,
    Allowed,
    Integer,
    Items,
    Number,
    OneOf,
    SkillName,
    allowed_text,
    check_fields,
    shown_value,
)
from kroco_ros.core.skills import SKILLS
from kroco_ros.core.validation import parameter_defaults

P = TypeVar('P')


@dataclass(frozen=True)
class ClassifierParams:
    """kroco-classifier (nodes/classifier.py)."""

    model_path: str = ''  # the model file; empty: the shipped default model
    retrain_on_corrections: bool = True  # retrain the model on each stored correction
    corrections_path: str = ''  # the store; empty: $XDG_DATA_HOME/kroco_ros/corrections.sqlite
    retrained_model_path: str = ''  # the retrained model; empty: model.npz beside the store
    window_cache_size: int = 200  # labelled windows remembered for corrections to name
    publish_instances: bool = True  # a skill_instances message after each final label

    # A window is some 0.35 MB (3 s at 1 kHz): 100000 of them are 35 GB, the most a
    # machine may hold; at least one, or no correction could name a window.
    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'model_path': PATH,
        'corrections_path': PATH,
        'retrained_model_path': PATH,
        'window_cache_size': Integer(1, 100_000),
    }

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class DriverSceneParams:
    """kroco-driver's first parameter (nodes/driver.py): which of the two below follow."""

    scene: str = 'skills'  # 'skills': teaching the skills; 'ballbox': the ball-in-box task

    ALLOWED: ClassVar[dict[str, Allowed]] = {'scene': OneOf(('skills', 'ballbox'))}

    def __post_init__(self) -> None:
        check_fields(self)


#: The environments a commanded arm (teacher none) may be in: sim/scenes.yaml's whose
#: bodies stand still unless touched (no palm a plan moves, no spindle a key couples, no
#: lever, no wall the start pose would be in), and the tools of sim/tools.yaml
#: (tests/sim/test_commanded.py keeps both so). A hole is sized to the tool the session
#: holds; the valve's handle turns on its spindle when grasped; `person` has no body (its
#: pull is a force by script, sim/teaching/execute_plans.py Person).
COMMANDED_ENVIRONMENTS = (
    *('table', 'block', 'foam_pad', 'surface_wood', 'surface_rubber', 'surface_steel'),
    *('surface_ptfe', 'wooden_form', 'box_edges', 'round_post', 'free_form', 'loose_box'),
    *('heavy_box', 'can', 'box_on_ptfe', 'box_on_rubber'),
    *('peg_hole', 'round_hole', 'valve', 'person'),
)
TOOLS = ('gripper', 'bar', 'cylinder', 'plug')
#: The command interface's limits (core/commanding.py CommandLimits): a step of a metre or
#: a half turn at most (beyond, no limit at all), forces and moments a Panda can exert
#: (its payload is 3 kg; 87 Nm joints), watchdogs from 1 ms to 10 s like the others.
COMMAND_LIMITS: dict[str, Allowed] = {
    'max_target_step_m': Number(above=0, hi=1),
    'max_target_step_rad': Number(above=0, hi=3.15),
    'max_force_n': Number(lo=0, hi=200),
    'max_torque_nm': Number(lo=0, hi=50),
    'command_timeout_s': Number(lo=0.001, hi=10),
    'abort_hold_s': Number(lo=0, hi=3600),
}


@dataclass(frozen=True)
class TeachingDriverParams:
    """kroco-driver teaching the skills (scene 'skills', nodes/driver.py), or with teacher
    'none' the arm in one scene following the command interface (docs/contract.md
    "Commanding the arm", sim/teaching/commanded.py)."""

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
    teacher: str = 'scripted'  # 'none': the arm follows the command interface instead
    environment: str = 'table'  # teacher none: the scene (sim/scenes.yaml); skills: unused
    tool: str = 'gripper'  # teacher none: the tool in the hand (sim/tools.yaml)
    max_target_step_m: float = 0.05  # a target_frame farther from the tool is moved this close [m]
    max_target_step_rad: float = 0.3  # the same for its orientation [rad]
    max_force_n: float = 40.0  # target_wrench's force is limited to this [N]
    max_torque_nm: float = 4.0  # and its moment to this [Nm]
    command_timeout_s: float = 0.1  # target_wrench falls to zero when none came for this long [s]
    abort_hold_s: float = 0.5  # after an abort, every command is ignored for this long [s]

    # The teaching session's rates (sim/teaching/session.py: 50 to 1000 Hz; joint states
    # come with a sample, so at most as often); waits up to an hour (time.sleep takes no
    # more than a finite number).
    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'rate_hz': Number(lo=50, hi=1000),
        'joint_state_rate_hz': Number(above=0, hi=1000),
        'skills': Items(SkillName(), 1, 1000),
        'seed': SEED,
        'frame_id': FRAME_ID,
        'start_delay_s': Number(lo=0, hi=3600),
        'wait_for_graph_s': Number(lo=0, hi=3600),
        'max_duration_s': Number(lo=0),
        'sensor_style': OneOf(('kroco', 'real_arm')),
        'teacher': OneOf(('scripted', 'none')),
        'environment': OneOf(COMMANDED_ENVIRONMENTS),
        'tool': OneOf(TOOLS),
        **COMMAND_LIMITS,
    }

    def __post_init__(self) -> None:
        check_fields(self)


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
    # The run's clock starts once something commands the arm (a policy, teleoperation).
    wait_for_graph_s: float = 10.0  # waiting for it at most this long [s]; 0: no wait
    max_target_step_rad: float = 0.3  # a target_frame turned farther is turned this far [rad]
    abort_hold_s: float = 0.5  # after an abort, every command is ignored for this long [s]

    # A command timeout is a watchdog: from a millisecond (the scene steps at 1 kHz or
    # slower) to 10 s (beyond, the arm would run on long after its commands stopped).
    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'ball_start': Items(Number(lo=-1, hi=1), 2, 2),
        'seed': SEED,
        'command_timeout_s': Number(lo=0.001, hi=10),
        'max_duration_s': Number(above=0),
        'after_out_s': Number(lo=0),
        'frame_id': FRAME_ID,
        'start_delay_s': Number(lo=0, hi=3600),
        'wait_for_graph_s': Number(lo=0, hi=3600),
        'max_target_step_rad': COMMAND_LIMITS['max_target_step_rad'],
        'abort_hold_s': COMMAND_LIMITS['abort_hold_s'],
    }

    def __post_init__(self) -> None:
        check_fields(self)


class _Tare(Allowed):
    """Six numbers, the reading at rest (forces and torques within what a wrist sensor
    measures, core/recognition/join.py MAX_FORCE_N, MAX_TORQUE_NM), or the default [0.0]."""

    FORCE, TORQUE = Number(lo=-10_000, hi=10_000), Number(lo=-1_000, hi=1_000)

    @property
    def what(self) -> str:
        return (
            'six numbers, the reading at rest (forces within +-10000 N, torques within '
            '+-1000 Nm), or [0.0] for none'
        )

    def accepts(self, v: object) -> bool:
        if not isinstance(v, (list, tuple)):
            return False
        if len(v) == 1:
            return self.FORCE.accepts(v[0]) and v[0] == 0
        return len(v) == 6 and all(
            (self.FORCE if i < 3 else self.TORQUE).accepts(x) for i, x in enumerate(v)
        )


@dataclass(frozen=True)
class PolicyParams:
    """kroco-policy (nodes/policy.py)."""

    model_path: str = ''  # the policy file (`kroco policy train`); needed
    tare: tuple[float, ...] = (0.0,)  # six numbers: the reading at rest with the payload alone
    input_timeout_s: float = 0.1  # command zero when no wrench came for this long [s]

    # The input timeout is a watchdog (its timer runs at half of it): 1 ms to 10 s.
    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'model_path': PATH,
        'tare': _Tare(),
        'input_timeout_s': Number(lo=0.001, hi=10),
    }

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class ConditionerParams:
    """kroco-conditioner (nodes/conditioner.py); beside these, the segmenter's conditioning
    parameters (core/conditioning PARAMETERS), or a policy model's conditioning."""

    # With a policy file, the conditioning is its PolicyRunner's (payload with inertia, low-pass).
    policy_model_path: str = ''  # the policy file (`kroco policy train`); empty: the table's
    tare: tuple[float, ...] = (0.0,)  # with a policy model: as kroco-policy's `tare`
    frame_id: str = 'base'  # the frame the wrench must be in (an empty frame_id passes)

    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'policy_model_path': PATH,
        'tare': _Tare(),
        'frame_id': FRAME_ID,
    }

    def __post_init__(self) -> None:
        check_fields(self)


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


def segmenter_tables():
    """The segmenter's two tables, (defaults, make, what each allows): its sensors'
    (messages/sensors.py) and the signal conditioning's (core/conditioning)."""
    from kroco_ros.messages import sensors

    return [
        (sensors.PARAMETERS, sensors.SensorConfig.from_parameters, sensors.parameter_constraints()),
        conditioning_table(),
    ]


def conditioning_table():
    """The signal conditioning's table (core/conditioning), the segmenter's and the
    conditioner's alike: (defaults, make, what each allows)."""
    from kroco_ros.core.conditioning import ALLOWED, PARAMETERS, conditioning_params

    return (
        PARAMETERS,
        lambda v: conditioning_params(**v),
        {name: rule.what for name, rule in ALLOWED.items()},
    )


def conditioner_tables():
    """The conditioner's two tables: its own (ConditionerParams) and the conditioning's."""
    own = (
        parameter_defaults(ConditionerParams()),
        lambda v: build(ConditionerParams, v),
        allowed_text(ConditionerParams),
    )
    return [own, conditioning_table()]


def node_tables(node: str, values: Mapping[str, object]):
    """(defaults, make, what each allows) of each parameter table the node `node` (its
    ROS name) declares, in its order; the driver's second follows the scene in `values`.
    Unknown nodes have none."""
    if node == 'kroco_segmenter':
        return segmenter_tables()
    if node == 'kroco_conditioner':
        return conditioner_tables()
    classes: dict[str, tuple[type, ...]] = {
        'kroco_classifier': (ClassifierParams,),
        'kroco_policy': (PolicyParams,),
        'kroco_driver': (
            DriverSceneParams,
            BallBoxDriverParams if values.get('scene') == 'ballbox' else TeachingDriverParams,
        ),
    }
    return [
        (parameter_defaults(cls()), lambda v, cls=cls: build(cls, v), allowed_text(cls))
        for cls in classes.get(node, ())
    ]
