"""`kroco console --web` in a real headless browser: Debian's Chromium driven through its
chromedriver by selenium (both installed by `make setup`; missing, the test fails: it is
not skipped). A real classifier labels a contact window, the label and the contact's force
trace appear in the page, a tap on a skill's button in the page sends the correction, and
the classifier's STORED receipt comes back, on the topic and in the page.

The page draws the console on a canvas (xterm.js), so there is no text in its DOM: a
script put into the page before its own (through the DevTools protocol, in this test
only) keeps what the server sends the terminal, and the terminal size the page asks for.
Where a button is comes from the same console laid out in-process at that size.

With KROCO_WEB_SCREENSHOT=path the page is saved there at the end
(docs/images/console_web.png was made so).
"""

from __future__ import annotations

import asyncio
import os
import re
import shutil
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest
from selenium import webdriver
from selenium.webdriver.chrome.service import Service

from kroco_ros.core.recognition.receipt import STORED
from kroco_ros.core.skills import SKILLS

CHROMIUM = shutil.which('chromium') or '/usr/bin/chromium'
CHROMEDRIVER = shutil.which('chromedriver') or '/usr/bin/chromedriver'
#: This machine's network is closed: without these Chromium's own connections (updates,
#: sync, QUIC probes) are refused and slow it down.
FLAGS = (
    '--headless',
    '--no-sandbox',
    '--disable-gpu',
    '--disable-quic',
    '--no-first-run',
    '--disable-background-networking',
    '--disable-component-update',
    '--disable-sync',
    '--window-size=1280,800',
)
#: Kept in the page: what the terminal was sent (decoded text) and what the page sent.
TAP = """
window.__kroco = {text: '', sent: []};
const Socket = window.WebSocket;
const decoder = new TextDecoder();
window.WebSocket = function (...args) {
  const s = new Socket(...args);
  const send = s.send.bind(s);
  s.send = (m) => { window.__kroco.sent.push(m); send(m); };
  s.addEventListener('message', (e) => {
    if (typeof e.data !== 'string') window.__kroco.text += decoder.decode(e.data, {stream: true});
  });
  return s;
};
window.WebSocket.prototype = Socket.prototype;
"""
_ESCAPE = re.compile(r'\x1b(\[[0-9;?<>=$]*[ -/]*[@-~]|[()][0-9A-Za-z]|[=>78])')
WINDOW_ID = 424242  # a window id nothing else on screen shows


def _browser(tmp_path) -> webdriver.Chrome:
    assert os.access(CHROMIUM, os.X_OK) and os.access(CHROMEDRIVER, os.X_OK), (
        'Chromium and chromedriver are missing: `make setup` installs them '
        '(apt-get install chromium chromium-driver)'
    )
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in (*FLAGS, f'--user-data-dir={tempfile.mkdtemp(dir=tmp_path)}'):
        opts.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    driver.execute_cdp_cmd('Page.addScriptToEvaluateOnNewDocument', {'source': TAP})
    driver.execute_cdp_cmd('Emulation.setTouchEmulationEnabled', {'enabled': True})  # a tablet
    return driver


def _screen_text(driver) -> str:
    return _ESCAPE.sub('', driver.execute_script('return window.__kroco.text'))


def _terminal_size(driver) -> tuple[int, int] | None:
    import json

    size = None  # the last one the page asked for (it refits once the font is in)
    for m in driver.execute_script('return window.__kroco.sent'):
        kind, *data = json.loads(m)
        if kind == 'resize':
            size = int(data[0]['width']), int(data[0]['height'])
    return size


def _button_cell(button_id: str, size: tuple[int, int]) -> tuple[int, int]:
    """The centre cell (column, row) of a console button at this terminal size."""
    from kroco_ros.nodes.console import ConsoleApp

    app = ConsoleApp(send=lambda w, s: 0)

    async def lay_out():
        async with app.run_test(size=size) as pilot:
            await pilot.pause()
            r = app.query_one(f'#{button_id}').region
            return r.x + r.width // 2, r.y + r.height // 2

    return asyncio.run(lay_out())


def _tap(driver, cell: tuple[int, int], size: tuple[int, int]) -> None:
    """A finger's tap on that cell of the terminal: touch events, as a tablet sends them
    (the page turns a tap into the mouse press and release the console takes)."""
    x, y, w, h = driver.execute_script(
        "const r = document.querySelector('.xterm-screen').getBoundingClientRect();"
        'return [r.x, r.y, r.width, r.height];'
    )
    at = {'x': x + (cell[0] + 0.5) * w / size[0], 'y': y + (cell[1] + 0.5) * h / size[1]}
    driver.execute_cdp_cmd('Input.dispatchTouchEvent', {'type': 'touchStart', 'touchPoints': [at]})
    driver.execute_cdp_cmd('Input.dispatchTouchEvent', {'type': 'touchEnd', 'touchPoints': []})


def _until(cond, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if got := cond():
            return got
        time.sleep(0.05)
    raise AssertionError(f'timed out waiting for {what}')


@pytest.mark.slow
def test_a_tap_in_the_browser_corrects_a_label_and_shows_its_receipt(ros_context, tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from conftest import ros_env
    from kroco_msgs.msg import ContactWindow, SkillCorrectionReceipt, SkillLabel
    from kroco_ros.messages.convert import window_to_msg
    from kroco_ros.messages.qos import ALL_KEPT
    from kroco_ros.nodes.classifier import Classifier
    from support.processes import Proc
    from support.windows import press_slide_model, synthetic_window

    # A namespace of this test's own: a console an earlier run left in the graph (a
    # killed one's endpoints stay until their lease ends) is not counted as this one.
    ns = f'/web{os.getpid()}'
    model_path = tmp_path / 'model.npz'
    press_slide_model(np.random.default_rng(0), 20).save(model_path)
    node = Classifier(
        namespace=ns,
        context=ros_context,
        parameter_overrides=[
            Parameter('model_path', value=str(model_path)),
            Parameter('corrections_path', value=str(tmp_path / 'store' / 'c.sqlite')),
        ],
    )
    peer = rclpy.create_node('window_source', namespace=ns, context=ros_context)
    pub = peer.create_publisher(ContactWindow, 'contact_windows', 10)
    receipts: list = []
    labels: list = []
    peer.create_subscription(SkillLabel, 'skill_labels', labels.append, 100)
    peer.create_subscription(
        SkillCorrectionReceipt, 'skill_correction_receipts', receipts.append, ALL_KEPT
    )
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(peer)
    spinner = threading.Thread(target=ex.spin, daemon=True)
    spinner.start()
    token = 'a-token-for-this-test'
    server = Proc(
        [sys.executable, '-c', 'import sys; from kroco_ros.cli import main; sys.exit(main())']
        + ['console', '--web', '--port', '0', '--token', token, '--namespace', ns],
        env=ros_env(),
    )
    driver = None
    try:
        line = server.wait_line('kroco console: serving', timeout=30)
        url = line.split(' on ', 1)[1].strip()
        assert url.endswith(f'?token={token}')
        # Without the token the page and the console's WebSocket are refused.
        for bare in (url.split('?')[0], url.split('?')[0] + 'ws'):
            with pytest.raises(urllib.error.HTTPError) as refused:
                urllib.request.urlopen(bare, timeout=5)
            assert refused.value.code == 403
        # With it, the WebSocket is still refused to a page of another site.
        elsewhere = urllib.request.Request(
            url.replace('/?', '/ws?'), headers={'Origin': 'http://elsewhere.example'}
        )
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(elsewhere, timeout=5)
        assert refused.value.code == 403 and b'another site' in refused.value.read()
        driver = _browser(tmp_path)
        driver.get(url)
        _until(lambda: _terminal_size(driver), 20, 'the page to ask for a terminal')
        _until(lambda: 'kroco console' in _screen_text(driver), 20, 'the console to show')
        # The page's console joined the graph (readers of windows, labels and receipts
        # beside the classifier's and this test's; its corrections writer).
        _until(
            lambda: (
                pub.get_subscription_count() >= 2
                and node.pub.get_subscription_count() >= 2
                and node.receipts.get_subscription_count() >= 2
                and node.count_publishers('skill_corrections') >= 1
            ),
            20,
            'the served console to join the graph',
        )
        time.sleep(0.5)  # discovered is not yet matched: the correction must not be lost
        # Two contacts before, then a contour: the newest label is the one highlighted.
        for i, kind in enumerate(('press', 'press_and_slide')):
            before = synthetic_window(kind, np.random.default_rng(i), t0=1e9 - 10 * (2 - i))
            pub.publish(window_to_msg(before, WINDOW_ID - 2 + i, 'base'))
        window = synthetic_window('contour', np.random.default_rng(7), t0=1e9)
        pub.publish(window_to_msg(window, WINDOW_ID, 'base'))
        for wid in range(WINDOW_ID - 2, WINDOW_ID + 1):
            _until(lambda w=wid: str(w) in _screen_text(driver), 20, f'label {wid} in the page')
        label = _until(lambda: [m for m in labels if m.window_id == WINDOW_ID], 5, 'the label')
        assert label[-1].skill != 'contour'  # the model has never seen one: a wrong label
        # The force panel shows the contact's |F|: its peak and a sparkline.
        peak = float(np.linalg.norm(window.force, axis=1).astype(np.float32).max())
        _until(lambda: f'|F| peak {peak:.1f} N' in _screen_text(driver), 10, 'the force trace')
        assert re.search('[▁▂▃▄▅▆▇█]{5}', _screen_text(driver))

        # The teacher taps "4 contour" (the highlighted row is the newest label).
        size = _terminal_size(driver)
        assert size is not None
        _tap(driver, _button_cell(f'pick-{SKILLS.index("contour")}', size), size)

        stored = _until(
            lambda: [r for r in receipts if r.window_id == WINDOW_ID and r.status == STORED],
            20,
            'the STORED receipt',
        )
        assert stored[0].stored and stored[0].skill == 'contour' and not stored[0].confirmed
        # In the page: the log's line (it stays; the row's cell may be "in model" already).
        said = f'window {WINDOW_ID}: corrected to contour: stored'
        _until(lambda: said in _screen_text(driver), 10, 'the receipt in the page')
        # Everything the page loaded came from the console's server: no CDN, no font site.
        origin = url.split('/?')[0]
        loaded = driver.execute_script(
            "return performance.getEntriesByType('resource').map(e => e.name)"
        )
        assert loaded and all(u.startswith(origin + '/') for u in loaded), loaded
        if shot := os.environ.get('KROCO_WEB_SCREENSHOT'):
            time.sleep(1.0)
            driver.save_screenshot(shot)
    finally:
        if driver is not None:
            driver.quit()
        server.p.terminate()
        server.finish(timeout=15)
        node.close()
        ex.shutdown()
        spinner.join(timeout=5)
        node.destroy_node()
        peer.destroy_node()
