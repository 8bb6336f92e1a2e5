"""Segment and label a recording without a ROS graph (`kroco label`).

The same code as the live graph, in the same order: the sensor messages' CDR bytes go in
log-time order through the segmenter node's own sensor inputs (kroco_ros.messages.sensors:
the same profile, decoders and `core.recognition.stream.StreamSegmenter` join as the node),
every closed window goes through the ContactWindow conversion both ways (as between the
nodes) and then to `core.recognition.classifier.SkillClassifier.label` (the classifier node's core). So a live run, a
replay of its recording and this give the same windows, labels and confidences.

Windows are numbered 1, 2, ... in order here; the live segmenter's ids come from a clock,
so live and offline windows are matched by their times, not ids.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

from kroco_ros.core.conditioning import Conditioner, ConditioningParams
from kroco_ros.core.recognition.scoring import Annotation, Interval, most_overlapping
from kroco_ros.core.recognition.segmentation import SegmentationParams
from kroco_ros.core.samples import Samples
from kroco_ros.messages.sensors import SensorConfig, SensorInput
from kroco_ros.messages.topics import ANNOTATIONS, CONTACT_WINDOWS, SKILL_LABELS

from .errors import BagContentError
from .reader import BagReader


@dataclass
class LabelledWindow:
    id: int  # 1, 2, ... in order (offline numbering)
    start: float  # [s] absolute (header stamps of the first/last sample)
    end: float
    samples: int
    skill: str = ''
    confidence: float = float('nan')
    novelty: float = float('nan')  # SkillModel.novelty: above 1 unfamiliar
    unfamiliar: bool = False
    truth: str = ''  # annotated skill overlapping the window most ('' if none)
    live_id: int | None = None  # the recorded contact_windows/skill_labels match, if any
    live_skill: str = ''

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class OfflineResult:
    windows: list[LabelledWindow]
    segments: list[Samples]  # the windows' samples, same order
    annotations: list[Annotation]
    warnings: list[str]
    samples: int  # complete sensor samples segmented
    recorded_windows: list[tuple[int, float, float]]  # (id, start, end) live, if in bag
    recorded_labels: dict[int, tuple[str, float]]  # live window id -> (skill, conf)


def _topic(ns: str, name: str) -> str:
    ns = ns.strip('/')
    return f'/{ns}/{name}' if ns else f'/{name}'


def resolve_topic(ns: str, name: str) -> str:
    """A topic name as a node in namespace `ns` resolves it (absolute names stay)."""
    return name if name.startswith('/') else _topic(ns, name)


def sensor_topics(config: SensorConfig, namespace: str = '') -> dict[str, str]:
    """Bag topic -> sensor part ('wrench', 'pose', 'gripper') for this configuration."""
    return {resolve_topic(namespace, t): part for part, t in config.topics.items()}


def segment_bag(
    reader: BagReader,
    params: SegmentationParams | None = None,
    namespace: str = '',
    config: SensorConfig | None = None,
    conditioning: ConditioningParams | None = None,
) -> tuple[list[Samples], list[str], int]:
    """Contact windows of a recording's sensor stream, exactly as the classifier node gets
    them from the segmenter node: (windows with absolute times [s], warnings, samples).
    `config` is the segmenter's sensor configuration (default: our driver's topics);
    `params`, if given, replaces its segmentation parameters; `conditioning`, the
    segmenter's signal conditioning (None: none, as by default)."""
    from kroco_ros.messages.convert import msg_to_window, window_to_msg

    config = _config(config, params)
    names = sensor_topics(config, namespace)
    for topic, part in names.items():
        t = reader.info.topic(topic)
        if t is not None and t.msgtype != config.msgtype(part):
            raise BagContentError(
                f'{reader.path}: {part} topic {topic} has type {t.msgtype}, the profile '
                f'expects {config.msgtype(part)} (gripper_source {config.gripper_source})'
            )
    # As the node: times counted from the first stamp seen (float64 keeps them exact).
    cond = Conditioner(conditioning) if conditioning is not None and conditioning.active else None
    sensors = SensorInput(config, epoch_ns=None, conditioner=cond)
    seg = sensors.stream
    windows: list[Samples] = []
    warnings: list[str] = []
    for topic, _t, data in reader.messages(names):
        try:
            windows.extend(sensors.handle(names[topic], data))
        except Exception as e:  # as the node: one message dropped, the rest goes on
            warnings.append(f'{names[topic]} message on {topic} dropped: {e}')
    windows.extend(seg.flush())
    warnings.extend(seg.warnings())
    if cond is not None:
        warnings.extend(cond.warnings())
    # Through the ContactWindow message and back, as the classifier reads it: the same
    # float64 rounding of sample times, so the same features and probabilities.
    epoch_ns = seg.epoch_ns or 0  # None only before the first sample, so with no window
    windows = [
        msg_to_window(window_to_msg(w, k, config.frame_id, epoch_ns)) for k, w in enumerate(windows)
    ]
    return windows, warnings, seg.samples


def _config(config: SensorConfig | None, params: SegmentationParams | None) -> SensorConfig:
    config = config or SensorConfig.from_parameters({})
    return config if params is None else replace(config, segmentation=params)


def read_annotations(reader: BagReader, namespace: str = '') -> list[Annotation]:
    out = []
    for _tp, _t, data in reader.messages([_topic(namespace, ANNOTATIONS)]):
        m = reader.deserialize(data, 'kroco_msgs/msg/SkillAnnotation')
        out.append(
            Annotation(int(m.demo_id), m.skill, _sec(m.start), _sec(m.end), m.tool, m.environment)
        )
    return out


def read_recorded(
    reader: BagReader, namespace: str = ''
) -> tuple[list[tuple[int, float, float]], dict[int, tuple[str, float]]]:
    """The live graph's own closed windows and final labels, if the recording has them
    (open windows' updates and provisional labels are left out)."""
    windows = []
    for _tp, _t, data in reader.messages([_topic(namespace, CONTACT_WINDOWS)]):
        m = reader.deserialize(data, 'kroco_msgs/msg/ContactWindow')
        if not getattr(m, 'open', False):
            windows.append((int(m.id), _sec(m.start), _sec(m.end)))
    labels = {}
    for _tp, _t, data in reader.messages([_topic(namespace, SKILL_LABELS)]):
        m = reader.deserialize(data, 'kroco_msgs/msg/SkillLabel')
        if not getattr(m, 'provisional', False):
            labels[int(m.window_id)] = (m.skill, float(m.confidence))
    return windows, labels


def label_bag(
    path: Path | str,
    model=None,
    params: SegmentationParams | None = None,
    namespace: str = '',
    reader: BagReader | None = None,
    config: SensorConfig | None = None,
    conditioning: ConditioningParams | None = None,
) -> OfflineResult:
    """Segment a recording and label every window with `model` (a SkillModel; None:
    segment only). `config`: the segmenter's sensor configuration (a profile); `params`
    replaces its segmentation parameters. Raises BagError subclasses for a bag that
    cannot be used."""
    reader = reader or BagReader(path)
    config = _config(config, params)
    reader.check_contract(required=list(sensor_topics(config, namespace)))
    segments, warnings, n = segment_bag(reader, None, namespace, config, conditioning)
    annotations = read_annotations(reader, namespace)
    rec_windows, rec_labels = read_recorded(reader, namespace)
    from kroco_ros.core.recognition.classifier import SkillClassifier

    classifier = SkillClassifier(model) if model is not None else None
    live_windows = [Interval(wid, '', a, b) for wid, a, b in rec_windows]
    out = []
    for k, w in enumerate(segments, start=1):
        lw = LabelledWindow(k, float(w.t[0]), float(w.t[-1]), len(w))
        if classifier is not None:
            label = classifier.label(w, k)
            lw.skill, lw.confidence = label.skill, label.confidence
            lw.novelty, lw.unfamiliar = label.novelty, label.unfamiliar
        truth = most_overlapping(lw, annotations)
        lw.truth = truth.skill if truth is not None else ''
        live = most_overlapping(lw, live_windows, same_start=True)
        if live is not None:
            lw.live_id = live.key
            lw.live_skill = rec_labels.get(live.key, ('', 0.0))[0]
        out.append(lw)
    return OfflineResult(out, segments, annotations, warnings, n, rec_windows, rec_labels)


def _sec(t) -> float:
    return int(t.sec) + int(t.nanosec) * 1e-9


def same_windows(
    a: list[tuple[float, float]], b: list[tuple[float, float]], tolerance_s: float
) -> tuple[bool, str]:
    """Whether two window lists agree: same count, each boundary within `tolerance_s`
    (one sample period). Returns (ok, why not)."""
    if len(a) != len(b):
        return False, f'{len(a)} windows against {len(b)}'
    for k, ((s1, e1), (s2, e2)) in enumerate(zip(a, b), start=1):
        if abs(s1 - s2) > tolerance_s or abs(e1 - e2) > tolerance_s:
            return False, (f'window {k}: {s1:.4f}-{e1:.4f} s against {s2:.4f}-{e2:.4f} s')
    return True, ''
