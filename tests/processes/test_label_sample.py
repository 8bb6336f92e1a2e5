"""The shipped teaching session, labelled three ways: as recorded live, replayed through
the segmenter and classifier processes, and by `kroco label` without a graph. All three
give the same contact windows (boundaries within one sample) and the same labels."""

import json
import subprocess
from pathlib import Path

import pytest

from kroco_ros.bags.offline import label_bag
from kroco_ros.bags.reader import BagReader
from kroco_ros.core.skills import SKILLS
from support.processes import KROCO

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT / 'bags' / 'teaching_session'
MODEL = ROOT / 'bags' / 'teaching_session_model.npz'

pytestmark = pytest.mark.skipif(not BAG.exists(), reason='bags/teaching_session not shipped')


@pytest.fixture(scope='module')
def offline():
    from kroco_ros.core.recognition.model import SkillModel

    reader = BagReader(BAG)
    return reader, label_bag(BAG, SkillModel.load(MODEL), reader=reader)


def _sample_period(res):
    """One sample, from the header stamps (log times can run slower than the stamps)."""
    import numpy as np

    return float(np.median(np.concatenate([np.diff(w.t) for w in res.segments])))


def test_the_session_demonstrates_all_eight_skills_and_each_gets_a_window(offline):
    reader, res = offline
    assert sorted(a.skill for a in res.annotations) == sorted(SKILLS)
    assert sorted(w.truth for w in res.windows) == sorted(SKILLS)
    assert reader.info.size_bytes < 8 * 2**20


def test_offline_windows_and_labels_are_the_recorded_live_ones(offline):
    reader, res = offline
    live_windows = res.recorded_windows
    assert len(live_windows) == len(res.windows) == 8
    period = _sample_period(res)
    for w, (wid, start, end) in zip(res.windows, live_windows):
        assert abs(w.start - start) <= period and abs(w.end - end) <= period
        assert w.live_id == wid
        skill, confidence = res.recorded_labels[wid]
        assert w.skill == skill
        assert w.confidence == pytest.approx(confidence, abs=1e-5)
    # The unfamiliar flag and novelty, live and offline alike.
    live = {}
    for _tp, _t, data in reader.messages(['/skill_labels']):
        m = reader.deserialize(data, 'kroco_msgs/msg/SkillLabel')
        if not m.provisional:
            live[int(m.window_id)] = m
    for w in res.windows:
        assert w.novelty == pytest.approx(live[w.live_id].novelty, abs=1e-5)
        assert w.unfamiliar == live[w.live_id].unfamiliar


def test_kroco_label_prints_one_line_per_window_and_writes_json(tmp_path, offline):
    _, res = offline
    out = subprocess.run(
        [KROCO, 'label', str(BAG), '--model', str(MODEL), '--json', str(tmp_path / 'l.json')],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    rows = [
        line.split()
        for line in out.stdout.splitlines()
        if line.strip()[:1].isdigit() and not line.startswith('8 contact')
    ]
    assert [int(r[0]) for r in rows] == list(range(1, 9))
    assert [r[5] for r in rows] == [w.skill for w in res.windows]
    assert 'accuracy against annotations' in out.stdout
    doc = json.loads((tmp_path / 'l.json').read_text())
    assert [w['skill'] for w in doc['windows']] == [w.skill for w in res.windows]
    assert [w['truth'] for w in doc['windows']] == [w.truth for w in res.windows]


@pytest.mark.slow
def test_replay_through_segmenter_and_classifier_gives_the_same_answer(
    offline, tmp_path, ros_context
):
    from conftest import ros_env
    from kroco_msgs.msg import ContactWindow, SkillLabel
    from kroco_ros.messages.convert import time_to_ns
    from support.rosutil import Listener

    _reader, res = offline
    listener = Listener(
        ros_context,
        'replay_watcher',
        {'contact_windows': ContactWindow, 'skill_labels': SkillLabel},
        final_only=True,
    )
    node, ex = listener.node, listener.executor
    windows, labels = listener.got['contact_windows'], listener.got['skill_labels']
    env = ros_env(XDG_DATA_HOME=str(tmp_path / 'xdg'))
    graph = subprocess.Popen(
        [KROCO, 'launch', '--no-driver', '--model', str(MODEL)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
        env=env,
    )
    try:
        # Segmenter and classifier both listening before the first sample is played.
        from support.rosutil import spin_until

        assert spin_until(
            ex,
            lambda: (
                node.count_subscribers('contact_windows') >= 2
                and node.count_subscribers('wrench') >= 1
            ),
            60.0,
        )
        # 2x: well inside what the segmenter takes even on a busy machine (7x measured
        # on an idle one, bench/bench_replay.py), so the test checks sameness, not speed.
        play = subprocess.Popen(
            [
                KROCO,
                'bag',
                'play',
                str(BAG),
                '--rate',
                '2',
                '--topics',
                'wrench',
                'pose',
                'gripper',
                '--wait',
                '30',
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
        )
        while play.poll() is None:
            ex.spin_once(timeout_sec=0.01)
        out = play.stdout.read()
        assert play.returncode == 0, out
        assert 'no subscriber' not in out
        # The last window closes 250 ms after its contact ends, then it is labelled.
        spin_until(ex, lambda: len(labels) >= len(res.windows), 20.0)
    finally:
        graph.send_signal(2)
        graph.wait(timeout=30)
        listener.close()
    period = _sample_period(res)
    assert len(windows) == len(res.windows) > 0
    for m, w in zip(windows, res.windows):
        assert abs(time_to_ns(m.start) * 1e-9 - w.start) <= period
        assert abs(time_to_ns(m.end) * 1e-9 - w.end) <= period
        assert len(m.t) == w.samples
    by_id = {lab.window_id: lab for lab in labels}
    assert [by_id[m.id].skill for m in windows] == [w.skill for w in res.windows]
    assert [by_id[m.id].confidence for m in windows] == pytest.approx(
        [w.confidence for w in res.windows], abs=1e-5
    )
