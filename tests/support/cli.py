"""`kroco` run in this process: the same `main` the console script calls, its output
captured. Cheaper than a child process by an interpreter start (about a second), for the
tests whose subject is what a command prints and returns, not how a process behaves."""

from __future__ import annotations

import contextlib
import io

from kroco_ros.cli import main


def run_kroco(*args) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of `kroco ARGS...`."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as e:  # argparse refusing the arguments
            code = e.code if isinstance(e.code, int) else 2
    return code, out.getvalue(), err.getvalue()
