"""How a node tells whoever supervises it what it is doing (ROS-free).

A node's start-up can take minutes (with a cold numba cache the kernels compile) and runs
before the node spins, so no ROS channel exists yet. Each node therefore reports its
*phase* ("loading model", "compiling kernels: time stepping", "ready") as a line in its
log and, when the launcher set ``ROTOR_TWIN_STATUS_DIR``, in a small JSON file
``<dir>/<node>.status``: rewritten atomically on every change and once a second by a
heartbeat thread with the process's CPU time, so the launcher tells a node that works
(CPU time advancing) from one that is stuck, and names what it was doing when it died.

A phase is *busy* (the node is working toward being ready: its CPU time should advance)
or *waiting* (ready, or waiting for something outside itself).

:func:`die_with_parent` ties a node's life to its launcher's (Linux ``PR_SET_PDEATHSIG``).
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TextIO

ENV_STATUS_DIR = "ROTOR_TWIN_STATUS_DIR"
ENV_PARENT_PID = "ROTOR_TWIN_PARENT_PID"
STATUS_SUFFIX = ".status"
LOG_PREFIX = "[status]"


@dataclass(frozen=True)
class NodeStatus:
    """One node's reported state."""

    node: str
    pid: int
    phase: str
    busy: bool  # working toward ready (CPU time should advance), else waiting
    since: float  # wall time (s since the epoch) the phase began
    cpu_s: float  # the process's CPU time at the last heartbeat (s)
    beat: float  # wall time of the last heartbeat (s since the epoch)


def status_path(directory: str | Path, node: str) -> Path:
    return Path(directory) / f"{node}{STATUS_SUFFIX}"


def read_status(path: str | Path) -> NodeStatus | None:
    """The status a node last wrote, or None (no file yet, or unreadable)."""
    try:
        d = json.loads(Path(path).read_text())
        return NodeStatus(str(d["node"]), int(d["pid"]), str(d["phase"]), bool(d["busy"]),
                          float(d["since"]), float(d["cpu_s"]), float(d["beat"]))
    except (OSError, ValueError, KeyError, TypeError):
        return None


class StatusReporter:
    """Report a node's phase: a ``[status]`` line in its log, and the status file when a
    directory is given (default: ``$ROTOR_TWIN_STATUS_DIR``; none: log lines only)."""

    def __init__(self, node: str, directory: str | Path | None = None, *,
                 heartbeat_s: float = 1.0, stream: TextIO | None = None) -> None:
        self.node = node
        d = directory if directory is not None else os.environ.get(ENV_STATUS_DIR)
        self.path = status_path(d, node) if d else None
        self.stream = stream
        self.phase, self.busy, self.since = "starting", True, time.time()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._write()
        if self.path is not None and heartbeat_s > 0:
            self._thread = threading.Thread(target=self._beat, args=(heartbeat_s,),
                                            name=f"{node}-status", daemon=True)
            self._thread.start()

    def set(self, phase: str, *, busy: bool = True) -> None:
        """Enter ``phase`` (busy: working toward ready; else waiting / ready)."""
        with self._lock:
            if phase == self.phase and busy == self.busy:
                return
            self.phase, self.busy, self.since = phase, bool(busy), time.time()
        stream = self.stream or sys.stdout
        try:
            print(f"{LOG_PREFIX} {self.node}: {phase}", file=stream, flush=True)
        except (OSError, ValueError):  # a closed or broken log must not stop the node
            pass
        self._write()

    def close(self, phase: str = "stopped") -> None:
        """Final phase; stop the heartbeat."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self.set(phase, busy=False)

    def _beat(self, period_s: float) -> None:
        while not self._stop.wait(period_s):
            self._write()

    def _write(self) -> None:
        if self.path is None:
            return
        with self._lock:
            st = NodeStatus(self.node, os.getpid(), self.phase, self.busy, self.since,
                            time.process_time(), time.time())
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        try:
            tmp.write_text(json.dumps(asdict(st)))
            os.replace(tmp, self.path)
        except OSError:  # the launcher's folder went away: the log line still says it
            pass


_current: StatusReporter | None = None


def install(reporter: StatusReporter | None) -> None:
    """Make ``reporter`` the process's reporter (what :func:`report` writes to)."""
    global _current
    _current = reporter


def report(phase: str, *, busy: bool = True) -> None:
    """Report a phase on the process's reporter (nothing when none is installed)."""
    if _current is not None:
        _current.set(phase, busy=busy)


def die_with_parent(sig: int = signal.SIGTERM) -> None:
    """When started by the launcher (``ROTOR_TWIN_PARENT_PID`` names it), have the kernel
    send ``sig`` to this process when the launcher dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``), so a launcher killed with SIGKILL leaves no node behind;
    a launcher that died before the call is noticed here and the node exits at once.
    A node started by hand (no such variable) lives as its user chose (``nohup``, ...)."""
    expected = os.environ.get(ENV_PARENT_PID)
    if not expected:
        return
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if expected.isdigit() and os.getppid() != int(expected):
        print(f"{LOG_PREFIX} parent process {expected} is gone: exiting", file=sys.stderr,
              flush=True)
        os._exit(0)
