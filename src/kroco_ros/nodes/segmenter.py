"""kroco-segmenter: cuts contact windows out of the live sensor stream.

Subscribes to the wrench, pose and gripper topics as raw CDR (see convert.py), joins them
with real timing (the wrench drives the clock, the pose is interpolated to it, the
gripper held), and segments them online with the paper's threshold criterion and 250 ms
gap merging (kroco_ros.core.recognition.stream / core.recognition.segmentation). Topics, gripper source, wrench
frame and QoS are parameters (messages/sensors.py, config/profiles/, docs/real_arms.md).
Publishes one `contact_windows` message per closed segment. At the end it reports the
messages received, samples segmented and dropped, and windows published, at INFO through
`<node>.report` (nodes/runner.py).
"""

from __future__ import annotations

import time

from rclpy.node import Node

from kroco_msgs.msg import ContactWindow
from kroco_ros.bags.ros import msg_class
from kroco_ros.core.conditioning import Conditioner
from kroco_ros.messages.convert import still_window, warm_up_serialization, window_to_msg
from kroco_ros.messages.qos import BURST_QOS, sensor_qos
from kroco_ros.messages.sensors import SensorInput
from kroco_ros.messages.topics import CONTACT_WINDOWS
from kroco_ros.nodes.params import declare_checked, segmenter_tables
from kroco_ros.nodes.runner import report_logger, run_node, spin_events
from kroco_ros.nodes.warn import WarningLimiter


def _first_window_id() -> int:
    # Ids never repeat, also across restarts: start from a tenth-of-a-second clock, which
    # outruns a segmenter (windows are at least gap_s = 250 ms apart). uint32 lasts to 2036.
    return int((time.time() - 1_700_000_000) * 10) & 0xFFFFFFFF


class Segmenter(Node):
    def __init__(self, **kwargs):
        super().__init__('kroco_segmenter', **kwargs)
        # A wrongly typed value or one out of its range: ValueError (ProfileError,
        # PayloadError), and run_node exits 2; later changes are refused (nodes/params.py).
        sensors, conditioning = segmenter_tables()
        self.config = declare_checked(self, *sensors)
        self.params = self.config.segmentation
        self.frame_id = self.config.frame_id
        # Signal conditioning (core/conditioning/, docs/conditioning.md), off by default.
        cp = declare_checked(self, *conditioning)
        self.conditioner = Conditioner(cp) if cp.active else None
        # Live: messages are timed as they arrive, so a new clock is followed only once the
        # old one has gone quiet (JoinParams.clock_quiet_s, docs/robustness.md).
        self.sensors = SensorInput(
            self.config,
            epoch_ns=None,
            conditioner=self.conditioner,
            arrival_clock=time.monotonic_ns,
        )
        self.stream = self.sensors.stream
        self.next_id = _first_window_id()
        self.windows = 0
        self.open_updates = 0
        self._open: tuple[float, int] | None = None  # (start, id) of the open window
        self.received = dict.fromkeys(self.config.topics, 0)
        # Where its time goes (docs/performance.md): in the callbacks (decoding, joining,
        # segmenting, publishing) and of that in publishing windows; the rest of the
        # process's CPU is the executor's and the middleware's.
        self.busy_ns = self.publish_ns = self.publish_max_ns = 0
        self.limiter = WarningLimiter(self.get_logger())
        self.pub = self.create_publisher(ContactWindow, CONTACT_WINDOWS, BURST_QOS)
        warm_up_serialization(window_to_msg(still_window(), 0, self.frame_id))
        qos = sensor_qos(self.config.qos)
        # The EventsExecutor (nodes/runner.spin_events) takes the messages in the order they
        # arrived; a wait-set executor (a test's) takes those ready together in this order,
        # the gripper first, so a sample finds its own gripper state already held.
        for part in ('gripper', 'wrench', 'pose'):
            if part in self.config.topics:
                self.create_subscription(
                    msg_class(self.config.msgtype(part)),
                    self.config.topics[part],
                    self._callback(part),
                    qos,
                    raw=True,
                )
        c = self.config
        self.get_logger().info(
            f'segmenting with |f| > {self.params.force_threshold:g} N or |m| > '
            f'{self.params.torque_threshold:g} Nm, gaps under {self.params.gap_s * 1e3:g} ms '
            f'merged; wrench {c.topics["wrench"]} ({c.join.wrench_frame} frame), pose '
            f'{c.topics["pose"]}, gripper {c.topics.get("gripper", "none")} '
            f'({c.gripper_source}), {c.qos}'
        )
        if c.warning:
            self.get_logger().warning(f'!! {c.warning}')

    def _callback(self, part: str):
        def on_message(buf: bytes) -> None:
            began = time.perf_counter_ns()
            self.received[part] += 1
            try:
                self._on_message(part, buf)
            finally:
                self.busy_ns += time.perf_counter_ns() - began

        return on_message

    def _on_message(self, part: str, buf: bytes) -> None:
        try:
            windows = self.sensors.handle(part, buf)
        except Exception as e:  # undecodable, or a JointState without the fingers
            self.limiter.warn(f'decode {part}', f'{part} message dropped: {e}')
            return
        for window in windows:
            self._publish(window)
        for start, first, so_far in self.stream.take_updates():
            if any(w.t[0] == start for w in windows):
                continue  # closed in this same message: the whole window is out already
            self._publish_open(start, first, so_far)
        for kind, text in self.stream.keyed_warnings():
            self.limiter.warn(kind, text)
        if self.conditioner is not None:
            for text in self.conditioner.warnings():
                self.limiter.warn('conditioning', text)

    def _publish(self, window) -> None:
        assert self.stream.epoch_ns is not None  # set by the first sample, before any window
        if self._open is not None and self._open[0] == window.t[0]:
            wid, self._open = self._open[1], None  # the id its open updates carried
        else:
            wid = self._new_id()
        began = time.perf_counter_ns()
        self.pub.publish(window_to_msg(window, wid, self.frame_id, self.stream.epoch_ns))
        took = time.perf_counter_ns() - began
        self.publish_ns += took
        self.publish_max_ns = max(self.publish_max_ns, took)
        self.windows += 1
        self.get_logger().info(f'window {wid}: {window.duration:.2f} s, {len(window)} samples')

    def _publish_open(self, start: float, first: int, part) -> None:
        """An open window's update: its samples since the last one, under the id the
        closed window will carry (docs/contract.md)."""
        assert self.stream.epoch_ns is not None
        if self._open is None or self._open[0] != start:
            self._open = (start, self._new_id())
        began = time.perf_counter_ns()
        msg = window_to_msg(
            part, self._open[1], self.frame_id, self.stream.epoch_ns, (start, first)
        )
        self.pub.publish(msg)
        self.publish_ns += time.perf_counter_ns() - began
        self.open_updates += 1

    def _new_id(self) -> int:
        wid, self.next_id = self.next_id, (self.next_id + 1) & 0xFFFFFFFF
        return wid

    def close(self) -> None:
        r = ' '.join(f'{k}={v}' for k, v in self.received.items())
        report_logger(self).info(
            f'received {r}; segmented {self.stream.samples} samples, dropped '
            f'{self.stream.dropped}, published {self.windows} windows '
            f'({self.open_updates} open updates); callbacks took {self.busy_ns * 1e-9:.2f} s, '
            f'publishing windows {self.publish_ns * 1e-9:.2f} s (at most '
            f'{self.publish_max_ns * 1e-6:.1f} ms a closed window)'
        )


def main(args=None) -> None:
    run_node('kroco-segmenter', Segmenter, args=args, spin=spin_events)


if __name__ == '__main__':
    main()
