"""Issue 10 items 1 and 6 through `kroco launch` with real processes: a shorter run of the
soak benchmark (bench/bench_soak.py, the same code), and a bag replayed into the running
graph beside its live 1 kHz driver. Everything waits on conditions; nothing is timed."""

from __future__ import annotations

import os
import subprocess
import time

import pytest
import yaml

pytest.importorskip('rclpy')


from support.soak import BAG, BIN, KINDS, NODES, ROOT, Graph, Probe, Soak, report, wait_for

pytestmark = pytest.mark.slow


def test_soak_short_run_loses_nothing_acknowledged_and_memory_stays_flat(tmp_path):
    seed = int(os.environ.get('KROCO_SOAK_SEED', '0'))
    r = Soak(90.0, seed, tmp_path, rate_hz=1000.0, fault_every_s=8.0).run()
    text = report(r)
    assert not r.failures, text
    # Each kind of fault was injected, and each property compared something.
    assert set(r.faults) == set(KINDS), text
    assert sum(r.kills.values()) == 1 and r.restarts, text
    assert r.corrections_sent > 0 and r.receipts_stored > 0, text
    assert r.stored_in_store >= r.receipts_stored, text
    assert r.bag_replays >= 1 and r.injected_nan > 0 and r.injected_jump > 0, text
    assert r.burst_windows > 0 and r.burst_labelled > 0, text  # and none unaccounted
    assert r.damaged_rows >= 1, text
    # (The segmenter's closing report is not asserted: a loaded machine can end the stop
    # before its last line is read; the report says when it is missing.)
    assert r.windows > 0 and r.labels > 0, text
    assert set(r.rss_growth) == {'launch', *NODES}, text  # measured on every process


def test_bag_replayed_into_the_running_launch_graph_is_refused_with_one_warning(tmp_path):
    """Item 1 through the launcher: no crash, the live stream keeps being labelled while
    the recorded session (another clock, an hour ago) plays beside it, one warning."""
    from kroco_ros.bags.reader import BagReader
    from kroco_ros.messages.convert import time_to_ns

    env = dict(os.environ, PYTHONUNBUFFERED='1', XDG_DATA_HOME=str(tmp_path / 'xdg'))
    # A driver that a loaded 2-core machine holds back for clock_quiet_s (2 s) is quiet by
    # the rule, and then the bag is followed as it should be: that is the load, not what is
    # tested here. The live stream gets a longer allowance; the rule is the same.
    params = yaml.safe_load((ROOT / 'config' / 'kroco.yaml').read_text())
    params['kroco_segmenter']['ros__parameters']['clock_quiet_s'] = 15.0
    (tmp_path / 'kroco.yaml').write_text(yaml.safe_dump(params))
    probe = Probe()
    graph = Graph(env, 1000.0, 0, params=tmp_path / 'kroco.yaml')
    try:
        assert wait_for(lambda: probe.labels, 300, 0.5), '\n'.join(graph.text())
        started = time.monotonic()
        play = subprocess.run(
            # At twice its speed: the clock rule sees the same recording from an hour ago.
            [
                str(BIN / 'kroco'),
                'bag',
                'play',
                str(BAG),
                '--rate',
                '2',
                '--topics',
                'wrench',
                'pose',
                'gripper',
            ],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )
        played = time.monotonic()
        assert play.returncode == 0, play.stdout + play.stderr
        assert 'published' in play.stdout
        # The live stream goes on being labelled (and was never cut: no clock change below).
        assert wait_for(lambda: any(t > played for t, _ in probe.labels), 300, 0.5)
    finally:
        code = graph.stop()
        probe.close()
    out = graph.text()
    info = BagReader(BAG).info
    on_bag_clock = [
        m for _, m in probe.labels if info.start_ns - 5e9 <= time_to_ns(m.end) <= info.end_ns + 5e9
    ]
    assert code == 0 and not on_bag_clock, '\n'.join(out)
    seg = [ln for ln in graph.text(started) if ln.startswith('[segmenter]')]
    refused = [ln for ln in seg if 'WARN' in ln and 'refused: an isolated jump' in ln]
    assert len(refused) == 1, '\n'.join(seg)
    assert not any('jumped' in ln for ln in seg), '\n'.join(seg)  # never followed the bag
    assert 'restarting' not in '\n'.join(out) and 'Traceback' not in '\n'.join(out)
