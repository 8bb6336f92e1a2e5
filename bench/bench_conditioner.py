"""Does kroco-conditioner keep up with a 1 kHz wrench, and what does a message cost it?

    .venv/bin/python bench/bench_conditioner.py [--seconds 30] [--rate 1000]
        [--mode none|segmenter|policy] [--policy-model FILE]

Starts the conditioner as its own process (`python -m kroco_ros.nodes.conditioner`, as
kroco-conditioner runs), publishes `pose` and `wrench` from this process at `--rate` for
`--seconds` (raw CDR, paced by absolute deadlines), and counts the `conditioned_wrench`
messages that come back, with their stamps. CPU: the conditioner process's user + system
time (/proc/PID/stat) over the publishing, divided by the messages it conditioned.
Modes: `none` (no parameters: the wrench passed on), `segmenter` (a 1.2 kg payload
subtracted and a 20 Hz low-pass, the segmenter's parameters), `policy` (the policy's
conditioning, with `--policy-model`, e.g. from `kroco policy train`).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'src'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '79')

# E402 below: imported after sys.path puts this checkout's src/ first.
import rclpy  # noqa: E402
from geometry_msgs.msg import PoseStamped, WrenchStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from kroco_ros.core.conditioning import Payload  # noqa: E402
from kroco_ros.messages.convert import decode_stamp, ns_to_time  # noqa: E402
from kroco_ros.messages.qos import sensor_qos  # noqa: E402

TICKS = os.sysconf('SC_CLK_TCK')


def cpu_s(pid: int) -> float:
    """User + system time of process `pid` [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def cpu_name() -> str:
    for line in Path('/proc/cpuinfo').read_text().splitlines():
        if line.startswith('model name'):
            return line.split(':', 1)[1].strip()
    return 'unknown'


def node_args(mode: str, model: str | None, tmp: Path) -> list[str]:
    if mode == 'none':
        return []
    if mode == 'policy':
        if not model:
            raise SystemExit('--mode policy needs --policy-model')
        return ['-p', f'policy_model_path:={Path(model).resolve()}']
    path = tmp / 'payload.yaml'
    Payload(1.2, (0.0, 0.02, 0.08), (0.3, -0.2, 0.5), (0.02, 0.01, -0.01)).save(path)
    return ['-p', 'compensate_payload:=true', '-p', f'payload_file:={path}']
    # (the filter's rules are added by main, with the rate)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=30.0)
    ap.add_argument('--rate', type=float, default=1000.0)
    ap.add_argument('--mode', choices=('none', 'segmenter', 'policy'), default='segmenter')
    ap.add_argument('--policy-model')
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix='bench_conditioner_'))
    args = node_args(a.mode, a.policy_model, tmp)
    if a.mode == 'segmenter':
        args += ['-p', 'filter_cutoff_hz:=20.0', '-p', f'filter_rate_hz:={float(a.rate)}']
    cmd = [sys.executable, '-m', 'kroco_ros.nodes.conditioner', '--ros-args', *args]
    env = dict(os.environ, PYTHONPATH=str(ROOT / 'src'), PYTHONUNBUFFERED='1')
    child = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    rclpy.init()
    node = rclpy.create_node('bench_conditioner')
    qos = sensor_qos('reliable')
    stamps: list[int] = []
    node.create_subscription(
        WrenchStamped,
        'conditioned_wrench',
        lambda buf: stamps.append(decode_stamp(buf)),
        qos,
        raw=True,
    )
    pub_w = node.create_publisher(WrenchStamped, 'wrench', qos)
    pub_p = node.create_publisher(PoseStamped, 'pose', qos)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (
            pub_w.get_subscription_count() and node.count_publishers('conditioned_wrench')
        ):
            ex.spin_once(timeout_sec=0.05)
        if child.poll() is not None or not pub_w.get_subscription_count():
            print(child.stdout.read().decode() if child.stdout else '', file=sys.stderr)
            raise SystemExit('the conditioner did not come up')
        time.sleep(1.0)  # its start-up CPU is not the messages'
        # The counting in a thread of its own, so the publisher's pacing never holds it up.
        spinning = threading.Thread(target=ex.spin, daemon=True)
        spinning.start()
        w, p = WrenchStamped(), PoseStamped()
        w.header.frame_id = p.header.frame_id = 'base'
        w.wrench.force.z, p.pose.orientation.w = -11.0, 1.0
        n = int(a.seconds * a.rate)
        sent: list[int] = []
        t0_ns = time.time_ns()
        cpu0, wall0 = cpu_s(child.pid), time.monotonic()
        late = 0.0
        for k in range(n):
            ns = t0_ns + round(k * 1e9 / a.rate)
            w.header.stamp = p.header.stamp = ns_to_time(ns)
            w.wrench.torque.x = 0.01 * (k % 100)
            pub_p.publish(serialize_message(p))
            pub_w.publish(serialize_message(w))
            sent.append(ns)
            ahead = wall0 + (k + 1) / a.rate - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
            else:
                late = max(late, -ahead)
        end = time.monotonic() + 10
        while len(stamps) < n and time.monotonic() < end:
            time.sleep(0.01)
        wall = time.monotonic() - wall0
        cpu = cpu_s(child.pid) - cpu0
        lost = len(set(sent) - set(stamps))
        in_order = stamps == sorted(stamps)
        load = os.getloadavg()
        print(f'cpu: {cpu_name()}, {os.cpu_count()} cores, load {load[0]:.1f} {load[1]:.1f}')
        print(
            f'mode {a.mode}: sent {n} wrenches (+{n} poses) in {wall:.1f} s at {a.rate:g} Hz '
            f'(publisher at most {late * 1e3:.1f} ms late); got {len(stamps)} conditioned, '
            f'{lost} lost, in order: {in_order}'
        )
        print(
            f'conditioner CPU {cpu:.2f} s = {cpu / max(len(stamps), 1) * 1e6:.0f} us per '
            f'conditioned wrench (its pose messages included), {cpu / wall * 100:.0f} % of a core'
        )
        return 0 if lost == 0 else 1
    finally:
        child.terminate()
        child.wait(timeout=10)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown()


if __name__ == '__main__':
    raise SystemExit(main())
