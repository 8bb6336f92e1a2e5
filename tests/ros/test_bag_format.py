"""Bags on disk, no ROS graph: what the writer stores is readable by other readers, and
bad bags are refused in one line before anything is used."""

import numpy as np
import pytest

from kroco_ros.bags.errors import BagContentError, BagCorruptError, BagNotFoundError
from kroco_ros.bags.reader import BagReader
from kroco_ros.bags.writer import BagWriter
from kroco_ros.messages.topics import CONTRACT_TOPICS
from support.bags import contract_messages, write_bag
from support.cli import run_kroco


@pytest.fixture(scope='module')
def mcap_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('bags') / 'session'
    return path, write_bag(path)


def _same_fields(decoded, original, name=''):
    """Compare a rosbags-decoded message with the rclpy original, field by field."""
    for field in original.get_fields_and_field_types():
        a, b = getattr(decoded, field), getattr(original, field)
        if hasattr(b, 'get_fields_and_field_types'):
            _same_fields(a, b, f'{name}.{field}')
        elif isinstance(a, np.ndarray) or not isinstance(b, (str, int, float, bool)):
            assert (
                np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
                if len(b) and not isinstance(b[0], str)
                else list(a) == list(b)
            ), f'{name}.{field}'
        else:
            assert a == pytest.approx(b) if isinstance(b, float) else a == b, f'{name}.{field}'


def test_anyreader_decodes_every_message_from_the_stored_definitions_alone(mcap_bag):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path, messages = mcap_bag
    store = get_typestore(Stores.ROS2_JAZZY)  # knows nothing of kroco_msgs
    assert 'kroco_msgs/msg/ContactWindow' not in store.types
    with AnyReader([path], default_typestore=store) as r:
        assert {c.topic: c.msgtype for c in r.connections} == {
            t: CONTRACT_TOPICS[t[1:]] for t, _, _ in messages
        }
        got = [(c.topic, t, r.deserialize(raw, c.msgtype)) for c, t, raw in r.messages()]
    assert [(t, s) for t, s, _ in got] == [(t, s) for t, s, _ in messages]
    kroco = 0
    for (_, _, dec), (topic, _, orig) in zip(got, messages):
        _same_fields(dec, orig, topic)
        kroco += dec.__msgtype__.startswith('kroco_msgs/')
    assert kroco == 300 + 4


def test_mcap_library_reads_it_and_its_schemas_decode_every_kroco_message(mcap_bag):
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    path, messages = mcap_bag
    with open(path / f'{path.name}.mcap', 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert reader.get_header().profile == 'ros2'
        assert summary.statistics.message_count == len(messages)
        assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
        decoded = []
        stores = {}
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            if schema.id in stores:
                decoded.append(
                    (channel.topic, stores[schema.id].deserialize_cdr(message.data, schema.name))
                )
                continue
            # A type store built from nothing but this file's schema text.
            store = stores[schema.id] = get_typestore(Stores.EMPTY)
            name, text = schema.name, schema.data.decode()
            types = {}
            for part in text.split('=' * 80 + '\n'):
                if part.startswith('MSG: '):
                    head, _, part = part.partition('\n')
                    name = (
                        head[5:].strip().replace('/', '/msg/', 1)
                        if '/msg/' not in head
                        else head[5:].strip()
                    )
                types.update(get_types_from_msg(part, name))
            store.register(types)
            decoded.append((channel.topic, store.deserialize_cdr(message.data, schema.name)))
    kroco = [(t, d) for t, d in decoded if d.__msgtype__.startswith('kroco_msgs/')]
    assert len(kroco) == 300 + 4
    originals = [(t, m) for t, _, m in messages if type(m).__module__.startswith('kroco_msgs')]
    assert len(originals) == len(kroco)
    for (t1, d), (t2, m) in zip(kroco, originals):
        assert t1 == t2
        _same_fields(d, m, t1)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_our_reader_gives_back_the_exact_bytes_in_time_order(tmp_path, storage):
    messages = write_bag(tmp_path / 'b', storage)
    data = write_bag.data
    r = BagReader(tmp_path / 'b')
    assert r.info.storage == storage and not r.info.unfinished
    assert [(t, s, d) for t, s, d in r.messages()] == [
        (t, s, d) for (t, s, _), d in zip(messages, data)
    ]
    assert r.info.topic('wrench').count == 300 and r.info.topic('/annotations').count == 1
    r.check_contract(required=['wrench', 'pose', 'gripper'])


def test_sqlite3_bag_is_compressed_and_read_by_anyreader(tmp_path):
    from rosbags.highlevel import AnyReader

    write_bag(tmp_path / 'b', 'sqlite3')
    with AnyReader([tmp_path / 'b']) as r:
        assert r.message_count == 4 * 300 + 4
        assert r.readers[0].compression_mode == 'message'


def test_info_prints_topics_types_counts_duration_and_storage(mcap_bag):
    path, _ = mcap_bag
    code, text, err = run_kroco('bag', 'info', path)
    assert code == 0, err
    assert 'storage:      mcap' in text and 'zstd' in text and 'complete' in text
    assert 'duration:     2.' in text
    rows = {line.split()[0]: line.split() for line in text.splitlines() if line.startswith('/')}
    assert rows['/wrench'][1:3] == ['geometry_msgs/msg/WrenchStamped', '300']
    assert rows['/skill_labels'][1:3] == ['kroco_msgs/msg/SkillLabel', '1']
    assert len(rows) == 8


def test_offline_windows_are_the_offline_rule_on_the_same_stream(mcap_bag):
    """kroco label's windows equal core.recognition.segmentation.segment() on the decoded samples."""
    from kroco_ros.bags.offline import label_bag
    from kroco_ros.core.recognition.segmentation import segment
    from kroco_ros.core.samples import Samples

    path, messages = mcap_bag
    res = label_bag(path, model=None)
    w = [m for t, _, m in messages if t == '/wrench']
    p = [m for t, _, m in messages if t == '/pose']
    g = [m for t, _, m in messages if t == '/gripper']
    s = Samples(
        np.array([(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) * 1e-9 for m in w]),
        np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in p]),
        np.array([[0, 0, 0, 1.0] for _ in p]),
        np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in w]),
        np.array([[m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] for m in w]),
        np.array([m.width for m in g]),
        np.array([m.grasp_status for m in g], dtype=np.int8),
    )
    expected = segment(s)
    assert len(expected) == 2
    assert [x.samples for x in res.windows] == [len(e) for e in expected]
    assert np.allclose(
        [(x.start, x.end) for x in res.windows],
        [(e.t[0], e.t[-1]) for e in expected],
        rtol=0,
        atol=1e-6,
    )
    assert [x.truth for x in res.windows] == ['press', '']  # the annotation spans second 0..1
    assert len(res.segments) == len(expected) == 2
    for a, b in zip(res.segments, expected):
        assert np.array_equal(a.force, b.force) and np.array_equal(a.grasp_status, b.grasp_status)


# -- unfinished bags (recorder killed) -------------------------------------------------


def test_unfinished_mcap_reads_back_everything_up_to_the_last_flushed_chunk(tmp_path, mcap_bag):
    from rclpy.serialization import serialize_message

    _, messages = mcap_bag
    w = BagWriter(tmp_path / 'b', flush_interval_s=1e9)
    cids = {}
    for k, (topic, t, msg) in enumerate(messages):
        if topic not in cids:
            cids[topic] = w.add_topic(topic, CONTRACT_TOPICS[topic.lstrip('/')])
        w.write(cids[topic], t, serialize_message(msg))
        if k == 599:
            w.flush()
            first = (tmp_path / 'b' / 'b.mcap').stat().st_size
    w.flush()  # a second chunk reaches the file, then the kill cuts it in the middle
    mcap = tmp_path / 'b' / 'b.mcap'
    second = mcap.stat().st_size
    del w
    with open(mcap, 'r+b') as f:
        f.truncate((first + second) // 2)
    r = BagReader(tmp_path / 'b')
    assert r.info.unfinished and r.info.lost_bytes > 0 and 'unfinished' in r.info.warnings[0]
    assert [(t, s) for t, s, _ in r.messages()] == [(t, s) for t, s, _ in messages[:600]]
    code, text, _ = run_kroco('bag', 'info', tmp_path / 'b')
    assert code == 0 and 'UNFINISHED' in text and 'messages:     600' in text
    # kroco bag repair makes it a complete bag that any rosbag2 reader opens.
    from rosbags.highlevel import AnyReader

    code, text, err = run_kroco('bag', 'repair', tmp_path / 'b', tmp_path / 'fixed')
    assert code == 0, err
    assert 'wrote 600 messages' in text
    with AnyReader([tmp_path / 'fixed']) as any_reader:
        assert [(c.topic, t, bytes(d)) for c, t, d in any_reader.messages()] == [
            (t, s, d) for t, s, d in r.messages()
        ]


# -- bad input: one readable line, non-zero exit ------------------------------------------


def _cli(*args):
    code, out, err = run_kroco(*args)
    return code, err.strip().splitlines(), out


def _assert_refused(args, *words):
    rc, err, out = _cli(*args)
    assert rc != 0, out
    assert len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]
    assert 'published' not in out and 'playing' not in out


def test_missing_path_is_refused_by_every_command(tmp_path):
    for cmd in (['label'], ['bag', 'info'], ['bag', 'play']):
        _assert_refused([*cmd, tmp_path / 'nope'], 'no such file')


def test_truncated_bag_is_refused(tmp_path):
    write_bag(tmp_path / 'b')
    mcap = tmp_path / 'b' / 'b.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    for cmd in (['label', '--segment-only'], ['bag', 'info'], ['bag', 'play']):
        _assert_refused([*cmd, tmp_path / 'b'], 'truncated')
    with pytest.raises(BagCorruptError):
        BagReader(tmp_path / 'b')


def test_corrupt_chunk_is_refused(tmp_path):
    write_bag(tmp_path / 'b', chunk_bytes=4096)
    mcap = tmp_path / 'b' / 'b.mcap'
    from mcap.reader import make_reader

    with open(mcap, 'rb') as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) > 2
    data = bytearray(mcap.read_bytes())
    mid = chunks[-2].chunk_start_offset + chunks[-2].chunk_length // 2  # a later chunk
    data[mid : mid + 64] = bytes(64)
    mcap.write_bytes(bytes(data))
    for cmd in (['label', '--segment-only'], ['bag', 'play']):
        _assert_refused([*cmd, tmp_path / 'b'], 'corrupt')


def test_not_a_bag_is_refused(tmp_path):
    (tmp_path / 'empty').mkdir()
    _assert_refused(['label', tmp_path / 'empty'], 'not a rosbag2 bag')
    (tmp_path / 'x.mcap').write_bytes(b'hello world, not an mcap file at all')
    _assert_refused(['bag', 'info', tmp_path / 'x.mcap'], 'corrupt')


def test_bag_without_sensor_topics_is_refused_by_label(tmp_path):
    write_bag(tmp_path / 'b', messages=[m for m in contract_messages(20) if m[0] != '/pose'])
    _assert_refused(['label', '--segment-only', tmp_path / 'b'], 'no topic /pose')
    rc, _, _ = _cli('bag', 'info', tmp_path / 'b')
    assert rc == 0  # info shows what is there


def _write_raw_mcap(path, schema_name, schema_text, topic='/gripper'):
    """An MCAP bag made with the mcap library directly, as a foreign tool might."""
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message

    from kroco_msgs.msg import GripperState

    path.mkdir()
    with open(path / f'{path.name}.mcap', 'wb') as f:
        w = Writer(f)
        w.start(profile='ros2', library='test')
        sid = w.register_schema(schema_name, 'ros2msg', schema_text.encode())
        cid = w.register_channel(topic, 'cdr', sid)
        for k in range(5):
            g = GripperState(width=0.5)
            g.header.stamp.sec = k
            w.add_message(cid, k * 10**9, serialize_message(g), k * 10**9)
        w.finish()


def test_bag_without_type_definitions_is_refused(tmp_path):
    _write_raw_mcap(tmp_path / 'b', 'kroco_msgs/msg/GripperState', '')
    with pytest.raises(BagContentError, match='no message definition'):
        BagReader(tmp_path / 'b').check_contract()
    _assert_refused(['bag', 'play', tmp_path / 'b'], 'no message definition')


def test_type_other_than_the_contract_is_refused(tmp_path):
    # Same type name, another definition (an old kroco_msgs): the hash differs.
    _write_raw_mcap(
        tmp_path / 'old',
        'kroco_msgs/msg/GripperState',
        'std_msgs/Header header\nfloat64 width\n'
        + '=' * 80
        + '\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n'
        + '=' * 80
        + '\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n',
    )
    _assert_refused(['bag', 'play', tmp_path / 'old'], 'differs from the contract')
    # Another type on a contract topic.
    w = BagWriter(tmp_path / 'x')
    w.add_topic('/gripper', 'geometry_msgs/msg/PoseStamped')
    w.close()
    with pytest.raises(BagContentError, match='contract says kroco_msgs/msg/GripperState'):
        BagReader(tmp_path / 'x').check_contract()
    _assert_refused(['bag', 'play', tmp_path / 'x'], 'contract says')


def test_writer_never_overwrites(tmp_path):
    from kroco_ros.bags.errors import BagWriteError

    (tmp_path / 'b').mkdir()
    with pytest.raises(BagWriteError, match='exists already'):
        BagWriter(tmp_path / 'b')
    with pytest.raises(BagNotFoundError):
        BagReader(tmp_path / 'missing')


def test_bag_play_leaves_the_graphs_own_outputs_out_unless_asked(tmp_path):
    """Issue 20 item 6: a recording played into a running graph must not bring its old
    windows, labels and corrections with it (a graph would label every contact twice)."""
    from kroco_ros.messages.topics import GRAPH_OUTPUTS

    messages = write_bag(tmp_path / 'b')
    outputs = sum(1 for topic, _, _ in messages if topic.lstrip('/') in GRAPH_OUTPUTS)
    assert outputs > 0 and outputs < len(messages)
    code, out, err = run_kroco('bag', 'play', tmp_path / 'b', '--rate', '20', '--wait', '0')
    assert code == 0, err
    assert 'left out contact_windows' in err and 'skill_labels' in err
    assert f'published {len(messages) - outputs} messages' in out
    code, out, err = run_kroco(
        'bag', 'play', tmp_path / 'b', '--rate', '20', '--wait', '0', '--all'
    )
    assert code == 0 and 'left out' not in err and f'published {len(messages)} messages' in out
