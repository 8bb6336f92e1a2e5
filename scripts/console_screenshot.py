"""Screenshot of `kroco console` beside a running `kroco demo` (for the README).

    XDG_DATA_HOME=/tmp/x .venv/bin/kroco demo [--model M] &   # in one shell
    .venv/bin/python scripts/console_screenshot.py OUT.svg [--labels 6]

Connects the console to the graph, waits for labels, corrects the first label that
disagrees with the annotated truth with the truth's key (or accepts the newest label),
waits for the receipt and one more label, and saves an SVG screenshot.
"""

from __future__ import annotations

import argparse
import asyncio
import time

from kroco_ros.core.skills import SKILLS
from kroco_ros.nodes.console import ConsoleApp, RosBridge


async def _drive(app: ConsoleApp, out: str, n_labels: int, timeout: float) -> None:
    async with app.run_test(size=(150, 24)) as pilot:
        deadline = time.monotonic() + timeout

        async def until(cond):
            while not cond():
                if time.monotonic() > deadline:
                    raise SystemExit(f'timed out; {len(app.labels)} labels so far')
                await pilot.pause(0.1)

        await until(lambda: len(app.labels) >= n_labels)
        wrong = [w for w, r in app.labels.items() if (t := app._truth(r)) and r.skill not in t]
        ids = list(app.labels)
        target = wrong[0] if wrong else ids[-1]
        for _ in range(len(ids) - 1 - ids.index(target)):
            await pilot.press('up')
        truth = app._truth(app.labels[target]).replace('[yellow]', '').replace('[/]', '')
        await pilot.press(str(SKILLS.index(truth) + 1) if wrong else 'a')
        await until(lambda: len(app.receipts) >= 1)
        n = len(app.labels)
        await until(lambda: len(app.labels) > n)
        await pilot.pause(0.2)
        app.save_screenshot(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('out')
    ap.add_argument('--labels', type=int, default=6)
    ap.add_argument('--timeout', type=float, default=300.0)
    args = ap.parse_args()
    bridges = []
    app = ConsoleApp(
        send=lambda w, s: bridges[0].send(w, s),
        on_ready=lambda a: bridges.append(RosBridge(a)),
    )
    try:
        asyncio.run(_drive(app, args.out, args.labels, args.timeout))
    finally:
        for b in bridges:
            b.close()
    print(f'wrote {args.out}')


if __name__ == '__main__':
    main()
