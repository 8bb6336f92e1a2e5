"""Each node's ROS parameters: one frozen dataclass a node, whose fields are the names,
types and defaults, each in this one place, with what each may be in its `ALLOWED` table
(core/parameters.py). The segmenter's are messages/sensors.py PARAMETERS and
core/conditioning PARAMETERS, made from the core dataclasses the same way.

`declare(node, Params)` (nodes/declare.py, the ROS side; imported here for the nodes)
declares every field on the node, with its default (a tuple as a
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

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import ClassVar

from kroco_ros.core.execution.controllers import ExecutionLimits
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
)
from kroco_ros.core.skills import SKILLS
from kroco_ros.core.validation import parameter_defaults
from kroco_ros.nodes.declare import (  # the nodes and tests import them from here
    READ_AT_START,
    build,
    declare,
    declare_checked,
    declare_table,
    kind_of_default,
    refuse_changes,
)

__all__ = [
    'READ_AT_START',
    'build',
    'declare',
    'declare_checked',
    'declare_table',
    'kind_of_default',
    'refuse_changes',
]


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
    # Teacher none: the environment changed from where a program was taught (as `kroco
    # execute --move ...`, sim/teaching/execute.py SceneChange), for `kroco launch --execute`.
    environment_offset: tuple[float, ...] = (0.0, 0.0, 0.0)  # every body moved by x y z [m]
    environment_yaw_deg: float = 0.0  # and turned about the vertical through the work point
    environment_tilt_deg: float = 0.0  # and tilted about the x axis through it [deg]
    environment_friction: float = 0.0  # every body's friction coefficient; 0: the scene's
    environment_stiffness: float = 0.0  # every body's contact stiffness [N/m]; 0: the scene's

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
        # Moved within the table's reach, turned any way, tilted so that it still stands.
        'environment_offset': Items(Number(lo=-0.2, hi=0.2), 3, 3),
        'environment_yaw_deg': Number(lo=-180, hi=180),
        'environment_tilt_deg': Number(lo=-30, hi=30),
        'environment_friction': Number(lo=0, hi=10),
        'environment_stiffness': Number(lo=0, hi=1e7),
    }

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class BallBoxDriverParams:
    """kroco-driver in the ball-in-box task (scene 'ballbox', nodes/ballbox_driver.py)."""

    ball_start: tuple[float, ...] = (-0.8, -0.8)  # x, y as fractions of the free half-width
    task: str = ''  # 'corner' or 'walls' (docs/policy.md); empty: sim/ballbox.yaml's
    hole_wall: int = 0  # walls: the wall with the hole, 0 +x, 1 +y, 2 -x, 3 -y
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
        'task': OneOf(('', 'corner', 'walls')),
        'hole_wall': Integer(0, 3),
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


_LIMITS = ExecutionLimits()


@dataclass(frozen=True)
class ExecutorParams:
    """kroco-executor (nodes/executor.py): a task program against the driver's command
    interface. The limits' defaults are core/execution ExecutionLimits' (docs/execution.md)."""

    program_path: str = ''  # the task program (`kroco instances --program`); needed
    frame_id: str = 'base'  # wrench and pose must be in it (empty passes); commands go in it
    input_timeout_s: float = 0.1  # hold with no wrench when no wrench or pose came this long [s]
    exit_when_done: bool = True  # end the process with the program: 0 done, 1 failed or aborted
    realtime: bool = True  # spin at SCHED_FIFO priority where allowed (as the driver's thread)
    max_force_n: float = _LIMITS.max_force_n  # any measured force above this fails at once [N]
    force_margin: float = _LIMITS.force_margin  # a skill's force above this x set-point + 3 N fails
    max_speed: float = _LIMITS.max_speed  # free moves, retreats; a taught path slowed to it [m/s]
    approach_speed: float = _LIMITS.approach_speed  # the force skills' guarded approach [m/s]
    touch_speed: float = _LIMITS.touch_speed  # a touch's guarded approach [m/s]
    contact_n: float = _LIMITS.contact_n  # contact: the force against the approach above this [N]
    search_m: float = _LIMITS.search_m  # a guarded approach finding no contact this far fails [m]
    default_time_limit_s: float = _LIMITS.default_time_limit_s  # a skill's if its instance has none

    # Forces within what the driver may exert (its max_force_n is at most 200), speeds a
    # Panda reaches (1.7 m/s; approaches slow enough to stop), times up to an hour.
    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'program_path': PATH,
        'frame_id': FRAME_ID,
        'input_timeout_s': Number(lo=0.001, hi=10),
        'max_force_n': Number(above=0, hi=200),
        'force_margin': Number(lo=1, hi=10),
        'max_speed': Number(above=0, hi=1),
        'approach_speed': Number(above=0, hi=0.1),
        'touch_speed': Number(above=0, hi=0.1),
        'contact_n': Number(above=0, hi=50),
        'search_m': Number(above=0, hi=1),
        'default_time_limit_s': Number(above=0, hi=3600),
    }

    def __post_init__(self) -> None:
        check_fields(self)

    def limits(self) -> ExecutionLimits:
        """The runner's limits: these, the rest ExecutionLimits' defaults."""
        names = {f.name for f in fields(ExecutionLimits)}
        return replace(_LIMITS, **{k: getattr(self, k) for k in self.ALLOWED if k in names})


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
        'kroco_executor': (ExecutorParams,),
        'kroco_driver': (
            DriverSceneParams,
            BallBoxDriverParams if values.get('scene') == 'ballbox' else TeachingDriverParams,
        ),
    }
    return [
        (parameter_defaults(cls()), lambda v, cls=cls: build(cls, v), allowed_text(cls))
        for cls in classes.get(node, ())
    ]
