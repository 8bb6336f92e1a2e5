"""kroco-segmenter: cuts contact windows out of the live sensor stream.

Subscribes to `wrench`, `pose` and `gripper` as raw CDR (see convert.py), joins them by
stamp, and segments them online with the paper's threshold criterion and 250 ms gap
merging (kroco_ros.core.stream / core.segmentation). Publishes one `contact_windows`
message per closed segment.
"""

from __future__ import annotations

import time

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node

from kroco_msgs.msg import ContactWindow, GripperState
from kroco_ros.core.conditioning import PARAMETERS as CONDITIONING
from kroco_ros.core.conditioning import Conditioner, conditioning_params
from kroco_ros.core.segmentation import SegmentationParams
from kroco_ros.core.stream import StreamSegmenter
from kroco_ros.nodes.convert import (
    decode_gripper,
    decode_pose,
    decode_wrench,
    still_window,
    warm_up_serialization,
    window_to_msg,
)
from kroco_ros.nodes.runner import run_node
from kroco_ros.nodes.warn import WarningLimiter


def _first_window_id() -> int:
    # Ids never repeat, also across restarts: start from a tenth-of-a-second clock, which
    # outruns a segmenter (windows are at least gap_s = 250 ms apart). uint32 lasts to 2036.
    return int((time.time() - 1_700_000_000) * 10) & 0xFFFFFFFF


class Segmenter(Node):
    def __init__(self, **kwargs):
        super().__init__('kroco_segmenter', **kwargs)
        p = self.declare_parameter
        self.params = SegmentationParams(
            force_threshold=float(p('force_threshold', 2.0).value),
            torque_threshold=float(p('torque_threshold', 0.3).value),
            gap_s=float(p('gap_s', 0.25).value),
            min_duration_s=float(p('min_duration_s', 0.05).value),
            min_samples=int(p('min_samples', 3).value),
        )
        self.frame_id = str(p('frame_id', 'base').value)
        # Signal conditioning (docs/conditioning.md), all off by default.
        cp = conditioning_params(**{k: p(k, d).value for k, d in CONDITIONING.items()})
        self.conditioner = Conditioner(cp) if cp.active else None
        self.stream = StreamSegmenter(self.params, epoch_ns=None, conditioner=self.conditioner)
        self.next_id = _first_window_id()
        self.windows = 0
        self.received = {'wrench': 0, 'pose': 0, 'gripper': 0}
        self.limiter = WarningLimiter(self.get_logger())
        self.pub = self.create_publisher(ContactWindow, 'contact_windows', 10)
        warm_up_serialization(window_to_msg(still_window(), 0, self.frame_id))
        self.create_subscription(WrenchStamped, 'wrench', self._on_wrench, 1000, raw=True)
        self.create_subscription(PoseStamped, 'pose', self._on_pose, 1000, raw=True)
        self.create_subscription(GripperState, 'gripper', self._on_gripper, 1000, raw=True)
        self.get_logger().info(
            f'segmenting with |f| > {self.params.force_threshold:g} N or |m| > '
            f'{self.params.torque_threshold:g} Nm, gaps under {self.params.gap_s * 1e3:g} ms merged'
        )

    def _on_wrench(self, buf: bytes) -> None:
        self.received['wrench'] += 1
        self._handle(self.stream.add_wrench, decode_wrench, buf)

    def _on_pose(self, buf: bytes) -> None:
        self.received['pose'] += 1
        self._handle(self.stream.add_pose, decode_pose, buf)

    def _on_gripper(self, buf: bytes) -> None:
        self.received['gripper'] += 1
        self._handle(self.stream.add_gripper, decode_gripper, buf)

    def _handle(self, add, decode, buf: bytes) -> None:
        try:
            fields = decode(buf)
        except Exception as e:
            self.limiter.warn('decode', f'undecodable sample dropped: {e}')
            return
        for window in add(*fields):
            self._publish(window)
        for text in self.stream.warnings():
            self.limiter.warn(text.split(' ', 1)[0], text)
        if self.conditioner is not None:
            for text in self.conditioner.warnings():
                self.limiter.warn('conditioning', text)

    def _publish(self, window) -> None:
        self.pub.publish(window_to_msg(window, self.next_id, self.frame_id, self.stream.epoch_ns))
        self.windows += 1
        self.get_logger().info(
            f'window {self.next_id}: {window.duration:.2f} s, {len(window)} samples'
        )
        self.next_id = (self.next_id + 1) & 0xFFFFFFFF

    def close(self) -> None:
        r = self.received
        print(
            f'[kroco_segmenter] received wrench={r["wrench"]} pose={r["pose"]} '
            f'gripper={r["gripper"]}; segmented {self.stream.samples} samples, dropped '
            f'{self.stream.dropped}, published {self.windows} windows',
            flush=True,
        )


def main(args=None) -> None:
    run_node('kroco-segmenter', Segmenter, args=args)


if __name__ == '__main__':
    main()
