"""The segmenter's sensor inputs, one place for the live node and `kroco label`.

Which topics carry the wrench, the pose and the gripper, what the gripper source is
(`kroco_msgs/GripperState`, the fingers' `sensor_msgs/JointState`, or none), which frame
the wrench is in, and the QoS of the subscriptions: ROS parameters of the segmenter node
(config/kroco.yaml, a profile in config/profiles/, docs/real_arms.md). `SensorInput`
decodes each message's CDR bytes and feeds `core.recognition.stream.StreamSegmenter`, so a live run
and an offline labelling of its recording do exactly the same thing. No rclpy here
(JointState decoding imports rclpy's deserialiser lazily).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from kroco_ros.core.conditioning import PARAMETERS as CONDITIONING
from kroco_ros.core.gripper import FingerGripper, FingerParams
from kroco_ros.core.parameters import (
    FRAME_ID,
    Allowed,
    OneOf,
    Text,
    TopicName,
    allowed_text,
    check_table,
)
from kroco_ros.core.recognition.join import JoinParams
from kroco_ros.core.recognition.segmentation import SegmentationParams
from kroco_ros.core.recognition.stream import Conditioner, StreamSegmenter
from kroco_ros.core.validation import parameter_defaults, typed_record

from .convert import decode_gripper, decode_joint_state, decode_pose, decode_wrench_frame
from .topics import CONTRACT_TOPICS, GRIPPER, JOINT_STATES, POSE, WRENCH

GRIPPER_SOURCES = ('gripper_state', 'joint_states', 'none')
QOS_CHOICES = ('reliable', 'best_effort')


#: The segmenter node's parameters with their defaults (today's behaviour: our driver's
#: topics, base-frame wrench, GripperState, reliable). Those of the segmentation, the
#: join and the fingers are the core dataclasses' fields, with their defaults: each
#: default has its one place there.
PARAMETERS: dict[str, object] = {
    **parameter_defaults(SegmentationParams()),
    # JoinParams.gripper follows from gripper_source (none: no gripper).
    **parameter_defaults(JoinParams(), skip=('gripper',)),
    **parameter_defaults(FingerParams(), prefix='gripper_'),
    'frame_id': 'base',
    'wrench_topic': WRENCH,
    'pose_topic': POSE,
    'gripper_topic': GRIPPER,
    'gripper_source': 'gripper_state',
    'sensor_qos': 'reliable',
    'wrench_source_warning': '',  # a profile's caveat about its wrench, logged at start
}
#: What those of PARAMETERS that are no core dataclass's field may be (the others: the
#: dataclasses' ALLOWED tables).
ALLOWED: dict[str, Allowed] = {
    'frame_id': FRAME_ID,
    'wrench_topic': TopicName(),
    'pose_topic': TopicName(),
    'gripper_topic': TopicName(),
    'gripper_source': OneOf(GRIPPER_SOURCES),
    'sensor_qos': OneOf(QOS_CHOICES),
    'wrench_source_warning': Text(2000),
}


def parameter_constraints() -> dict[str, str]:
    """What each of PARAMETERS allows (core/parameters.py), for the node's descriptors."""
    out = {
        **allowed_text(SegmentationParams),
        **allowed_text(JoinParams),
        **allowed_text(FingerParams),
        **{name: rule.what for name, rule in ALLOWED.items()},
    }
    return {name: out[name] for name in PARAMETERS}


_TYPES = {  # by part and gripper source
    'wrench': CONTRACT_TOPICS[WRENCH],
    'pose': CONTRACT_TOPICS[POSE],
    'gripper_state': CONTRACT_TOPICS[GRIPPER],
    'joint_states': CONTRACT_TOPICS[JOINT_STATES],
}


class ProfileError(ValueError):
    """A parameter value or profile file that cannot be used."""


@dataclass(frozen=True)
class SensorConfig:
    segmentation: SegmentationParams
    join: JoinParams
    fingers: FingerParams
    topics: dict[str, str]  # part ('wrench', 'pose', 'gripper') -> topic name
    gripper_source: str
    qos: str
    frame_id: str
    warning: str = ''  # the profile's caveat about its wrench source ('' none)

    @classmethod
    def from_parameters(cls, values: dict) -> SensorConfig:
        """From parameter values (missing ones take the defaults); ProfileError if bad."""
        # The signal conditioning's parameters live beside these (core/conditioning/).
        unknown = sorted(set(values) - set(PARAMETERS) - set(CONDITIONING))
        if unknown:
            raise ProfileError(f'unknown segmenter parameter {", ".join(unknown)}')
        v = {**PARAMETERS, **values}
        try:
            check_table(v, ALLOWED)
            source = v['gripper_source']
            segmentation = typed_record(SegmentationParams, v)
            join = typed_record(JoinParams, v, gripper=source != 'none')
            # The finger parameters are the gripper_* ones: gripper_joints -> joints, ...
            fingers = typed_record(
                FingerParams, {k.removeprefix('gripper_'): x for k, x in v.items()}
            )
        except (TypeError, ValueError) as e:
            raise ProfileError(str(e)) from None
        topics = {'wrench': v['wrench_topic'], 'pose': v['pose_topic']}
        if source != 'none':
            topics['gripper'] = v['gripper_topic']
        return cls(
            segmentation,
            join,
            fingers,
            topics,
            source,
            v['sensor_qos'],
            v['frame_id'],
            ' '.join(v['wrench_source_warning'].split()),
        )

    def msgtype(self, part: str) -> str:
        return _TYPES[self.gripper_source if part == 'gripper' else part]


def load_profile(path: Path | str, node: str = 'kroco_segmenter') -> dict:
    """The `node`'s ros__parameters of a ROS 2 parameter file (a profile)."""
    import yaml

    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as e:
        raise ProfileError(f'{path}: {e}'.replace('\n', ' ')) from None
    section = (doc or {}).get(node, {}) if isinstance(doc, dict) else None
    params = section.get('ros__parameters', {}) if isinstance(section, dict) else None
    if not isinstance(params, dict):
        raise ProfileError(f'{path}: no {node}: ros__parameters section')
    return params


def profile_path(name_or_path: str) -> Path:
    """`franka`, `ur`, `sim` ... -> config/profiles/<name>.yaml; a path stays a path."""
    p = Path(name_or_path)
    if p.suffix in ('.yaml', '.yml') or '/' in name_or_path:
        if not p.is_file():
            raise ProfileError(f'profile {name_or_path}: no such file')
        return p
    d = profiles_dir()
    found = d / f'{name_or_path}.yaml'
    if not found.is_file():
        names = sorted(f.stem for f in d.glob('*.yaml'))
        raise ProfileError(f'no profile {name_or_path!r} (choose from {", ".join(names)})')
    return found


def profiles_dir() -> Path:
    here = Path(__file__).resolve().parents[3] / 'config' / 'profiles'
    if here.is_dir():
        return here
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory('kroco_ros')) / 'config' / 'profiles'


class SensorInput:
    """Decode the sensor topics' CDR bytes and join them into contact windows."""

    def __init__(
        self,
        config: SensorConfig,
        epoch_ns: int | None = None,
        conditioner: Conditioner | None = None,
        arrival_clock: Callable[[], int] | None = None,
    ):
        self.config = config
        self.stream = StreamSegmenter(
            config.segmentation,
            epoch_ns=epoch_ns,
            conditioner=conditioner,
            join=config.join,
            arrival_clock=arrival_clock,
        )
        self.fingers = FingerGripper(config.fingers)
        self._add = {
            'wrench': self._wrench,
            'pose': self._pose,
            'gripper': self._joints if config.gripper_source == 'joint_states' else self._gripper,
        }

    def handle(self, part: str, buf: bytes) -> list:
        """Windows closed by this message. Raises ValueError (or struct.error) for a
        message that cannot be decoded: the caller warns and goes on."""
        return self._add[part](buf)

    def _wrench(self, buf):
        ns, f, m, frame = decode_wrench_frame(buf)
        return self.stream.add_wrench(ns, f, m, frame_id=frame)

    def _pose(self, buf):
        return self.stream.add_pose(*decode_pose(buf))

    def _gripper(self, buf):
        return self.stream.add_gripper(*decode_gripper(buf))

    def _joints(self, buf):
        ns, names, positions, efforts = decode_joint_state(buf)
        width, status = self.fingers.update(ns, names, positions, efforts)
        return self.stream.add_gripper(ns, width, status)
