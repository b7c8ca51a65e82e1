"""Run ``rotor-twin`` in this process with a wall-time bound, capturing its output.

In-process (no interpreter start per case) so that hundreds of cases fit in a test; the
bound is an interval timer whose signal raises in the main thread, which stops any Python
loop (a YAML alias bomb, a huge ``range``). Compiled code runs to its end first; the
limits keep that short.
"""

from __future__ import annotations

import contextlib
import io
import signal
import time
import traceback
import warnings
from dataclasses import dataclass


class CaseTimeout(BaseException):
    """Raised by the timer: the case ran past its bound (a hang)."""


@dataclass
class Run:
    rc: int | None  # None: an exception escaped main (or the case hung)
    stdout: str
    stderr: str
    seconds: float
    hung: bool = False


def _alarm(signum, frame):  # noqa: ANN001
    raise CaseTimeout()


def run_cli(argv: list[str], timeout_s: float) -> Run:
    """``rotor_twin.cli.main.main(argv)`` with stdout/stderr captured and a time bound."""
    from rotor_twin.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    t0 = time.perf_counter()
    rc: int | None = None
    hung = False
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                warnings.catch_warnings():
            warnings.simplefilter("always")
            try:
                rc = main(argv)
            except SystemExit as exc:  # argparse
                rc = exc.code if isinstance(exc.code, int) else 2
            except CaseTimeout:
                hung = True
            except BaseException:  # noqa: BLE001 - a traceback is what we count
                err.write(traceback.format_exc())
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return Run(rc, out.getvalue(), err.getvalue(), time.perf_counter() - t0, hung)
