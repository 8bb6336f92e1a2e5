"""Files a user can hand us, hand-edited, damaged or random: one line naming the file and the
field, non-zero exit, never a traceback (issue 10, items 3 and 5). The Hypothesis suites run
in-process with a bounded number of examples and no per-example deadline."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
from collections import Counter
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import ros_env
from kroco_ros.bags.errors import BagError
from kroco_ros.bags.reader import BagReader
from kroco_ros.core.recognition.dataset import DatasetError, read_dataset
from kroco_ros.core.recognition.model import SkillModel, default_model_path
from kroco_ros.core.recognition.model_file import ModelError
from support.processes import KROCO, executable, own_lines

# Derandomized: each test asserts it saw both outcomes (read / refused), which depends on
# the examples drawn; a fixed sequence keeps that from flaking (as tests/test_stream_robustness).
FILES = settings(
    max_examples=100,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


def _default_arrays():
    with np.load(default_model_path()) as z:
        arrays = {k: z[k] for k in z.files}
    return arrays, json.loads(str(arrays['metadata']))


ARRAYS, META = _default_arrays()


def _model_with(path: Path, **changes) -> Path:
    meta = dict(META, **changes)
    arrays = dict(ARRAYS, metadata=np.array(json.dumps(meta)))
    np.savez(path, **arrays)
    return path


def _one_line(cmd, *words):
    r = subprocess.run([KROCO, *map(str, cmd)], capture_output=True, text=True, timeout=120)
    err = own_lines(r.stderr)
    assert r.returncode != 0, r.stdout
    assert len(err) == 1 and 'Traceback' not in r.stderr, r.stderr
    for w in words:
        assert w in err[0], err[0]
    return err[0]


# -- item 3: the known cases, through the commands ---------------------------------------


@pytest.mark.parametrize(
    ('change', 'words'),
    [
        ({'hyperparameters': [1, 2]}, ('field hyperparameters', 'expected a record')),
        ({'resample_hz': 'fifty'}, ('field resample_hz', "'fifty'")),
        ({'n_training_windows': 'many'}, ('field n_training_windows', "'many'")),
        ({'feature_names': META['feature_names'][::-1]}, ('feature_names', 'another order')),
        ({'hyperparameters': dict(META['hyperparameters'], C=-1)}, ('hyperparameters.C',)),
        ({'model_version': True}, ('field model_version', 'expected an integer')),
        ({'skills': ['juggle']}, ('field skills', "unknown skill 'juggle'")),
    ],
)
def test_hand_edited_model_gives_one_line_in_every_command(tmp_path, change, words):
    path = _model_with(tmp_path / 'm.npz', **change)
    with pytest.raises(ModelError) as e:
        SkillModel.load(path)
    assert str(path) in str(e.value) and '\n' not in str(e.value)
    assert 'version 1 (this kroco_ros computes version 1)' not in str(e.value)
    dataset = tmp_path / 'none.h5'  # never reached: the model is refused first
    _one_line(['evaluate', '--model', path, dataset], str(path), *words)
    _one_line(['launch', '--model', path], str(path), *words)


def test_label_refuses_a_hand_edited_model(tmp_path):
    from support.bags import write_bag

    write_bag(tmp_path / 'b')
    path = _model_with(tmp_path / 'm.npz', resample_hz='fifty')
    _one_line(['label', '--model', path, tmp_path / 'b'], str(path), 'resample_hz')


def test_classifier_node_refuses_a_bad_model_path_in_one_line(tmp_path):
    from conftest import ros_env

    path = _model_with(tmp_path / 'm.npz', n_training_windows='many')
    r = subprocess.run(
        [
            executable('kroco-classifier'),
            '--ros-args',
            '-p',
            f'model_path:={path}',
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=ros_env(),
    )
    assert r.returncode == 2
    out = own_lines(r.stdout + r.stderr)
    assert len(out) == 1 and 'n_training_windows' in out[0] and str(path) in out[0], out


@pytest.mark.parametrize(
    ('text', 'says'),
    [
        ('kroco_segmenter:\n  ros__parameters:\n    force_threshold: [1, 2\n', 'is not YAML:'),
        ('kroco_segmenter:\n  ros__parameters:\n    max_pending: -5\n', 'max_pending = -5'),
    ],
)
def test_a_node_refuses_a_bad_params_file_in_one_line(tmp_path, text, says):
    """Once a traceback (RCLError from rclpy.init, with rcl's own log line) for a file that
    does not parse; now one line naming the file and what the parser said, exit 2."""
    path = tmp_path / 'p.yaml'
    path.write_text(text)
    r = subprocess.run(
        [executable('kroco-segmenter'), '--ros-args', '--params-file', str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        env=ros_env(),
    )
    assert r.returncode == 2
    (line,) = own_lines(r.stdout + r.stderr)
    assert line.startswith('kroco-segmenter: error: ') and says in line, line


def _dataset(path: Path, rows=None, **attrs) -> Path:
    with h5py.File(path, 'w') as f:
        d = f.create_group('data').create_dataset(
            '0', data=np.zeros((40, 15)) if rows is None else rows
        )
        for k, v in {'label': 1, 'label_string': 'press', **attrs}.items():
            d.attrs[k] = v
    return path


@pytest.mark.parametrize(
    ('make', 'words'),
    [
        (lambda p: p.mkdir() or p, ('is a directory',)),
        (lambda p: (p.write_bytes(b'not hdf5 at all'), p)[1], ('not an HDF5 file',)),
        (lambda p: _dataset(p, label='two'), ('/data/0', 'field label', "'two'")),
        (lambda p: _dataset(p, speed='fast'), ('/data/0', 'field speed')),
        (lambda p: _dataset(p, label=42), ('/data/0', 'field label', 'out of range')),
        (
            lambda p: _dataset(p, rows=np.array([['1.0'] * 15] * 3, dtype='S3')),
            ('/data/0', 'expected numbers'),
        ),
    ],
)
def test_bad_dataset_gives_one_line_in_every_command(tmp_path, make, words):
    path = make(tmp_path / 'd.h5')
    for cmd in (
        ['train', path, '-o', tmp_path / 'm.npz'],
        ['evaluate', path],
        ['plot', path, '-o', tmp_path / 'fig'],
    ):
        line = _one_line(cmd, str(path), *words)
        assert 'HDF5-DIAG' not in line and 'H5F' not in line
    assert not (tmp_path / 'm.npz').exists()


def test_a_file_that_is_not_mcap_is_not_called_truncated(tmp_path):
    (tmp_path / 'b').mkdir()
    (tmp_path / 'b' / 'b.mcap').write_text('hi')  # shorter than the MCAP magic
    (tmp_path / 'b' / 'metadata.yaml').write_text(
        'rosbag2_bagfile_information:\n  storage_identifier: mcap\n'
    )
    for cmd in (['bag', 'info'], ['bag', 'play'], ['label', '--segment-only']):
        line = _one_line([*cmd, tmp_path / 'b'], 'not an MCAP file')
        assert 'truncated' not in line


# -- item 5: Hypothesis, random bytes and random field values ----------------------------

JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=8,
)
MODEL_KEYS = sorted(set(META) | {'hyperparameters.C', 'hyperparameters.gamma', 'n_corrections'})


def _must_refuse_cleanly(exc_type, fn, path):
    try:
        fn()
    except exc_type as e:
        msg = str(e)
        assert str(path) in msg and '\n' not in msg, msg
        return False
    return True


@FILES
@given(data=st.binary(max_size=3000), keep_zip_header=st.booleans())
def test_random_bytes_as_a_model_file(tmp_path, data, keep_zip_header):
    path = tmp_path / 'm.npz'
    path.write_bytes((b'PK\x03\x04' if keep_zip_header else b'') + data)
    assert not _must_refuse_cleanly(ModelError, lambda: SkillModel.load(path), path)


def test_random_field_values_in_a_model_file(tmp_path):
    seen: Counter[str] = Counter()

    @FILES
    @given(key=st.sampled_from(MODEL_KEYS), value=JSON, drop=st.booleans())
    def check(key, value, drop):
        meta = json.loads(json.dumps(META))
        head, _, sub = key.partition('.')
        if sub:
            meta[head][sub] = value
        elif drop:
            meta.pop(head, None)
        else:
            meta[head] = value
        path = tmp_path / 'm.npz'
        np.savez(path, **dict(ARRAYS, metadata=np.array(json.dumps(meta))))
        loaded = _must_refuse_cleanly(ModelError, lambda: SkillModel.load(path), path)
        seen['refused' if not loaded else 'dropped' if drop else 'accepted'] += 1
        if loaded and not drop:  # what was accepted is what a model of this kroco_ros has
            assert (
                head not in ('format', 'features_version', 'feature_names')
                or meta[head] == META[head]
            )

    check()
    # Both sides compared: files refused (in one line) and values accepted (and checked).
    assert seen['refused'] > 0 and seen['accepted'] > 0, seen


@FILES
@given(data=st.binary(max_size=3000), hdf5_signature=st.booleans())
def test_random_bytes_as_a_dataset(tmp_path, data, hdf5_signature):
    path = tmp_path / 'd.h5'
    path.write_bytes((b'\x89HDF\r\n\x1a\n' if hdf5_signature else b'') + data)
    assert not _must_refuse_cleanly(DatasetError, lambda: read_dataset(path), path)


ATTR = (
    st.integers(-(2**62), 2**62)
    | st.floats()
    | st.text(st.characters(exclude_characters='\x00'), max_size=30)  # HDF5 cannot store NUL
    | st.binary(max_size=10).filter(lambda b: b'\x00' not in b)
    | st.booleans()
    | st.lists(st.integers(-5, 5), min_size=1, max_size=3).map(np.array)
)


def test_random_attributes_and_arrays_in_a_dataset(tmp_path):
    seen: Counter[str] = Counter()

    @FILES
    @given(
        attrs=st.dictionaries(
            st.sampled_from(['label', 'label_string', 'tool', 'environment', 'hash', 'speed', 'x']),
            ATTR,
            max_size=4,
        ),
        shape=st.sampled_from([(40, 15), (0, 15), (40, 14), (15,), (2, 15)]),
        dtype=st.sampled_from(['f8', 'f4', 'i4', 'S4']),
    )
    def check(attrs, shape, dtype):
        path = tmp_path / 'd.h5'
        with h5py.File(path, 'w') as f:
            d = f.create_group('data').create_dataset('0', data=np.ones(shape, dtype=dtype))
            for k, v in attrs.items():
                d.attrs[k] = v
        ds = read_dataset(path)  # never raises: unusable entries are listed with the reason
        assert len(ds.interactions) + len(ds.skipped) == 1
        seen['read' if ds.interactions else 'skipped'] += 1
        strict = _must_refuse_cleanly(DatasetError, lambda: read_dataset(path, strict=True), path)
        seen['strict read' if strict else 'strict refused'] += 1

    check()
    # Unusable entries met (random attributes seldom make a usable one): listed as skipped,
    # and refused in one line by strict mode.
    assert seen['skipped'] > 0 and seen['strict refused'] > 0, seen


@pytest.fixture(scope='module')
def good_bag(tmp_path_factory):
    from support.bags import write_bag

    path = tmp_path_factory.mktemp('bag') / 'b'
    write_bag(path, chunk_bytes=2048)
    return path


def test_random_bytes_as_a_bag(tmp_path):
    seen: Counter[str] = Counter()

    @FILES
    @given(
        data=st.binary(max_size=2000),
        with_metadata=st.booleans(),
        magic=st.booleans(),
        storage=st.sampled_from(['mcap', 'sqlite3']),
    )
    def check(data, with_metadata, magic, storage):
        bag = tmp_path / 'b'
        shutil.rmtree(bag, ignore_errors=True)
        bag.mkdir()
        if storage == 'mcap':
            (bag / 'b.mcap').write_bytes((b'\x89MCAP0\r\n' if magic else b'') + data)
        else:
            (bag / 'b.db3').write_bytes((b'SQLite format 3\x00' if magic else b'') + data)
        if with_metadata:
            (bag / 'metadata.yaml').write_bytes(data[:200])
        elif storage == 'sqlite3':
            (bag / 'metadata.yaml').write_text(
                'rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: sqlite3\n'
                '  relative_file_paths: [b.db3]\n'
            )
        read = _must_refuse_cleanly(BagError, lambda: BagReader(bag), bag)
        seen['read' if read else 'refused'] += 1

    check()
    assert seen['refused'] > 0, seen  # the one-line refusals were checked


def test_damaged_bag_is_read_or_refused(tmp_path, good_bag):
    from kroco_ros.bags.offline import label_bag
    from kroco_ros.core.recognition.segmentation import SegmentationParams

    seen: Counter[str] = Counter()

    @FILES
    @given(
        cut=st.floats(0.0, 1.0),
        flips=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255))),
        finished=st.booleans(),
    )
    def check(cut, flips, finished):
        bag = tmp_path / 'b'
        shutil.rmtree(bag, ignore_errors=True)
        shutil.copytree(good_bag, bag)
        if not finished:  # a recorder killed: no metadata, its complete chunks are read
            (bag / 'metadata.yaml').unlink()
        data = bytearray((bag / 'b.mcap').read_bytes())
        for where, byte in flips:
            data[int(where * (len(data) - 1))] = byte
        (bag / 'b.mcap').write_bytes(bytes(data[: max(1, int(cut * len(data)))]))
        if _must_refuse_cleanly(BagError, lambda: BagReader(bag), bag):
            seen['read'] += 1
            out, err = io.StringIO(), io.StringIO()
            with redirect_stdout(out), redirect_stderr(err):
                _must_refuse_cleanly(
                    BagError, lambda: label_bag(bag, None, SegmentationParams()), bag
                )
        else:
            seen['refused'] += 1

    check()
    # Both met: damage the reader refuses, and damaged bags read and labelled.
    assert seen['read'] > 0 and seen['refused'] > 0, seen


@FILES
@given(
    payloads=st.lists(
        st.tuples(st.sampled_from(['/wrench', '/pose', '/gripper']), st.binary(max_size=120)),
        min_size=1,
        max_size=30,
    )
)
def test_random_message_bytes_in_a_well_formed_bag(tmp_path, payloads):
    """A bag whose records are sound but whose CDR payloads are random: the offline
    labeller reads it or refuses it in one line, never a traceback."""
    from kroco_ros.bags.offline import label_bag
    from kroco_ros.bags.writer import BagWriter
    from kroco_ros.core.recognition.segmentation import SegmentationParams
    from kroco_ros.messages.topics import CONTRACT_TOPICS

    bag = tmp_path / 'b'
    shutil.rmtree(bag, ignore_errors=True)
    with BagWriter(bag) as w:
        cids = {}
        for i, (topic, data) in enumerate(payloads):
            if topic not in cids:
                cids[topic] = w.add_topic(topic, CONTRACT_TOPICS[topic[1:]])
            w.write(cids[topic], 10**18 + i * 10**7, data)
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        _must_refuse_cleanly(BagError, lambda: label_bag(bag, None, SegmentationParams()), bag)


@pytest.mark.parametrize('model', ['', '/nonexistent/policy.npz', 'not-a-policy'])
def test_a_policy_model_that_does_not_load_is_one_line_and_exit_2(tmp_path, model):
    if model == 'not-a-policy':
        model = str(tmp_path / 'x.npz')
        (tmp_path / 'x.npz').write_bytes(b'junk')
    args = [sys.executable, '-m', 'kroco_ros.nodes.policy']
    if model:  # none at all: the parameter unset
        args += ['--ros-args', '-p', f'model_path:={model}']
    p = subprocess.run(args, env=ros_env(), capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    lines = [line for line in p.stdout.splitlines() if 'error' in line]
    assert len(lines) == 1 and lines[0].startswith('kroco-policy: error:'), p.stdout + p.stderr
    assert 'Traceback' not in p.stderr
