"""Real arms (issue 13): a clean recording republished the way real drivers publish (pose
at half rate with its own stamps, fingers as JointState at 20 Hz, wrench in a flange
sensor's frame with bias and noise) gives the clean recording's windows and labels,
offline and replayed through the graph; and the franka and ur profiles subscribe to the
drivers' topics with their QoS."""

import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rclpy')

from kroco_ros.bags.offline import label_bag, segment_bag
from kroco_ros.bags.reader import BagReader
from kroco_ros.messages.sensors import SensorConfig, load_profile, profile_path
from support.processes import KROCO

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT / 'bags' / 'teaching_session'
MODEL = ROOT / 'bags' / 'teaching_session_model.npz'

pytestmark = pytest.mark.skipif(not BAG.exists(), reason='bags/teaching_session not shipped')


def _clean_samples(reader):
    from kroco_ros.messages.convert import decode_gripper, decode_pose, decode_wrench

    parts = {'/wrench': {}, '/pose': {}, '/gripper': {}}
    dec = {'/wrench': decode_wrench, '/pose': decode_pose, '/gripper': decode_gripper}
    for topic, _t, data in reader.messages(list(parts)):
        ns, *values = dec[topic](data)
        parts[topic][ns] = values
    stamps = sorted(set(parts['/wrench']) & set(parts['/pose']) & set(parts['/gripper']))
    return [(ns, parts['/wrench'][ns], parts['/pose'][ns], parts['/gripper'][ns]) for ns in stamps]


def write_like_a_real_arm(reader, out):
    """The clean recording's sensor stream as real drivers publish it (sim/teaching/real_arm.py)."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from kroco_ros.bags.writer import BagWriter
    from kroco_ros.messages.convert import ns_to_time
    from kroco_ros.sim.teaching.real_arm import RealArmStyle

    style = RealArmStyle(seed=7)
    msgs = []
    last_fingers = None
    for k, (ns, (f, m), (p, q), (width, _status)) in enumerate(_clean_samples(reader)):
        w = WrenchStamped()
        w.header.stamp, w.header.frame_id = ns_to_time(ns), 'ft_sensor'
        fs, ms = style.wrench(f, m, q)
        w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = (float(v) for v in fs)
        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = (float(v) for v in ms)
        msgs.append(('/wrench', ns + 200_000, w))
        if style.pose_due(k):
            pose = PoseStamped()
            pose.header.stamp, pose.header.frame_id = ns_to_time(style.pose_stamp(ns)), 'base'
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = p
            o = pose.pose.orientation
            o.x, o.y, o.z, o.w = q
            msgs.append(('/pose', style.pose_stamp(ns) + 2_000_000, pose))  # arrives late
        if style.gripper_due(ns, last_fingers):
            last_fingers = ns
            js = JointState()
            js.header.stamp = ns_to_time(ns)
            js.name = list(style.joints)
            js.position = style.finger_positions(width)
            msgs.append(('/finger_joint_states', ns + 1_000_000, js))
    msgs.sort(key=lambda x: x[1])
    types = {
        '/wrench': 'geometry_msgs/msg/WrenchStamped',
        '/pose': 'geometry_msgs/msg/PoseStamped',
        '/finger_joint_states': 'sensor_msgs/msg/JointState',
    }
    with BagWriter(out) as writer:
        cid = {t: writer.add_topic(t, mt) for t, mt in types.items()}
        for topic, t, msg in msgs:
            writer.write(cid[topic], t, serialize_message(msg))
    return out


@pytest.fixture(scope='module')
def recordings(tmp_path_factory):
    from kroco_ros.core.recognition.model import SkillModel

    model = SkillModel.load(MODEL)
    reader = BagReader(BAG)
    clean, _, _ = segment_bag(reader)
    real = write_like_a_real_arm(reader, tmp_path_factory.mktemp('real') / 'real_arm')
    return model, clean, [model.label(w).skill for w in clean], real


def _sim_profile():
    return SensorConfig.from_parameters(load_profile(profile_path('sim')))


def test_a_real_arm_recording_gives_the_clean_windows_and_labels_offline(recordings):
    model, clean, clean_skills, real = recordings
    res = label_bag(real, model, config=_sim_profile())
    assert [w.skill for w in res.windows] == clean_skills
    period = float(np.median(np.diff(clean[0].t)))
    for w, c in zip(res.windows, clean):
        # noise and bias move a threshold crossing by a few samples at most
        assert abs(w.start - c.t[0]) <= 5 * period and abs(w.end - c.t[-1]) <= 5 * period
    assert len(res.segments) == len(clean) == len(clean_skills) > 0
    for w, c in zip(res.segments, clean):
        # the sensor-frame wrench is back in the base frame at the TCP: bias and noise apart
        assert np.linalg.norm(w.force.mean(axis=0) - c.force.mean(axis=0)) < 0.4
        assert np.linalg.norm(w.torque.mean(axis=0) - c.torque.mean(axis=0)) < 0.05
    # the fingers' JointState gave the grasp (width alone): hand_over holds the object
    assert any((s.grasp_status == 1).any() for s in res.segments)
    assert not any('dropped' in text for text in res.warnings), res.warnings[:3]


def test_without_its_profile_the_real_arm_recording_is_refused_readably(recordings):
    *_, real = recordings
    out = subprocess.run(
        [KROCO, 'label', str(real), '--segment-only'], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 2 and 'has no topic /gripper' in out.stderr
    assert 'Traceback' not in out.stderr


@pytest.mark.slow
def test_replaying_a_real_arm_recording_through_the_graph_gives_the_clean_labels(
    recordings, tmp_path, ros_context
):
    from conftest import ros_env
    from kroco_msgs.msg import ContactWindow, SkillLabel
    from support.rosutil import Listener, spin_until

    _, clean, clean_skills, real = recordings
    listener = Listener(
        ros_context,
        'real_watcher',
        {'contact_windows': ContactWindow, 'skill_labels': SkillLabel},
        final_only=True,
    )
    node, ex = listener.node, listener.executor
    windows, labels = listener.got['contact_windows'], listener.got['skill_labels']
    env = ros_env(XDG_DATA_HOME=str(tmp_path / 'xdg'))
    graph = subprocess.Popen(
        [KROCO, 'launch', '--no-driver', '--profile', 'sim', '--model', str(MODEL)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
        env=env,
    )
    try:
        assert spin_until(
            ex,
            lambda: (
                node.count_subscribers('contact_windows') >= 2
                and node.count_subscribers('finger_joint_states') >= 1
            ),
            60.0,
        )
        play = subprocess.run(
            [KROCO, 'bag', 'play', str(real), '--rate', '2', '--wait', '30'],
            capture_output=True,
            text=True,
            env=env,
            timeout=300,
        )
        assert play.returncode == 0, play.stdout + play.stderr
        spin_until(ex, lambda: len(labels) >= len(clean), 30.0)
    finally:
        graph.send_signal(2)
        graph.wait(timeout=30)
        listener.close()
    by_id = {lab.window_id: lab.skill for lab in labels}
    assert [by_id[m.id] for m in windows] == clean_skills


# The drivers' own names, frames and QoS (franka_ros2, ur_robot_driver): all reliable.
FRANKA = {
    'franka_robot_state_broadcaster/external_wrench_in_base_frame': ('wrench', 'base'),
    'franka_robot_state_broadcaster/current_pose': ('pose', 'base'),
    'franka_gripper/joint_states': ('fingers', ''),
}
UR = {
    'force_torque_sensor_broadcaster/wrench': ('wrench', 'tool0'),
    'tcp_pose_broadcaster/pose': ('pose', 'base'),
}


@pytest.mark.parametrize(('profile', 'topics', 'fz'), [('franka', FRANKA, -8.0), ('ur', UR, 8.0)])
def test_launch_profile_subscribes_to_the_drivers_topics_with_their_qos(
    profile, topics, fz, tmp_path, ros_context
):
    import rclpy
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from conftest import ros_env
    from kroco_msgs.msg import ContactWindow
    from kroco_ros.messages.convert import ns_to_time
    from support.rosutil import final_only, spin_until

    node = rclpy.create_node('fake_driver', context=ros_context)
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    # The stream goes out in a burst, not at 500 Hz: a history of 10 let a loaded machine's
    # segmenter miss some of it (45 of 600 in one CI run), so the fake driver keeps all.
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    kinds = {'wrench': WrenchStamped, 'pose': PoseStamped, 'fingers': JointState}
    pubs = {kind: node.create_publisher(kinds[kind], t, qos) for t, (kind, _) in topics.items()}
    frames = {kind: frame for _, (kind, frame) in topics.items()}
    windows = []
    node.create_subscription(ContactWindow, 'contact_windows', final_only(windows.append), 100)
    graph = subprocess.Popen(
        [KROCO, 'launch', '--profile', profile, '--no-driver'],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=ros_env(XDG_DATA_HOME=str(tmp_path / 'xdg')),
    )
    try:
        assert spin_until(
            ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()), 60
        )

        def subscribers(t):
            return node.get_subscriptions_info_by_topic('/' + t)

        # The node's name reaches the graph a little after its endpoints: wait for it.
        assert spin_until(
            ex,
            lambda: all(
                [i.node_name for i in subscribers(t)] == ['kroco_segmenter'] for t in topics
            ),
            30,
        )
        for t in topics:
            (info,) = subscribers(t)
            assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
        t0 = node.get_clock().now().nanoseconds
        for k in range(600):  # 500 Hz wrench; pose at 250 Hz with its own stamps; 25 Hz fingers
            ns = t0 + k * 2_000_000
            w = WrenchStamped()
            w.header.stamp, w.header.frame_id = ns_to_time(ns), frames['wrench']
            w.wrench.force.z = fz if 100 <= k < 400 else 0.0
            pubs['wrench'].publish(w)
            if k % 2 == 0:
                p = PoseStamped()
                p.header.stamp, p.header.frame_id = ns_to_time(ns + 500_000), 'base'
                p.pose.orientation.w = 1.0
                pubs['pose'].publish(p)
            if 'fingers' in pubs and k % 20 == 0:
                js = JointState()
                js.header.stamp = ns_to_time(ns)
                js.name = ['fr3_finger_joint1', 'fr3_finger_joint2']
                js.position = [0.04, 0.04]
                pubs['fingers'].publish(js)
            ex.spin_once(timeout_sec=0.0)
        assert spin_until(ex, lambda: len(windows) >= 1, 20.0)
    finally:
        graph.send_signal(2)
        out = graph.communicate(timeout=30)[0]
        ex.shutdown()
        node.destroy_node()
    (win,) = windows
    assert len(win.t) == 300, out
    force = np.frombuffer(win.force, dtype=np.float64).reshape(-1, 3)
    assert np.allclose(force[:, 2], abs(fz))  # the environment pushes up on the robot
    expected_status = -1 if profile == 'franka' else -2  # ur: no gripper source
    assert set(win.grasp_status) == {expected_status}
    if profile == 'franka':
        assert 'teacher' in out  # the estimate's caveat, said loudly


def test_best_effort_sensors_are_matched_by_the_best_effort_option(ros_context, tmp_path):
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from kroco_ros.nodes.segmenter import Segmenter
    from support.rosutil import spin_until

    feeder = rclpy.create_node('best_effort_sensor', context=ros_context)
    pub = feeder.create_publisher(
        WrenchStamped, 'wrench', QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    )
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(feeder)
    for qos, matched in (('reliable', 0), ('best_effort', 1)):
        seg = Segmenter(
            context=ros_context,
            parameter_overrides=[Parameter('sensor_qos', Parameter.Type.STRING, qos)],
        )
        ex.add_node(seg)
        if matched:
            assert spin_until(ex, lambda: pub.get_subscription_count() == 1, 10.0)
        else:
            spin_until(ex, lambda: False, 1.0)  # discovery would have matched by now
            assert pub.get_subscription_count() == 0
        ex.remove_node(seg)
        seg.destroy_node()
    feeder.destroy_node()


def _recorded_label_skills(reader):
    """window id -> skill of the recorded final skill_labels."""
    out = {}
    for _tp, _t, buf in reader.messages(['/skill_labels']):
        m = reader.deserialize(buf, 'kroco_msgs/msg/SkillLabel')
        if not m.provisional:
            out[int(m.window_id)] = m.skill
    return out


def test_the_exact_stamp_recording_gives_the_live_windows_and_labels(recordings):
    # Our driver's shared stamps through the real-timing join: the recorded live graph's
    # windows, sample for sample, and its labels.
    from kroco_ros.messages.convert import msg_to_window

    _, clean, clean_skills, _ = recordings
    reader = BagReader(BAG)
    msgs = [
        reader.deserialize(d, 'kroco_msgs/msg/ContactWindow')
        for _tp, _t, d in reader.messages(['/contact_windows'])
    ]
    msgs = [m for m in msgs if not m.open]  # the closed windows (their updates came before)
    live = [msg_to_window(m) for m in msgs]
    assert len(live) == len(clean) == 8
    for a, b in zip(live, clean):
        for f in ('t', 'position', 'orientation', 'force', 'torque', 'grasp_status'):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
        np.testing.assert_allclose(a.gripper_width, b.gripper_width, atol=1e-6)
    labels = _recorded_label_skills(reader)
    assert [labels[int(m.id)] for m in msgs] == clean_skills
