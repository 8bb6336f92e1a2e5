"""`kroco launch --foxglove` starts kroco-foxglove beside the graph: a Foxglove client on
127.0.0.1 sees the simulated driver's wrench live, decimated to `decimate_hz`, and the
launcher stops the bridge with the rest."""

from __future__ import annotations

import json
import signal
import socket
import struct
import time
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
pytest.importorskip('foxglove')
from websockets.sync.client import connect

from support.processes import KROCO, Proc, with_node_executables

pytestmark = pytest.mark.slow

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'kroco.yaml'


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_launch_foxglove_serves_the_live_wrench_decimated(tmp_path):
    port = _free_port()
    params = tmp_path / 'kroco.yaml'
    params.write_text(
        CONFIG.read_text()
        + f'\nkroco_foxglove:\n  ros__parameters:\n    port: {port}\n    decimate_hz: 20.0\n'
    )
    env = with_node_executables(tmp_path)
    env['XDG_DATA_HOME'] = str(tmp_path / 'xdg')
    cmd = [KROCO, 'launch', '--rate', '200', '--foxglove', '--params-file', str(params)]
    proc = Proc(cmd, env=env)
    try:
        proc.wait_line('[foxglove]', timeout=60)
        deadline = time.monotonic() + 30
        while True:  # the line says the server is up; its log prefix may vary
            if any(f'ws://127.0.0.1:{port}' in x for x in proc.lines):
                break
            assert time.monotonic() < deadline, ''.join(proc.lines[-20:])
            time.sleep(0.05)
        url = f'ws://127.0.0.1:{port}'
        with connect(url, subprotocols=['foxglove.sdk.v1'], open_timeout=5) as ws:
            channels: dict[str, int] = {}
            while '/wrench' not in channels:
                m = json.loads(ws.recv(timeout=10))
                if m['op'] == 'advertise':
                    channels.update({c['topic']: c['id'] for c in m['channels']})
            ws.send(
                json.dumps(
                    {
                        'op': 'subscribe',
                        'subscriptions': [{'id': 5, 'channelId': channels['/wrench']}],
                    }
                )
            )
            got: list[tuple[float, dict]] = []
            end = time.monotonic() + 20
            while time.monotonic() < end and (not got or got[-1][0] - got[0][0] < 2.0):
                frame = ws.recv(timeout=10)
                if isinstance(frame, bytes) and frame[0] == 0x01:
                    assert struct.unpack_from('<I', frame, 1)[0] == 5
                    got.append((time.monotonic(), json.loads(frame[13:])))
        assert len(got) >= 10, got
        span = got[-1][0] - got[0][0]
        # 200 Hz from the driver, at most 20 Hz to the viewer (a little slack for bunching).
        assert (len(got) - 1) / span <= 26, (len(got), span)
        w = got[-1][1]
        assert set(w['force']) == {'x', 'y', 'z'} and w['frame_id']
        assert w['timestamp']['sec'] > 0
        proc.p.send_signal(signal.SIGTERM)
        assert proc.finish(timeout=30) == 0
    finally:
        proc.kill()
    out = ''.join(proc.lines)
    assert '[foxglove]' in out and 'Traceback' not in out, out
