"""kroco-conditioner: the conditioned wrench, for the teacher's haptic device.

Subscribes to `wrench` (and `pose` when the conditioning needs the orientation: payload
compensation, re-zeroing, a policy model) as raw CDR (messages/convert.py, as the
segmenter does: the wrench comes at up to 1 kHz); publishes `conditioned_wrench`
(geometry_msgs/WrenchStamped, the input's header: its stamp and frame) for every wrench
sample it can condition, at once, from the latest pose. What it does to the wrench:

- by default, the segmenter's conditioning parameters (core/conditioning PARAMETERS, the
  same names and checks: `filter_cutoff_hz`, `compensate_payload`, ...), so the haptic
  channel renders what recognition conditions on; with none set, the wrench unchanged
  (the same bytes);
- with `policy_model_path`, what a force policy conditions on: the model's conditioning
  (its payload with the inertia, its low-pass), tared by `tare` at the first pose, as
  kroco-policy's PolicyRunner does (core/policy/force_policy.py): the same numbers.

Bad input, each with a rate-limited warning (nodes/warn.py), and it carries on: a
wrench that is not finite, in another frame than `frame_id`, or that comes before any
pose when one is needed is not published; a stamp earlier than the last one restarts the
conditioning (filter and differences; a payload's bias is kept) from that sample, which
is published. At the end it reports what it received and published, at INFO through
`<node>.report` (nodes/runner.py).
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node

from kroco_ros.core.conditioning import BiasRezero, Conditioner
from kroco_ros.core.policy.force_policy import (
    ConditionStream,
    ForcePolicy,
    PolicyError,
    warm_up,
)
from kroco_ros.core.poses import RecentPoses
from kroco_ros.messages.convert import decode_pose, decode_wrench_frame, with_wrench
from kroco_ros.messages.qos import sensor_qos
from kroco_ros.messages.topics import CONDITIONED_WRENCH, POSE, WRENCH
from kroco_ros.nodes.params import conditioner_tables, declare_checked
from kroco_ros.nodes.runner import report_logger, run_node, spin_events
from kroco_ros.nodes.warn import WarningLimiter


class ConditionerNode(Node):
    def __init__(self, **kwargs):
        super().__init__('kroco_conditioner', **kwargs)
        own, conditioning = conditioner_tables()  # nodes/params.py
        params = declare_checked(self, *own)
        cp = declare_checked(self, *conditioning)
        self.frame = params.frame_id
        self.limiter = WarningLimiter(self.get_logger())
        self.core: Conditioner | None = None
        self.policy: ForcePolicy | None = None
        self.tare = None if len(params.tare) != 6 else np.asarray(params.tare, float)
        if params.policy_model_path:
            if cp.active:
                raise ValueError(
                    f'parameter policy_model_path = {params.policy_model_path!r}: conditions '
                    "as the policy's model says; leave the filter, payload and re-zeroing "
                    'parameters off with it'
                )
            try:
                self.policy = ForcePolicy.load(params.policy_model_path)
            except PolicyError as e:
                raise ValueError(f'parameter policy_model_path: {e}') from None
            warm_up(self.policy)  # its first wrench conditioned at once, not 0.7 s late
            trained = str(self.policy.meta.get('wrench_frame', 'base'))
            if trained != self.frame:
                raise ValueError(
                    f'parameter frame_id = {self.frame!r}: the policy was trained on the '
                    f'{trained!r} frame'
                )
            what = f'as the policy {params.policy_model_path} does'
        elif cp.active:
            self.core = Conditioner(cp)
            what = _describe(cp)
        else:
            what = 'nothing (the wrench passed on unchanged)'
        self.conditioning_params = cp
        self.needs_pose = self.policy is not None or cp.payload is not None or cp.rezero.enabled
        # The policy's conditioning stream, made at the first pose.
        self._stream: ConditionStream | None = None
        # Position + orientation (x y z w): the one of a wrench's own stamp, else the latest.
        self.poses = RecentPoses()
        self.last_ns: int | None = None
        self.received = self.published = self.skipped = self.restarts = 0
        qos = sensor_qos('reliable')
        self.pub = self.create_publisher(WrenchStamped, CONDITIONED_WRENCH, qos)
        if self.needs_pose:  # first: a pose and a wrench ready together, the pose goes first
            self.create_subscription(PoseStamped, POSE, self._on_pose, qos, raw=True)
        self.create_subscription(WrenchStamped, WRENCH, self._on_wrench, qos, raw=True)
        self.get_logger().info(f'conditioning {WRENCH} into {CONDITIONED_WRENCH}: {what}')

    def _on_pose(self, buf: bytes) -> None:
        got = self.limiter.decoded(decode_pose, buf, 'pose')
        if got is None:
            return
        ns, p, q = got
        self.poses.add(ns, p + q)

    def _on_wrench(self, buf: bytes) -> None:
        self.received += 1
        try:
            ns, f, m, frame = decode_wrench_frame(buf)
        except Exception as e:
            self._skip('decode', f'wrench message dropped: {e}')
            return
        if frame and frame != self.frame:
            self._skip('frame', f'wrench in frame {frame!r}, not {self.frame!r}: not conditioned')
            return
        pose = self.poses.for_stamp(ns)
        if self.needs_pose:
            if pose is None:
                self._skip('pose', 'no pose yet (the conditioning needs the orientation)')
                return
            if self.policy is not None and self._stream is None:
                q = np.asarray(pose[3:], float)
                self._stream = self.policy.conditioning.stream(self.tare, q)
        values = f + m
        if not all(map(math.isfinite, values)) or (
            pose is not None and not all(map(math.isfinite, pose))
        ):
            self._skip('finite', 'a wrench or pose that is not finite: not conditioned')
            return
        if self.last_ns is not None and ns < self.last_ns:
            self.limiter.warn(
                'stamps',
                f'wrench stamp {(self.last_ns - ns) * 1e-9:.3f} s earlier than the last one: '
                'the conditioning restarts there',
            )
            self._restart()
        self.last_ns = ns
        out = self._condition(ns, values, pose)
        if out is None:
            self.pub.publish(buf)  # nothing to condition: the very bytes
        else:
            raw = with_wrench(buf, out)
            self.pub.publish(raw if raw is not None else _message(buf, out))
        self.published += 1

    def _condition(self, ns: int, values: tuple, pose) -> list[float] | None:
        if self._stream is not None:
            # As PolicyRunner.step: seconds, numpy arrays of the wrench and the pose.
            y = self._stream(ns * 1e-9, np.asarray(values, float), np.asarray(pose, float))
            for text in self._stream.lp.warnings():  # a wrench faster than the model's rate
                self.limiter.warn('conditioning', text)
            return y.tolist()
        if self.core is None:
            return None
        q = pose[3:] if pose is not None else (0.0, 0.0, 0.0, 1.0)
        fo, mo = self.core(ns, values[:3], values[3:], q)
        for text in self.core.warnings():
            self.limiter.warn('conditioning', text)
        return [*fo.tolist(), *mo.tolist()]

    def _restart(self) -> None:
        """A new stream from here: filters and differences afresh, the bias kept."""
        self.restarts += 1
        if self._stream is not None:
            self._stream.reset()
        if self.core is not None:
            if self.core.filter is not None:
                self.core.filter.reset()
            if self.core.rezero is not None:
                self.core.rezero = BiasRezero(self.conditioning_params.rezero)

    def _skip(self, kind: str, text: str) -> None:
        self.skipped += 1
        self.limiter.warn(kind, text)

    def close(self) -> None:
        report_logger(self).info(
            f'received {self.received} wrenches, published {self.published} conditioned, '
            f'{self.skipped} not conditioned (bad input), restarted {self.restarts} times'
        )


def _describe(cp) -> str:
    parts = []
    if cp.payload is not None:
        parts.append(f'payload {cp.payload.mass:g} kg subtracted')
    if cp.rezero.enabled:
        parts.append('bias re-zeroed when still')
    if cp.cutoff_hz > 0:
        parts.append(f'low-pass {cp.cutoff_hz:g} Hz (order {cp.order}, for {cp.rate_hz:g} Hz)')
    return ', '.join(parts)


def _message(buf: bytes, values) -> WrenchStamped:
    """A typed message with `buf`'s header (a big-endian input, which rclpy decodes)."""
    from rclpy.serialization import deserialize_message

    msg = deserialize_message(buf, WrenchStamped)
    w = msg.wrench
    w.force.x, w.force.y, w.force.z = (float(v) for v in values[:3])
    w.torque.x, w.torque.y, w.torque.z = (float(v) for v in values[3:])
    return msg


def main(args=None) -> None:
    run_node('kroco-conditioner', ConditionerNode, args=args, spin=spin_events)


if __name__ == '__main__':
    main()
