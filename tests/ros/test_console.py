"""`kroco console` used as a teacher would, with textual's own test pilot: labels arrive,
the teacher accepts or picks the right skill with one key, receipts come back; and the
same with a real classifier node: a wrong label corrected in the console yields a receipt,
a higher model version and the corrected skill for a replayed copy of that window."""

from __future__ import annotations

import asyncio
import time

import numpy as np
import pytest
from textual.widgets import DataTable, RichLog

from kroco_ros.core.recognition.receipt import IN_MODEL, REFUSED, STORED, Receipt
from kroco_ros.core.skills import SKILLS
from kroco_ros.nodes.console import ConsoleApp, LabelRow


def _row(wid, skill, conf, version=1, start=100.0):
    others = [(s, (1 - conf) / 2) for s in ('press', 'touch', 'contour') if s != skill][:2]
    return LabelRow(wid, start, start + 1.5, skill, conf, [(skill, conf), *others], version)


def _cell(app, wid, column):
    return str(app.query_one(DataTable).get_cell(str(wid), column))


def test_the_teacher_accepts_and_corrects_with_single_keys():
    sent = []
    app = ConsoleApp(send=lambda w, s: sent.append((w, s)) or len(sent))

    async def drive():
        async with app.run_test(size=(140, 30)) as pilot:
            app.add_label(_row(11, 'press', 0.93, start=100.0))
            app.add_label(_row(12, 'touch', 0.41, start=103.0))
            app.add_annotation(99.8, 101.9, 'press')
            app.add_annotation(102.9, 104.9, 'press_and_slide')
            await pilot.pause()
            # Low confidence is marked; the next candidates and the truth are shown.
            assert '?' in _cell(app, 12, 'conf') and '?' not in _cell(app, 11, 'conf')
            assert _cell(app, 12, 'next candidates') == 'press 0.30, contour 0.30'
            assert _cell(app, 11, 'truth') == 'press'
            assert 'press_and_slide' in _cell(app, 12, 'truth')
            # The cursor follows the newest label: '3' says it was press_and_slide.
            await pilot.press('3')
            assert sent == [(12, SKILLS[2])]
            assert 'sent' in _cell(app, 12, 'receipt')
            # Up to the first label, accept it.
            await pilot.press('up', 'a')
            assert sent[-1] == (11, 'press')
            stored = Receipt(12, 1, 'press_and_slide', True, False, '', 0, STORED)
            app.add_receipt(stored)
            await pilot.pause()
            assert 'press_and_slide: stored' in _cell(app, 12, 'receipt')
            app.add_receipt(stored.later(IN_MODEL, 2))
            app.add_receipt(Receipt(11, 2, 'press', False, False, 'unknown window 11', 0, REFUSED))
            app.add_label(_row(13, 'press', 0.9, version=2, start=110.0))
            await pilot.pause()
            assert 'press_and_slide: in model v2' in _cell(app, 12, 'receipt')
            log = ' '.join(line.text for line in app.query_one(RichLog).lines)
            assert 'corrected to press_and_slide: stored' in log
            assert 'press_and_slide: in model version 2' in log
            assert 'refused: unknown window 11' in _cell(app, 11, 'receipt')
            assert 'model version 2' in app.sub_title
            # Having moved up, the cursor stays where the teacher put it.
            await pilot.press('enter')
            assert sent[-1] == (11, 'press')
            # The classifier says its model's ask threshold: labels below it are questions;
            # an unfamiliar window is marked new, not asked by that alone.
            app.set_ask_below(0.95)
            app.add_label(_row(14, 'press', 0.94, start=120.0))
            unfamiliar = _row(15, 'press', 0.97, start=125.0)
            unfamiliar.unfamiliar = True
            app.add_label(unfamiliar)
            await pilot.pause()
            assert '?' in _cell(app, 14, 'conf') and 'new' not in _cell(app, 14, 'conf')
            assert '?' not in _cell(app, 15, 'conf') and 'new' in _cell(app, 15, 'conf')
            assert app.ask_below == 0.95

    asyncio.run(drive())


def test_the_skill_so_far_evolves_in_place_and_the_teacher_may_answer_it():
    """Issue 22: provisional labels update one row (the skill so far and how far into a
    typical window of it), the final label replaces them there; an answer sent while the
    contact goes on is sent for that window and stays shown until its receipt."""
    sent = []
    app = ConsoleApp(send=lambda w, s: sent.append((w, s)) or len(sent))

    def so_far(skill, conf, progress):
        row = _row(21, skill, conf, start=200.0)
        row.provisional, row.progress = True, progress
        return row

    async def drive():
        async with app.run_test(size=(140, 30)) as pilot:
            app.set_ask_below(0.8)
            app.add_label(so_far('press', 0.45, 0.2))
            await pilot.pause()
            assert 'press? 20 %' in _cell(app, 21, 'skill') and '...' in _cell(app, 21, 'conf')
            assert '?' not in _cell(app, 21, 'conf')  # not a question yet: still being shown
            app.add_label(so_far('touch', 0.55, 0.4))
            await pilot.pause()
            assert 'touch? 40 %' in _cell(app, 21, 'skill') and len(app.labels) == 1
            await pilot.press('1')  # the teacher, while pressing: it is a touch
            assert sent == [(21, SKILLS[0])]
            assert 'sent, held' in _cell(app, 21, 'receipt')
            log = ' '.join(line.text for line in app.query_one(RichLog).lines)
            assert 'sent while the contact goes on' in log
            app.add_label(_row(21, 'touch', 0.9, start=200.0))
            await pilot.pause()
            assert _cell(app, 21, 'skill') == 'touch' and _cell(app, 21, 'conf') == '0.90'
            assert 'sent, held' in _cell(app, 21, 'receipt')  # the answer stays shown
            app.add_receipt(Receipt(21, 1, 'touch', True, True, '', 0, STORED))
            await pilot.pause()
            assert 'accepted: stored' in _cell(app, 21, 'receipt')
            assert len(app.query_one(DataTable).rows) == 1

    asyncio.run(drive())


def test_one_tap_answers_and_the_contact_force_shows_beside_the_labels():
    """Issue 23: buttons answer the highlighted label (a tablet's tap), questions stand
    out on the row and are counted until answered, and the force panel shows |F| of the
    newest contact as its open updates come, or of the highlighted label's window."""
    from textual.widgets import Sparkline, Static

    sent = []
    app = ConsoleApp(send=lambda w, s: sent.append((w, s)) or len(sent))
    f1 = np.zeros((30, 3))
    f1[:, 2] = np.linspace(1.0, 12.0, 30)  # the first contact: up to 12 N
    f2 = np.zeros((40, 3))
    f2[:, 0] = 3.0
    f2[:, 2] = 4.0  # the second: a steady 5 N

    def title():
        return str(app.query_one('#force-title', Static).render())

    async def drive():
        async with app.run_test(size=(140, 30)) as pilot:
            app.add_window_force(31, 0, f1.ravel(), 0.3, False)
            app.add_label(_row(31, 'press', 0.95, start=300.0))
            app.add_window_force(32, 0, f2[:20].ravel(), 0.2, True)  # open: 20 so far
            await pilot.pause()
            assert 'window 32 live' in title() and 'peak 5.0 N' in title()
            assert len(app.query_one(Sparkline).data) == 20
            app.add_window_force(32, 20, f2[20:].ravel(), 0.4, True)  # the next update
            await pilot.pause()
            assert len(app.query_one(Sparkline).data) == 40
            app.add_window_force(32, 0, f2.ravel(), 0.4, False)  # closed: the whole window
            unsure = _row(32, 'touch', 0.3, start=303.0)
            app.add_label(unsure)
            await pilot.pause()
            assert 'live' not in title() and len(app.query_one(Sparkline).data) == 40
            assert '? touch' in _cell(app, 32, 'skill')
            assert '1 question open' in app.sub_title
            await pilot.click('#pick-3')  # "4 contour", for the highlighted (newest) row
            assert sent == [(32, 'contour')] and 'contour: sent' in _cell(app, 32, 'receipt')
            assert 'question' not in app.sub_title
            await pilot.press('up')  # the teacher goes to the first label: its contact
            await pilot.pause()
            assert 'window 31' in title() and 'peak 12.0 N' in title()
            await pilot.click('#accept')
            assert sent[-1] == (31, 'press')
            await pilot.press('down', '2')  # the keys still work after a tap
            assert sent[-1] == (32, 'press')
            # The graph's thread adds to the traces directly; the screen takes it on its
            # timer. A long contact (10 s at 1 kHz) is shown as the peaks of its stretches.
            long = np.zeros((10_000, 3))
            long[:, 2] = 2.0
            long[6_543, 2] = 40.0
            app.traces.add(33, 0, long.ravel(), 10.0, True)
            await pilot.pause(0.5)
            assert 'window 33 live' in title() and 'peak 40.0 N, 10.0 s' in title()
            shown = app.query_one(Sparkline).data
            assert len(shown) == 240 and max(shown) == 40.0 and min(shown) == 2.0

    asyncio.run(drive())


def test_a_tablet_held_upright_gets_the_force_under_the_table_and_whole_buttons():
    from textual.widgets import Button

    from kroco_ros.nodes.console_force import ForcePanel

    async def lay_out(size):
        app = ConsoleApp(send=lambda w, s: 0)
        async with app.run_test(size=size) as pilot:
            await pilot.pause()
            table, panel = app.query_one(DataTable).region, app.query_one(ForcePanel).region
            buttons = [(b.region.width, len(str(b.label))) for b in app.query(Button)]
            return table, panel, buttons

    table, panel, buttons = asyncio.run(lay_out((88, 45)))  # 800 px wide, upright
    assert panel.y >= table.bottom and panel.width > 80
    assert len(buttons) == 9 and all(width >= text + 2 for width, text in buttons)
    table, panel, _ = asyncio.run(lay_out((142, 31)))  # 1280 px wide
    assert panel.x >= table.right and panel.y == table.y


def test_a_correction_in_the_console_retrains_the_running_classifier(ros_context, tmp_path):
    pytest.importorskip('rclpy')
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from kroco_msgs.msg import ContactWindow
    from kroco_ros.messages.convert import window_to_msg
    from kroco_ros.nodes.classifier import Classifier
    from kroco_ros.nodes.console import RosBridge
    from support.rosutil import wait_for_subscribers
    from support.windows import press_slide_model, synthetic_window

    rng = np.random.default_rng(0)
    model_path = tmp_path / 'model.npz'
    press_slide_model(rng, 20).save(model_path)
    node = Classifier(
        context=ros_context,
        parameter_overrides=[
            Parameter('model_path', value=str(model_path)),
            Parameter('corrections_path', value=str(tmp_path / 'store' / 'c.sqlite')),
        ],
    )
    peer = rclpy.create_node('window_source', context=ros_context)
    pub = peer.create_publisher(ContactWindow, 'contact_windows', 10)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(peer)
    assert wait_for_subscribers(ex, [pub])
    contours = [
        synthetic_window('contour', np.random.default_rng(100 + i), t0=1e9 + 10 * i)
        for i in range(3)
    ]
    bridges = []
    app = ConsoleApp(
        send=lambda w, s: bridges[0].send(w, s), on_ready=lambda a: bridges.append(RosBridge(a))
    )

    async def wait(pilot, cond, timeout=30.0):
        # The app's loop runs only between awaits, so spin the classifier's executor
        # and let the app take the rows the bridge thread hands it, in turns.
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if cond():
                return True
            ex.spin_once(timeout_sec=0.01)
            await pilot.pause()
        return cond()

    async def drive():
        async with app.run_test(size=(140, 30)) as pilot:
            bridge = bridges[0]
            assert await wait(
                pilot,
                lambda: (
                    node.pub.get_subscription_count() >= 1
                    and bridge.pub.get_subscription_count() >= 1
                    and node.receipts.get_subscription_count() >= 1
                ),
            )
            # A skill the model has never seen: every contour is labelled wrong.
            for i, w in enumerate(contours):
                pub.publish(window_to_msg(w, 500 + i, 'base'))
                assert await wait(pilot, lambda n=i: len(app.labels) == n + 1)
            assert all(app.labels[500 + i].skill != 'contour' for i in range(3))
            # The teacher walks up the list and presses 4 (contour) on each row.
            await pilot.press('4', 'up', '4', 'up', '4')
            # Each is receipted as stored, then as in the model that contains it.
            assert await wait(pilot, lambda: len(app.receipts) == 6)
            await pilot.pause()
            assert all(r.stored and r.skill == 'contour' for r in app.receipts)
            assert sorted(r.status for r in app.receipts) == [STORED] * 3 + [IN_MODEL] * 3
            assert all('in model' in _cell(app, 500 + i, 'receipt') for i in range(3))
            assert await wait(
                pilot, lambda: node.core.wait_idle(0) and node.model.model_version >= 2
            )
            # A replayed copy of the first window, under a new id, is now a contour.
            pub.publish(window_to_msg(contours[0], 600, 'base'))
            assert await wait(pilot, lambda: 600 in app.labels)
            assert app.labels[600].skill == 'contour'
            assert app.labels[600].model_version > app.labels[500].model_version

    try:
        asyncio.run(drive())
    finally:
        for b in bridges:
            b.close()
        node.close()
        ex.shutdown()
        node.destroy_node()
        peer.destroy_node()


def test_the_web_options_and_the_token_rule(capsys):
    """`--web` serves beyond loopback only with a token (a random one unless given); the
    web options without `--web` are refused in one line."""
    import socket

    from kroco_ros.cli import main
    from kroco_ros.nodes.console_web import console_command, page_urls, token_for

    assert token_for('127.0.0.1', None) == '' and token_for('localhost', None) == ''
    assert token_for('::1', 'mine') == 'mine' and token_for('0.0.0.0', 'mine') == 'mine'
    made = {token_for('0.0.0.0', None), token_for('192.168.1.20', None)}
    assert len(made) == 2 and all(len(t) >= 16 for t in made)
    assert token_for('robot-pc.local', None) != ''  # a name may resolve anywhere
    assert console_command(['--low', '0.7']).startswith('exec ')
    assert console_command(['--low', '0.7']).endswith('console --low 0.7')
    assert page_urls('127.0.0.1', 8000, '') == ['http://127.0.0.1:8000/']
    assert page_urls('::1', 8001, 't') == ['http://[::1]:8001/?token=t']
    everywhere = page_urls('0.0.0.0', 8002, 't')  # the name first, then the addresses
    assert everywhere[0] == f'http://{socket.gethostname()}:8002/?token=t'
    assert all(u.endswith(':8002/?token=t') and '127.' not in u for u in everywhere)
    assert main(['console', '--token', 'x']) == 2
    assert capsys.readouterr().err.strip() == (
        'kroco console: error: --host, --port and --token are options of --web'
    )
    assert main(['console', '--web', '--port', '70000']) == 2
    assert '--port 70000' in capsys.readouterr().err
