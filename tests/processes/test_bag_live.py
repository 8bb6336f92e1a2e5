"""Recording and replaying a running graph: `kroco bag record` and `kroco bag play` as
processes, a small rclpy publisher as the graph. Nothing timed: the assertions are on
what arrives, in what order, and what a stopped recorder leaves behind."""

import signal
import sys

import pytest

pytest.importorskip('rclpy')

from support.processes import KROCO, Proc
from support.rosutil import spin_until

pytestmark = pytest.mark.slow
SENSORS = ('wrench', 'pose', 'gripper')

# Publishes wrench, pose and gripper with shared stamps k * 5 ms, sample k carrying k
# in its values, once every topic has a subscriber; N < 0 publishes until killed.
PUBLISHER = r"""
import sys, time
import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from kroco_msgs.msg import GripperState
rate, n = float(sys.argv[1]), int(sys.argv[2])
rclpy.init()
node = rclpy.create_node('bag_test_publisher')
pubs = [node.create_publisher(c, t, 1000) for c, t in
        ((WrenchStamped, 'wrench'), (PoseStamped, 'pose'), (GripperState, 'gripper'))]
# Every subscriber matched from this side, as `kroco bag play` waits: reliable delivery then
# resends what a subscriber that matched this side a little later missed (the history holds
# the whole of a short run, 5 s of a long one), so no sleep for discovery.
while min(p.get_subscription_count() for p in pubs) == 0:
    time.sleep(0.01)  # polling the condition
t0 = time.monotonic()
k = 0
while n < 0 or k < n:
    ns = 1_000_000_000 + k * 5_000_000
    w, p, g = WrenchStamped(), PoseStamped(), GripperState()
    for m in (w, p, g):
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        m.header.frame_id = 'base'
    w.wrench.force.z = float(k)
    p.pose.position.x = float(k)
    p.pose.orientation.w = 1.0
    g.width = 0.5
    for pub, m in zip(pubs, (w, p, g)):
        pub.publish(m)
    k += 1
    time.sleep(max(0.0, t0 + k / rate - time.monotonic()))
for p in pubs:
    p.wait_for_all_acked()
print('published', k, flush=True)
"""


@pytest.fixture
def procs():
    started = []

    def start(args):
        started.append(Proc(args))
        return started[-1]

    yield start
    for p in started:
        p.kill()


def _publisher(procs, tmp_path, rate=200, n=300):
    script = tmp_path / 'publisher.py'
    script.write_text(PUBLISHER)
    return procs([sys.executable, str(script), str(rate), str(n)])


def _record(procs, path, *extra):
    rec = procs([KROCO, 'bag', 'record', str(path), '--topics', *SENSORS, *extra])
    rec.wait_line('recording')
    return rec


def _values(bag_path):
    """Per sensor topic: the k carried by each message, in order."""
    from kroco_ros.bags.reader import BagReader

    r = BagReader(bag_path)
    out = {t: [] for t in SENSORS}
    for topic, _, data in r.messages():
        m = r.deserialize(data, r.info.topic(topic).msgtype)
        name = topic.lstrip('/')
        out[name].append(
            int(m.wrench.force.z)
            if name == 'wrench'
            else int(m.pose.position.x)
            if name == 'pose'
            else m.header.stamp.sec * 200 + m.header.stamp.nanosec // 5_000_000 - 200
        )
    return r, out


def test_record_then_play_reproduces_every_message_and_publishes_the_clock(
    procs, tmp_path, ros_context
):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from kroco_ros.bags.reader import BagReader

    # 1. A live publisher recorded: every message, in order, raw bytes.
    rec = _record(procs, tmp_path / 'a')
    pub = _publisher(procs, tmp_path, n=300)
    assert pub.finish() == 0
    rec.p.send_signal(signal.SIGINT)
    assert rec.finish() == 0
    assert rec.wait_line('recorded').startswith('recorded 900 messages')
    a, values = _values(tmp_path / 'a')
    assert not a.info.unfinished
    assert values == {t: list(range(300)) for t in SENSORS}

    # 2. Played at 4x into a second recorder, /clock watched here.
    from rclpy.parameter import Parameter

    # A node on simulated time, as the graph's nodes would run against a replay.
    node = rclpy.create_node(
        'clock_watcher',
        context=ros_context,
        parameter_overrides=[Parameter('use_sim_time', value=True)],
    )
    clock = []
    node.create_subscription(Clock, '/clock', clock.append, 100)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    rec2 = _record(procs, tmp_path / 'b')
    play = procs(
        [KROCO, 'bag', 'play', str(tmp_path / 'a'), '--rate', '4', '--clock', '200', '--wait', '20']
    )
    while play.p.poll() is None:
        ex.spin_once(timeout_sec=0.01)
    # The last /clock messages may still be on their way, to the watcher and the node's clock.
    spin_until(ex, lambda: len(clock) > 10 and node.get_clock().now().nanoseconds > 0)
    assert play.finish() == 0, play.lines
    rec2.p.send_signal(signal.SIGINT)
    assert rec2.finish() == 0
    b = BagReader(tmp_path / 'b')
    for t in SENSORS:  # the stored CDR bytes, unchanged, in the recorded order
        assert [d for _, _, d in b.messages([t])] == [d for _, _, d in a.messages([t])]
    # Recording time on /clock: within the recording, never going back.
    assert len(clock) > 10
    times = [c.clock.sec * 10**9 + c.clock.nanosec for c in clock]
    assert times == sorted(times)
    assert a.info.start_ns <= times[0] and times[-1] <= a.info.end_ns
    assert a.info.start_ns <= node.get_clock().now().nanoseconds <= a.info.end_ns
    ex.shutdown()
    node.destroy_node()


def test_sqlite3_recording_and_playing_only_some_topics(procs, tmp_path):
    from rosbags.highlevel import AnyReader

    from kroco_ros.bags.reader import BagReader

    rec = _record(procs, tmp_path / 'a', '--storage', 'sqlite3')
    assert _publisher(procs, tmp_path, n=200).finish() == 0
    rec.p.send_signal(signal.SIGTERM)  # SIGTERM closes the bag as SIGINT does
    assert rec.finish() == 0
    a, values = _values(tmp_path / 'a')
    assert a.info.storage == 'sqlite3' and values == {t: list(range(200)) for t in SENSORS}
    with AnyReader([tmp_path / 'a']) as r:
        assert r.message_count == 600
    rec2 = _record(procs, tmp_path / 'b')
    play = procs(
        [
            KROCO,
            'bag',
            'play',
            str(tmp_path / 'a'),
            '--topics',
            'wrench',
            '--rate',
            '5',
            '--wait',
            '20',
        ]
    )
    assert play.finish() == 0, play.lines
    rec2.p.send_signal(signal.SIGINT)
    assert rec2.finish() == 0
    b = BagReader(tmp_path / 'b')
    assert [t.name for t in b.info.topics] == ['/wrench']
    assert [d for _, _, d in b.messages()] == [d for _, _, d in a.messages(['wrench'])]


def test_loop_starts_the_recording_again(procs, tmp_path):
    from kroco_ros.bags.reader import BagReader

    rec = _record(procs, tmp_path / 'a')
    assert _publisher(procs, tmp_path, n=100).finish() == 0
    rec.p.send_signal(signal.SIGINT)
    assert rec.finish() == 0
    # The second recorder stops itself after 250 wrench messages: 2.5 passes of the loop.
    rec2 = _record(procs, tmp_path / 'b', '--stop-after', 'wrench', '250', '--linger', '0')
    play = procs(
        [
            KROCO,
            'bag',
            'play',
            str(tmp_path / 'a'),
            '--loop',
            '--rate',
            '5',
            '--topics',
            'wrench',
            '--wait',
            '20',
        ]
    )
    assert rec2.finish(timeout=60) == 0
    play.p.send_signal(signal.SIGINT)
    assert play.finish() == 0
    once = [d for _, _, d in BagReader(tmp_path / 'a').messages(['wrench'])]
    got = [d for _, _, d in BagReader(tmp_path / 'b').messages(['wrench'])]
    assert len(once) == 100 and len(got) >= 250
    assert got[:250] == (once * 3)[:250]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGKILL])
def test_a_stopped_recorder_leaves_a_bag_that_reads_back_to_its_last_chunk(procs, tmp_path, sig):
    from rosbags.highlevel import AnyReader

    rec = _record(procs, tmp_path / 'bag', '--flush-interval', '0.2', '-v')
    pub = _publisher(procs, tmp_path, n=-1)
    flushed = int(rec.wait_line('flushed', count=3).split()[1])
    rec.p.send_signal(sig)
    rec.finish()
    last = max(int(x.split()[1]) for x in rec.lines if x.startswith('flushed'))
    assert last >= flushed
    pub.kill()
    r, values = _values(tmp_path / 'bag')
    n = r.info.message_count
    assert n >= last > 0
    # What was read is a gap-free prefix of what was published, on every topic.
    for t in SENSORS:
        assert values[t] == list(range(len(values[t])))
        assert len(values[t]) >= last // 3 - 1
    if sig == signal.SIGINT:
        assert not r.info.unfinished
        assert rec.wait_line('recorded').startswith(f'recorded {n} messages')
        with AnyReader([tmp_path / 'bag']) as any_reader:  # a complete rosbag2 bag
            assert any_reader.message_count == n
    else:
        assert r.info.unfinished and not (tmp_path / 'bag' / 'metadata.yaml').exists()
        from kroco_ros.bags.repair import repair_bag

        repair_bag(tmp_path / 'bag', tmp_path / 'fixed')
        with AnyReader([tmp_path / 'fixed']) as any_reader:
            assert any_reader.message_count == n


def test_playing_a_bad_bag_publishes_nothing(procs, tmp_path, ros_context):
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor

    from support.bags import write_bag

    write_bag(tmp_path / 'b')
    mcap = tmp_path / 'b' / 'b.mcap'
    from mcap.reader import make_reader

    with open(mcap, 'rb') as f:
        chunk = make_reader(f).get_summary().chunk_indexes[-1]
    data = bytearray(mcap.read_bytes())
    mid = chunk.chunk_start_offset + chunk.chunk_length // 2  # damage inside the data
    data[mid : mid + 32] = bytes(32)
    mcap.write_bytes(bytes(data))
    node = rclpy.create_node('bad_bag_watcher', context=ros_context)
    got = []
    node.create_subscription(WrenchStamped, '/wrench', got.append, 100)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    play = procs([KROCO, 'bag', 'play', str(tmp_path / 'b'), '--wait', '0'])
    seen_publisher = False
    while play.p.poll() is None:
        ex.spin_once(timeout_sec=0.01)
        seen_publisher |= node.count_publishers('/wrench') > 0
    assert play.finish() != 0
    assert len(play.lines) == 1 and 'corrupt' in play.lines[0]
    spin_until(ex, lambda: bool(got), 0.5)
    assert got == [] and not seen_publisher
    ex.shutdown()
    node.destroy_node()


@pytest.fixture
def small_disk(small_filesystem):
    """A 256 KiB tmpfs: a disk that fills up (needs root and mount; skipped otherwise)."""
    return small_filesystem('256k')


def test_a_full_disk_under_the_recorder_is_one_warning_and_the_bag_stays_readable(
    procs, tmp_path, small_disk
):
    bag = small_disk / 'bag'
    rec = _record(procs, bag, '--flush-interval', '0.2', '--no-compression')
    pub = _publisher(procs, tmp_path, rate=1000, n=-1)
    rc = rec.finish(timeout=120)  # ends by itself once the disk is full
    pub.kill()
    out = ''.join(rec.lines)
    assert rc == 1, out
    assert 'Traceback' not in out, out
    warnings = [x for x in rec.lines if x.startswith('warning:')]
    assert len(warnings) == 1 and 'No space left on device' in warnings[0], out
    r, values = _values(bag)  # readable: every message up to the last complete chunk
    assert r.info.unfinished and r.info.message_count > 0
    for t in SENSORS:
        assert values[t] == list(range(len(values[t])))
