"""`kroco console --web`: the teaching console served to a browser (textual-serve).

Each browser page that connects gets its own console process (`kroco console`, the same
Textual app as in a terminal, under Textual's web driver), joined to the graph like any
console; the page is xterm.js drawing it, with the mouse (a tablet's tap) and the keys
going back. Everything is served from here, nothing from a CDN: the page is our own
(kroco_ros/data/console_web.html: textual-serve's less its Google Fonts link), the
script, style sheet and font textual-serve's own static files.

Who may answer: with a token, every request must carry it, in the URL (`?token=...`,
the URL printed at start-up) or in the cookie the page sets from it, or it is refused
(403); served beyond loopback, a token is always used (a random one unless `--token`
gives it). The WebSocket that drives the console is also refused to a page of another
site (its Origin header), so a web page in the teacher's browser cannot answer for them.
"""

from __future__ import annotations

import asyncio
import hmac
import secrets
import shlex
import signal
import socket
import sys
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import aiohttp_jinja2
import jinja2
import textual_serve
from aiohttp import web
from textual_serve.server import Server

from .loopback import is_loopback

PAGE = Path(__file__).resolve().parents[1] / 'data' / 'console_web.html'
STATIC = Path(textual_serve.__file__).resolve().parent / 'static'
#: The cookie that carries the token after the first page load.
COOKIE = 'kroco_console_token'
#: How long open consoles get to quit when the server stops [s].
SHUTDOWN_S = 3.0


class WebError(Exception):
    """The server cannot start (address in use, ...): one line for the user."""


def token_for(host: str, token: str | None) -> str:
    """The token the server asks for: the given one; a new random one when `host`
    serves beyond loopback without one; none ('') on loopback without one."""
    if token:
        return token
    return '' if is_loopback(host) else secrets.token_urlsafe(16)


def console_command(argv: list[str]) -> str:
    """The shell command textual-serve runs for each page: this interpreter's `kroco
    console` with `argv` (its options less the web ones), in place of the shell (`exec`),
    killed when the server dies, even by SIGKILL (PR_SET_PDEATHSIG, as `kroco launch`'s
    nodes): no console is left behind."""
    code = (
        'import ctypes, signal, sys; '
        "ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGKILL); "
        'from kroco_ros.cli import main; sys.exit(main())'
    )
    return 'exec ' + shlex.join([sys.executable, '-c', code, 'console', *argv])


class ConsoleServer(Server):
    """textual-serve's server with our page, the token and an Origin check."""

    def __init__(self, command: str, host: str, port: int, token: str):
        super().__init__(command, host=host, port=port, title='kroco console')
        self.token = token
        self.statics_path = STATIC
        self.url = ''  # set once serving
        self.pages: set[asyncio.Task] = set()  # the consoles' WebSocket handlers

    async def _make_app(self) -> web.Application:
        app = web.Application(middlewares=[self._guard])
        aiohttp_jinja2.setup(app, loader=jinja2.FileSystemLoader(PAGE.parent))
        app.add_routes(
            [
                web.get('/', self.handle_index, name='index'),
                web.get('/ws', self._page, name='websocket'),
                web.static('/static', self.statics_path, name='static'),
            ]
        )
        return app

    async def _page(self, request: web.Request) -> web.StreamResponse:
        task = asyncio.current_task()
        assert task is not None
        self.pages.add(task)
        try:
            return await self.handle_websocket(request)
        finally:
            self.pages.discard(task)

    @web.middleware
    async def _guard(self, request: web.Request, handler) -> web.StreamResponse:
        if self.token:
            given = request.query.get('token') or request.cookies.get(COOKIE, '')
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                raise web.HTTPForbidden(
                    text='kroco console: this needs the token: open the URL '
                    '`kroco console --web` printed\n'
                )
        origin = request.headers.get('Origin')
        if request.path == '/ws' and origin and urlsplit(origin).netloc != request.host:
            raise web.HTTPForbidden(text='kroco console: not from a page of another site\n')
        return await handler(request)

    async def handle_index(self, request: web.Request) -> web.Response:
        scheme = 'wss' if request.secure else 'ws'
        context: dict[str, Any] = {
            'static_url': '/static/',
            'app_websocket_url': f'{scheme}://{request.host}/ws',
            'font_size': _int(request.query.get('fontsize', '16'), 16),
        }
        response = aiohttp_jinja2.render_template(PAGE.name, request, context)
        if self.token:
            response.set_cookie(COOKIE, self.token, httponly=True, samesite='Strict')
        return response

    def serve(self, debug: bool = False) -> None:
        try:
            asyncio.run(self._serve())
        except OSError as e:
            raise WebError(f'cannot serve on {self.host}:{self.port}: {e.strerror or e}') from e

    async def _serve(self) -> None:
        runner = web.AppRunner(
            await self._make_app(), handle_signals=False, shutdown_timeout=SHUTDOWN_S
        )
        await runner.setup()
        site = web.TCPSite(runner, self.host, self.port)
        try:
            await site.start()
            urls = page_urls(self.host, runner.addresses[0][1], self.token)
            self.url = urls[0]
            print(f'kroco console: serving the teaching console on {self.url}', flush=True)
            for other in urls[1:]:
                print(f'kroco console: or {other}', flush=True)
            print('kroco console: Ctrl-C stops it', flush=True)
            stop = asyncio.Event()
            loop = asyncio.get_running_loop()
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.add_signal_handler(sig, stop.set)
            await stop.wait()
        finally:
            # Each page's console is told to quit (textual-serve's handler does that when
            # cancelled), then the server stops.
            for task in list(self.pages):
                task.cancel()
            if self.pages:
                await asyncio.wait(list(self.pages), timeout=SHUTDOWN_S)
            await runner.cleanup()


def page_urls(host: str, port: int, token: str) -> list[str]:
    """The addresses to open: served on every interface (0.0.0.0, ::), this machine's
    name first, then each of its IPv4 addresses but loopback (a tablet that cannot
    resolve the name takes one of those); otherwise the host served on."""
    query = f'?token={token}' if token else ''
    if host not in ('0.0.0.0', '::', ''):
        return [f'http://{f"[{host}]" if ":" in host else host}:{port}/{query}']
    import psutil  # type: ignore[import-untyped]  # (no stubs pinned)

    names = [socket.gethostname()] + sorted(
        a.address
        for addresses in psutil.net_if_addrs().values()
        for a in addresses
        if a.family == socket.AF_INET and not a.address.startswith('127.')
    )
    return [f'http://{name}:{port}/{query}' for name in names]


def _int(text: str, default: int) -> int:
    try:
        return int(text)
    except ValueError:
        return default


def serve(argv: list[str], host: str, port: int, token: str | None) -> None:
    """Serve `kroco console argv` on host:port until SIGINT or SIGTERM."""
    ConsoleServer(console_command(argv), host, port, token_for(host, token)).serve()
