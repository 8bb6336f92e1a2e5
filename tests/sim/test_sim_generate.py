"""`kroco simulate` and the shipped simulated dataset (issue 3, items 6 and 7)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('pybullet')

from kroco_ros.cli import main
from kroco_ros.core.recognition.dataset import read_dataset
from kroco_ros.core.recognition.segmentation import segment
from kroco_ros.core.skills import SKILLS

SHIPPED = Path(__file__).resolve().parents[2] / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'


def test_same_file_whatever_the_number_of_jobs(tmp_path):
    a, b = tmp_path / 'a.h5', tmp_path / 'b.h5'
    args = ['simulate', '--skills', 'touch', 'push', '--per-skill', '1', '--seed', '4', '--quiet']
    assert main(args + ['-o', str(a), '--jobs', '1']) == 0
    assert main(args + ['-o', str(b), '--jobs', '2']) == 0
    da, db = read_dataset(a, strict=True), read_dataset(b, strict=True)
    assert (
        [i.skill for i in da.interactions]
        == [i.skill for i in db.interactions]
        == ['touch', 'push']
    )
    for x, y in zip(da.interactions, db.interactions):
        assert x.attrs['hash'] == y.attrs['hash']
        assert np.array_equal(x.samples.to_kroco(), y.samples.to_kroco())
        assert (x.tool, x.environment) == (y.tool, y.environment)
        # approach - contact - retreat, trimmed to 0.5-1 s of free motion around the contact
        assert 0.5 - 0.03 <= x.attrs['contact_start'] <= 1.0 + 0.03
        assert 0.5 - 0.03 <= x.samples.duration - x.attrs['contact_end'] <= 1.0 + 0.03
        assert len(segment(x.samples)) == 1


def test_bad_arguments_are_one_readable_line(tmp_path, capsys):
    assert main(['simulate', '-o', str(tmp_path / 'x.h5'), '--skills', 'juggle']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'juggle' in err[0] and 'press_and_slide' in err[0]
    assert main(['simulate', '-o', str(tmp_path / 'x.h5'), '--rate', '5']) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.skipif(not SHIPPED.exists(), reason='the shipped dataset is not built yet')
def test_shipped_dataset():
    ds = read_dataset(SHIPPED, strict=True)
    assert SHIPPED.stat().st_size < 16 * 2**20  # 800 entries, float32, gzip: about 13 MiB
    counts = {s: 0 for s in SKILLS}
    for it in ds.interactions:
        counts[it.skill] += 1
    assert min(counts.values()) >= 100 and len(ds) >= 800
    # Every entry holds its contact; a few cut into several windows (a peg rubbing the
    # sliding part on the way out, a pause in a turn: docs/simulation.md), and training
    # keeps the longest. More than 3 % would mean the teacher or the scenes went wrong.
    counts = [len(segment(it.samples)) for it in ds.interactions]
    assert min(counts) >= 1
    several = [it.key for it, n in zip(ds.interactions, counts) if n > 1]
    assert len(several) <= 0.03 * len(ds), several


def test_bag_of_the_whole_stream(tmp_path):
    bag = tmp_path / 'bag'
    assert (
        main(
            [
                'simulate',
                '-o',
                str(tmp_path / 'x.h5'),
                '--skills',
                'touch',
                'press',
                '--per-skill',
                '1',
                '--rate',
                '100',
                '--bag',
                str(bag),
                '--quiet',
            ]
        )
        == 0
    )
    from rosbags.highlevel import AnyReader

    from kroco_ros.bags.typestore import kroco_typestore

    store = kroco_typestore()
    with AnyReader([bag], default_typestore=store) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        anns = [
            r.deserialize(raw, c.msgtype)
            for c, _, raw in r.messages(
                connections=[c for c in r.connections if c.topic == '/annotations']
            )
        ]
        stamps = [
            r.deserialize(raw, c.msgtype).header.stamp
            for c, _, raw in r.messages(
                connections=[c for c in r.connections if c.topic == '/wrench']
            )
        ]
    assert counts['/wrench'] == counts['/pose'] == counts['/gripper'] > 500
    assert [a.skill for a in anns] == ['touch', 'press']
    t = np.array([s.sec + s.nanosec * 1e-9 for s in stamps])
    assert np.allclose(np.diff(t), 0.01, atol=1e-6)  # one clock, back to back
    # A bag that exists already is never overwritten.
    assert (
        main(['simulate', '-o', str(tmp_path / 'y.h5'), '--per-skill', '1', '--bag', str(bag)]) == 2
    )
