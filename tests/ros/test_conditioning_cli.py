"""`kroco calibrate-payload`, `kroco calibrate` and `kroco label --payload` on recordings
of the simulator: a payload identified from a bag of still poses makes a recording whose
sensor carries a heavy tool label like the clean one; the noise floor shows the weight
until it is compensated."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kroco_ros.bags.stream_bag import StreamBag
from kroco_ros.cli import main
from kroco_ros.core.conditioning import Payload
from kroco_ros.sim.robot import JOINT_NAMES
from kroco_ros.sim.teaching.sensor import WristLoad, still_poses
from kroco_ros.sim.teaching.session import Demonstration
from kroco_ros.sim.tools import load_tools

RATE = 200.0
LOAD = WristLoad(
    extra_mass=0.8,
    force_bias=(0.5, -0.3, 0.4),
    torque_bias=(0.03, -0.02, 0.01),
    force_noise=0.06,
    torque_noise=0.003,
)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp('conditioning')
    s = still_poses(load_tools()['bar'], LOAD, rate_hz=RATE)
    with StreamBag(d / 'still', RATE, list(JOINT_NAMES)) as b:
        for k in range(len(s['t'])):
            b.write_sample(
                s['t'][k],
                (s['position'][k], s['orientation'][k]),
                (s['force'][k], s['torque'][k]),
                (1.0, 1),
            )
    clean = StreamBag(d / 'clean', RATE, list(JOINT_NAMES))
    loaded = StreamBag(d / 'loaded', RATE, list(JOINT_NAMES))
    t0 = 0.0
    rng = LOAD.rng(0)
    for i, skill in enumerate(('touch', 'press', 'press_and_slide')):
        demo = Demonstration(skill, (3, i), rate_hz=RATE, tool='bar', t0=t0, demo_id=i)
        try:
            while not demo.finished:
                x = demo.step()
                lf, lm = LOAD.wrench(demo.robot, rng)
                for bag, f, m in (
                    (clean, x.force, x.torque),
                    (loaded, x.force + lf, x.torque + lm),
                ):
                    bag.write_sample(
                        x.t, (x.position, x.orientation), (f, m), (x.gripper_width, x.grasp_status)
                    )
            a = demo.annotation()
            t0 = x.t
        finally:
            demo.close()
        for bag in (clean, loaded):
            bag.write_annotation(a.demo_id, a.skill, a.start, a.end, a.tool, a.environment, t0)
    clean.close()
    loaded.close()
    return d


def _label(capsys, *args) -> list[dict]:
    capsys.readouterr()
    assert main(['label', *map(str, args), '--json', '-']) == 0
    return json.loads(capsys.readouterr().out)['windows']


def test_calibrate_payload_identifies_the_heavy_tool_from_a_bag_of_still_poses(bags, capsys):
    out = bags / 'payload.yaml'
    assert main(['calibrate-payload', str(bags / 'still'), '-o', str(out)]) == 0
    assert 'still poses: mass' in capsys.readouterr().out
    p = Payload.load(out)
    # hand (0.81 kg in the model), fingers, bar (0.15 kg) and the extra 0.8 kg
    assert 1.8 < p.mass < 2.1
    np.testing.assert_allclose(p.force_bias, LOAD.force_bias, atol=0.05)
    assert p.poses >= 4 and not p.driver_subtracts_payload


def test_the_compensated_recording_labels_like_the_clean_one(bags, capsys):
    payload = bags / 'payload.yaml'
    if not payload.exists():
        assert main(['calibrate-payload', str(bags / 'still'), '-o', str(payload)]) == 0
    clean = _label(capsys, bags / 'clean')
    assert [w['truth'] for w in clean] == ['touch', 'press', 'press_and_slide']
    raw = _label(capsys, bags / 'loaded')
    assert len(raw) == 1  # the weight alone: one contact from start to end
    got = _label(capsys, bags / 'loaded', '--payload', payload)
    assert [w['skill'] for w in got] == [w['skill'] for w in clean]
    for a, b in zip(clean, got):
        assert abs(a['start'] - b['start']) <= 3 / RATE and abs(a['end'] - b['end']) <= 3 / RATE


def test_calibrate_measures_the_noise_floor_and_proposes_thresholds(bags, capsys, tmp_path):
    params = tmp_path / 'thresholds.yaml'
    assert main(['calibrate', str(bags / 'clean'), '--margin', '2', '-o', str(params)]) == 0
    out = capsys.readouterr().out
    floor = float(out.split('|f| ')[1].split(' N')[0])
    assert 0.05 < floor < 1.5  # noise and a per-demonstration bias of 0.3 N per axis
    assert 'force_threshold: 2\n' in params.read_text()  # 2 x the floor is under the paper's
    # The weight on the sensor is far above any contact threshold until it is compensated.
    capsys.readouterr()
    assert main(['calibrate', str(bags / 'loaded'), '--all-free']) == 0
    out = capsys.readouterr().out
    assert float(out.split('force_threshold ')[1].split(' N')[0]) > 20


def test_a_payload_from_another_compensation_mode_is_refused(bags, capsys, tmp_path):
    p = tmp_path / 'p.yaml'
    Payload(0.0, driver_subtracts_payload=True).save(p)
    code = main(['label', str(bags / 'clean'), '--payload', str(p), '--segment-only'])
    err = capsys.readouterr().err
    assert code == 2 and 'identify it again' in err and len(err.strip().splitlines()) == 1


def test_calibrate_payload_live_reads_the_running_drivers_topics(
    ros_context, tmp_path, capsys, monkeypatch
):
    """A publisher with the driver's topics; the command listens until Ctrl-C (sent once
    the command has taken in everything published, so a busy machine only makes it slower)."""
    import os
    import signal
    import threading
    import time

    import rclpy
    from geometry_msgs.msg import PoseStamped, WrenchStamped

    from kroco_msgs.msg import GripperState
    from kroco_ros.messages.convert import ns_to_time
    from kroco_ros.messages.sensors import SensorInput

    # What the command has taken in, counted where its subscriptions hand each message on.
    handled: list[str] = []
    handle = SensorInput.handle

    def counted(self, part, buf):
        try:
            return handle(self, part, buf)
        finally:
            handled.append(part)

    monkeypatch.setattr(SensorInput, 'handle', counted)
    s = still_poses(load_tools()['bar'], LOAD, rate_hz=100.0)
    node = rclpy.create_node('fake_driver', context=ros_context)
    pubs = [
        node.create_publisher(WrenchStamped, 'wrench', 1000),
        node.create_publisher(PoseStamped, 'pose', 1000),
        node.create_publisher(GripperState, 'gripper', 1000),
    ]
    published = threading.Event()

    def publish():
        deadline = time.monotonic() + 60.0
        while not all(p.get_subscription_count() for p in pubs):
            if time.monotonic() > deadline:
                os.kill(os.getpid(), signal.SIGINT)  # never subscribed: stop it, fail below
                return
            time.sleep(0.05)
        for k in range(len(s['t'])):
            stamp = ns_to_time(int(round(s['t'][k] * 1e9)))
            w, p, g = WrenchStamped(), PoseStamped(), GripperState()
            w.header.stamp = p.header.stamp = g.header.stamp = stamp
            f, m, q = s['force'][k], s['torque'][k], s['orientation'][k]
            w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = map(float, f)
            w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = map(float, m)
            o = p.pose.orientation
            o.x, o.y, o.z, o.w = map(float, q)
            g.grasp_status = GripperState.HOLDING
            for pub, msg in zip(pubs, (w, p, g)):
                pub.publish(msg)
            time.sleep(0.001)  # no burst a subscriber's queue could drop
        published.set()
        deadline = time.monotonic() + 30.0  # reliable QoS: all arrive, unless one is lost
        while len(handled) < len(pubs) * len(s['t']) and time.monotonic() < deadline:
            time.sleep(0.01)  # polling the condition, not waiting a fixed time
        os.kill(os.getpid(), signal.SIGINT)

    thread = threading.Thread(target=publish, daemon=True)
    thread.start()
    out = tmp_path / 'live.yaml'
    try:
        assert main(['calibrate-payload', '--live', '--duration', '300', '-o', str(out)]) == 0
    finally:
        thread.join(timeout=30.0)
        node.destroy_node()
    assert published.is_set(), 'the command never subscribed, or the duration ran out first'
    p = Payload.load(out)
    assert 1.8 < p.mass < 2.1 and p.poses >= 4
