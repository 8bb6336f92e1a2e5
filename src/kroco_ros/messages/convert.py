"""ROS messages <-> core arrays, for the nodes and the bag tools.

The sensor topics run at up to 1 kHz, three of them into one Python process, so the
segmenter takes them as raw CDR bytes and reads the few fixed fields with `struct`
instead of building Python message objects (docs/ros_wheels.md: about 3,400 deserialised vs
5,000 raw messages/s per subscriber here). The layouts are those of XCDR1 little
endian, which Fast DDS sends; anything else goes through rclpy's deserialiser.
"""

from __future__ import annotations

import array
import struct

import numpy as np
from builtin_interfaces.msg import Time

from kroco_ros.core.recognition.segmentation import WINDOW_SAMPLES_CAP
from kroco_ros.core.samples import Samples

_HDR = struct.Struct('<iII')  # stamp.sec, stamp.nanosec, frame_id length
_D6 = struct.Struct('<6d')
_D7 = struct.Struct('<7d')
_GRIP = struct.Struct('<fb')


def ns_to_time(ns: int) -> Time:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


def time_to_ns(t) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _header(buf: bytes) -> tuple[int, int]:
    """Stamp [ns] and the payload offset just after the std_msgs/Header."""
    sec, nsec, n = _HDR.unpack_from(buf, 4)
    return sec * 1_000_000_000 + nsec, 12 + n


def decode_stamp(buf: bytes) -> int:
    """The header stamp [ns] of any CDR message that starts with a std_msgs/Header."""
    if not _little_endian(buf):
        raise ValueError('not a little-endian CDR message')
    return _header(buf)[0]


def _little_endian(buf: bytes) -> bool:
    return len(buf) >= 16 and buf[0] == 0 and buf[1] == 1


def decode_wrench(buf: bytes) -> tuple[int, tuple, tuple]:
    """geometry_msgs/WrenchStamped CDR -> (stamp_ns, force, torque)."""
    return decode_wrench_frame(buf)[:3]


def decode_wrench_frame(buf: bytes) -> tuple[int, tuple, tuple, str]:
    """geometry_msgs/WrenchStamped CDR -> (stamp_ns, force, torque, frame_id)."""
    if not _little_endian(buf):
        return _slow_wrench(buf)
    ns, off = _header(buf)
    v = _D6.unpack_from(buf, 4 + ((off + 7) & ~7))
    # frame_id: its bytes after the length, without the terminating NUL
    return ns, v[0:3], v[3:6], buf[16 : 4 + off - 1].decode('utf-8', 'replace')


def with_wrench(buf: bytes, values) -> bytes | None:
    """The geometry_msgs/WrenchStamped CDR `buf` with its six values (force, torque)
    replaced, its header (stamp, frame_id) kept byte for byte; None unless `buf` is little
    endian (the caller then builds a message)."""
    if not _little_endian(buf):
        return None
    _, off = _header(buf)
    at = 4 + ((off + 7) & ~7)
    out = bytearray(buf[: at + _D6.size])
    _D6.pack_into(out, at, *values)
    return bytes(out)


def decode_pose(buf: bytes) -> tuple[int, tuple, tuple]:
    """geometry_msgs/PoseStamped CDR -> (stamp_ns, position, orientation xyzw)."""
    if not _little_endian(buf):
        return _slow_pose(buf)
    ns, off = _header(buf)
    v = _D7.unpack_from(buf, 4 + ((off + 7) & ~7))
    return ns, v[0:3], v[3:7]


def decode_gripper(buf: bytes) -> tuple[int, float, int]:
    """kroco_msgs/GripperState CDR -> (stamp_ns, width, grasp_status)."""
    if not _little_endian(buf):
        return _slow_gripper(buf)
    ns, off = _header(buf)
    width, status = _GRIP.unpack_from(buf, 4 + ((off + 3) & ~3))
    return ns, width, status


def decode_joint_state(buf: bytes) -> tuple[int, list, list, list]:
    """sensor_msgs/JointState CDR -> (stamp_ns, names, positions, efforts). A gripper's
    joint states come at 10-50 Hz: rclpy's deserialiser is fast enough there."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    m = deserialize_message(buf, JointState)
    return time_to_ns(m.header.stamp), list(m.name), list(m.position), list(m.effort)


class SensorEncoder:
    """Our driver's sensor messages as CDR bytes, packed with one `struct` each, for
    `publish(bytes)`: about 3 us a message against 16 us for filling and publishing a
    typed message here (docs/performance.md). The layouts the decoders above read (XCDR1
    little endian, the header's frame_id `frame_id`); padding bytes are zeros."""

    def __init__(self, frame_id: str):
        name = frame_id.encode('utf-8') + b'\0'
        n = len(name)
        self._name = name
        off = 12 + n  # the payload's offset after the header, as `_header` gives it
        head = f'<4siII{n}s'
        self._wrench = struct.Struct(f'{head}{4 + ((off + 7) & ~7) - 16 - n}x6d')
        self._pose = struct.Struct(f'{head}{4 + ((off + 7) & ~7) - 16 - n}x7d')
        self._gripper = struct.Struct(f'{head}{4 + ((off + 3) & ~3) - 16 - n}xfb')

    def wrench(self, ns: int, force, torque) -> bytes:
        sec, nsec = divmod(int(ns), 1_000_000_000)
        return self._wrench.pack(_CDR_LE, sec, nsec, len(self._name), self._name, *force, *torque)

    def pose(self, ns: int, position, orientation) -> bytes:
        sec, nsec = divmod(int(ns), 1_000_000_000)
        n = len(self._name)
        return self._pose.pack(_CDR_LE, sec, nsec, n, self._name, *position, *orientation)

    def gripper(self, ns: int, width: float, grasp_status: int) -> bytes:
        sec, nsec = divmod(int(ns), 1_000_000_000)
        n = len(self._name)
        return self._gripper.pack(_CDR_LE, sec, nsec, n, self._name, width, grasp_status)


_CDR_LE = b'\x00\x01\x00\x00'  # the encapsulation header: XCDR1, little endian


def _slow_wrench(buf):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message

    m = deserialize_message(buf, WrenchStamped)
    f, q = m.wrench.force, m.wrench.torque
    return time_to_ns(m.header.stamp), (f.x, f.y, f.z), (q.x, q.y, q.z), m.header.frame_id


def _slow_pose(buf):
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message

    m = deserialize_message(buf, PoseStamped)
    p, o = m.pose.position, m.pose.orientation
    return time_to_ns(m.header.stamp), (p.x, p.y, p.z), (o.x, o.y, o.z, o.w)


def _slow_gripper(buf):
    from rclpy.serialization import deserialize_message

    from kroco_msgs.msg import GripperState

    m = deserialize_message(buf, GripperState)
    return time_to_ns(m.header.stamp), m.width, m.grasp_status


def _doubles(a: np.ndarray) -> array.array:
    out = array.array('d')
    out.frombytes(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return out


def window_to_msg(
    window: Samples,
    window_id: int,
    frame_id: str,
    epoch_ns: int = 0,
    open_from: tuple[float, int] | None = None,
):
    """A core window (times in s since `epoch_ns`) -> kroco_msgs/ContactWindow; with
    `open_from` = (the whole window's start [s], index of the part's first sample), an
    open window's update holding the part `window`."""
    from kroco_msgs.msg import ContactWindow

    start = window.t[0] if open_from is None else open_from[0]
    start_ns = epoch_ns + int(round(start * 1e9))
    end_ns = epoch_ns + int(round(window.t[-1] * 1e9))
    m = ContactWindow()
    m.header.stamp = ns_to_time(end_ns)
    m.header.frame_id = frame_id
    m.id = int(window_id)
    m.start = ns_to_time(start_ns)
    m.end = ns_to_time(end_ns)
    m.t = _doubles(window.t - start)
    if open_from is not None:
        m.open, m.first_sample = True, int(open_from[1])
    m.position = _doubles(window.position.ravel())
    m.orientation = _doubles(window.orientation.ravel())
    m.force = _doubles(window.force.ravel())
    m.torque = _doubles(window.torque.ravel())
    g = array.array('f')
    g.frombytes(np.ascontiguousarray(window.gripper_width, dtype=np.float32).tobytes())
    m.gripper_width = g
    h = array.array('b')
    h.frombytes(np.ascontiguousarray(window.grasp_status, dtype=np.int8).tobytes())
    m.grasp_status = h
    return m


class WindowFormatError(ValueError):
    """A ContactWindow message whose arrays do not fit together."""


def msg_to_window(m) -> Samples:
    """kroco_msgs/ContactWindow -> core window with absolute times [s]. Raises
    WindowFormatError when the array lengths disagree."""
    t = np.frombuffer(m.t, dtype=np.float64) if len(m.t) else np.zeros(0)  # (no copy)
    n = len(t)
    if n > WINDOW_SAMPLES_CAP:
        raise WindowFormatError(f'{n} samples: more than a window may hold ({WINDOW_SAMPLES_CAP})')
    arrays = {
        'position': (m.position, 3),
        'orientation': (m.orientation, 4),
        'force': (m.force, 3),
        'torque': (m.torque, 3),
    }
    out = {}
    for name, (data, k) in arrays.items():
        a = np.frombuffer(data, dtype=np.float64) if len(data) else np.zeros(0)
        if a.size != k * n:
            raise WindowFormatError(
                f'{name} has {a.size} values for {n} samples (expected {k * n})'
            )
        out[name] = a.reshape(n, k)
    width = np.asarray(m.gripper_width, dtype=np.float64)
    status = np.asarray(m.grasp_status, dtype=np.int8)
    if width.size != n or status.size != n:
        raise WindowFormatError(
            f'gripper arrays have {width.size}/{status.size} values for {n} samples'
        )
    return Samples(
        t + time_to_ns(m.start) * 1e-9,
        out['position'],
        out['orientation'],
        out['force'],
        out['torque'],
        width,
        status,
    )


def still_window(n: int = 100, rate_hz: float = 1000.0) -> Samples:
    """A window of a tool held still: for warming up a node's first-call costs."""
    t = np.arange(n) / rate_hz
    zeros = np.zeros((n, 3))
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return Samples(
        t, zeros, q, zeros + [0.0, 0.0, 5.0], zeros, np.zeros(n), np.full(n, -1, np.int8)
    )


def warm_up_serialization(msg) -> None:
    """Serialise once: rclpy loads a type's support code on first use, which would
    otherwise add tens of milliseconds to the first real message."""
    from rclpy.serialization import serialize_message

    serialize_message(msg)
