"""The launcher's watch over its node processes (ROS-free): alive, busy, stuck or dead.

:class:`NodeProcess` runs one node in its own process group with its log (stdout and
stderr) in a file, tied to the launcher's life (the node calls
:func:`~rotor_twin.nodes.status.die_with_parent`; the launcher's pid and the status folder
go to it in its environment). :class:`NodeSet` reads what each node reports
(:mod:`rotor_twin.nodes.status`: its phase, busy or waiting) and its CPU time, and
:meth:`NodeSet.wait` waits on *progress*, never on a blind deadline: a wait fails only
after ``stall_s`` without any sign of progress, and then names each node it waited on,
what it was doing, its log and the log's last lines. A node that dies is reported the
same way (:class:`NodeDied`).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from rotor_twin.errors import RotorTwinError
from rotor_twin.nodes import status
from rotor_twin.nodes.loopback import loopback_env

#: CPU time (s) a busy node must add to count as progress (a stuck process adds ~0).
CPU_PROGRESS_S = 0.3
#: Wall time (s) a busy phase lasts before it gets a line of its own (quick ones do not).
ANNOUNCE_AFTER_S = 2.0
#: Wall time (s) between "still ..." lines for a node that stays in one busy phase.
STILL_PERIOD_S = 30.0


class LaunchError(RotorTwinError, RuntimeError):
    """The node set could not be started or run; the message says which node and why.
    ``result``: what the run got to (set by the launcher once the set is stopped)."""

    result = None


class NodeDied(LaunchError):
    """A node process ended on its own; the message names it, how it ended, what it was
    doing and its log's last lines."""

    def __init__(self, node: NodeProcess, context: str) -> None:
        self.node = node
        st = node.status()
        doing = f"; it was: {st.phase}" if st else ""
        super().__init__(f"node {node.name} {node.exit_description()} {context}{doing}\n"
                         f"{node.log_excerpt()}")


def fmt_duration(s: float) -> str:
    """'45 s', '3 min 05 s'."""
    s = max(float(s), 0.0)
    if s < 60:
        return f"{s:.0f} s"
    return f"{int(s // 60)} min {int(s % 60):02d} s"


def child_env(status_dir: Path | None = None) -> dict[str, str]:
    """The node processes' environment: loopback DDS, message packages findable, the
    launcher's pid (the nodes die with it) and the folder for their status files.

    With no ``ROS_DOMAIN_ID`` set, the launcher picks one of its own (also for its own
    in-process scenario node), so the twin does not meet other ROS graphs."""
    os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 101 + 1))
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(prefixes)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.update(loopback_env(env))  # DDS on 127.0.0.1 / shared memory only (nodes/loopback.py)
    env[status.ENV_PARENT_PID] = str(os.getpid())
    if status_dir is not None:
        env[status.ENV_STATUS_DIR] = str(status_dir)
    else:
        env.pop(status.ENV_STATUS_DIR, None)
    return env


def node_command(script: str, module: str) -> list[str]:
    """The node's console script next to this interpreter, else ``python -m module``."""
    exe = Path(sys.executable).parent / script
    if exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)]
    found = shutil.which(script)
    if found and Path(found).parent == Path(sys.executable).parent:
        return [found]
    return [sys.executable, "-m", module]


def process_cpu_s(pid: int) -> float | None:
    """CPU time (user + system, s) of a live process, from /proc; None if unknown."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


class NodeProcess:
    """One node running as a child process in its own process group."""

    def __init__(self, name: str, cmd: list[str], log_path: Path, env: dict[str, str]):
        self.name, self.cmd, self.log_path = name, cmd, Path(log_path)
        sdir = env.get(status.ENV_STATUS_DIR)
        self.status_path = status.status_path(sdir, name) if sdir else None
        if self.status_path is not None:
            self.status_path.unlink(missing_ok=True)  # a stale one from an earlier run
        self.started = time.monotonic()
        self.sent: set[int] = set()  # signals sent so far
        self.log = open(self.log_path, "wb")  # noqa: SIM115 (closed in stop)
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, env=env,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def status(self) -> status.NodeStatus | None:
        """What the node last reported (None before its first report)."""
        if self.status_path is None:
            return None
        st = status.read_status(self.status_path)
        return st if st is not None and st.pid == self.proc.pid else None

    def cpu_s(self) -> float | None:
        """CPU time the node has used (s): /proc, else its last heartbeat."""
        cpu = process_cpu_s(self.proc.pid) if self.alive() else None
        if cpu is None:
            st = self.status()
            cpu = st.cpu_s if st else None
        return cpu

    def exit_description(self) -> str:
        rc = self.proc.poll()
        if rc is None:
            return "is running"
        if rc < 0:
            try:
                return f"was killed by {signal.Signals(-rc).name}"
            except ValueError:
                return f"was killed by signal {-rc}"
        return f"exited with status {rc}"

    def signal(self, sig: int) -> None:
        self.sent.add(sig)
        if self.alive():
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout_s: float) -> int:
        """SIGTERM (unless sent already), then SIGKILL after ``timeout_s``; the exit status.

        SIGTERM, not SIGINT: every node handles both the same way once it runs, but a
        node still importing its modules would die of SIGINT with a KeyboardInterrupt
        traceback in its log, and of SIGTERM silently."""
        rc = self.proc.poll()
        if rc is None:
            for sig, wait in ((signal.SIGTERM, timeout_s), (signal.SIGKILL, 5.0)):
                if sig not in self.sent:
                    self.signal(sig)
                try:
                    rc = self.proc.wait(timeout=wait)
                    break
                except subprocess.TimeoutExpired:
                    continue
            else:
                rc = self.proc.wait()
        if not self.log.closed:
            self.log.close()
        return rc

    def tail(self, n: int = 15) -> str:
        """The log's last ``n`` lines, indented."""
        try:
            with open(self.log_path, "rb") as f:
                f.seek(0, os.SEEK_END)
                f.seek(max(f.tell() - 64 * 1024, 0))
                lines = f.read().decode(errors="replace").splitlines()[-n:]
        except OSError:
            return ""
        return "\n".join("    " + s for s in lines)

    def log_excerpt(self, n: int = 12) -> str:
        tail = self.tail(n)
        return f"  log: {self.log_path}" + (f", last lines:\n{tail}" if tail
                                            else " (empty)")


class _Track:
    """What the set last saw of one node, to tell progress from standing still."""

    def __init__(self) -> None:
        self.phase: str | None = None
        self.phase_since = time.monotonic()
        self.cpu_mark: float | None = None  # CPU time at the last progress
        self.progress_at = time.monotonic()
        self.still_at = time.monotonic()
        self.announced = False


class NodeSet:
    """The launcher's node processes, watched: deaths, phases, CPU progress.

    ``say`` gets one line per event worth a user's eye while :attr:`announce_phases`
    (start-up): a busy phase that lasts, and every half minute that it still does."""

    def __init__(self, procs: Iterable[NodeProcess], say: Callable[[str], None] = print,
                 stop: threading.Event | None = None) -> None:
        self.procs = list(procs)
        self.say = say
        self.stop = stop or threading.Event()
        self.announce_phases = True  # phase changes are printed (start-up)
        self._track = {p.name: _Track() for p in self.procs}

    def add(self, proc: NodeProcess) -> None:
        self.procs.append(proc)
        self._track[proc.name] = _Track()

    def __getitem__(self, name: str) -> NodeProcess:
        return next(p for p in self.procs if p.name == name)

    def check(self, context: str = "") -> None:
        """Raise :class:`NodeDied` for the first node found dead."""
        for p in self.procs:
            if not p.alive():
                raise NodeDied(p, context)

    def poll(self) -> bool:
        """Read every node's status and CPU time; print phase changes and lasting busy
        phases; whether any node made progress (new phase, or CPU while busy)."""
        progressed = False
        now = time.monotonic()
        for p in self.procs:
            tr = self._track[p.name]
            st = p.status()
            phase = st.phase if st else None
            if phase is not None and phase != tr.phase:
                tr.phase, tr.phase_since, tr.still_at = phase, now, now
                tr.progress_at, progressed = now, True
                tr.cpu_mark, tr.announced = p.cpu_s(), False
                continue
            cpu = p.cpu_s()
            busy = st.busy if st else True  # before its first report it is starting
            if cpu is not None and busy:
                if tr.cpu_mark is None or cpu - tr.cpu_mark >= CPU_PROGRESS_S:
                    tr.cpu_mark, tr.progress_at, progressed = cpu, now, True
            if not (busy and self.announce_phases):
                continue
            if not tr.announced and now - tr.phase_since >= ANNOUNCE_AFTER_S:
                tr.announced = True  # a busy phase worth a line: it lasts
                self.say(f"{p.name}: {phase or 'starting'}")
            elif now - tr.still_at >= STILL_PERIOD_S:
                tr.still_at = now
                self.say(f"{p.name}: still {phase or 'starting'} "
                         f"({fmt_duration(now - tr.phase_since)}"
                         + (f", {cpu:.0f} CPU-s" if cpu is not None else "") + ")")
        return progressed

    def busy_progress(self, name: str, within_s: float) -> bool:
        """Whether node ``name`` is busy and made progress within ``within_s``."""
        p = self[name]
        st = p.status()
        return bool(st and st.busy) and \
            time.monotonic() - self._track[name].progress_at < within_s

    def describe(self, name: str) -> str:
        """One node's state for a message: phase, for how long, CPU time, log, last lines."""
        p = self[name]
        st, tr = p.status(), self._track[name]
        cpu = p.cpu_s()
        if not p.alive():
            state = p.exit_description()
        elif st is None:
            state = "has reported nothing yet"
        else:
            state = (f"is {'busy: ' if st.busy else 'waiting: '}{st.phase} (for "
                     f"{fmt_duration(time.monotonic() - tr.phase_since)}"
                     + (f"; CPU time {cpu:.1f} s, unchanged for "
                        f"{fmt_duration(time.monotonic() - tr.progress_at)}"
                        if st.busy and cpu is not None else "") + ")")
        return f"node {name} {state}\n{p.log_excerpt()}"

    def wait(self, done: Callable[[], bool | list[tuple[str, str]]], *, stall_s: float,
             what: str, context: str = "", progress: Callable[[], bool] | None = None,
             period_s: float = 0.05, fail: bool = True) -> bool:
        """Wait until ``done()`` holds; whether it did (False: a stop was requested, or it
        stalled with ``fail=False``).

        ``done`` returns a bool, or the list of what is still missing as (node, item)
        pairs (empty: done); a shorter list counts as progress. Progress also comes from
        :meth:`poll` (a node's new phase, or CPU time while busy) and ``progress()``.
        After ``stall_s`` without progress: :class:`LaunchError` naming each node still
        waited on (or False if not ``fail``). A node that dies: :class:`NodeDied`."""
        last = time.monotonic()
        missing_n: int | None = None
        while True:
            self.check(context)
            res = done()
            missing = [] if res is True else ([] if res is False else list(res))
            if res is True or (res is not False and not missing):
                return True
            if self.stop.is_set():
                return False
            now = time.monotonic()
            if missing_n is None or len(missing) < missing_n:
                missing_n, last = len(missing), now
            if self.poll() or (progress is not None and progress()):
                last = now
            if now - last > stall_s:
                if not fail:
                    return False
                raise LaunchError(self._stall_message(what, missing, stall_s))
            time.sleep(period_s)

    def _stall_message(self, what: str, missing: list[tuple[str, str]], stall_s: float) -> str:
        lines = [f"{what}: no progress for {fmt_duration(stall_s)}"]
        if missing:
            lines.append("still missing: " + "; ".join(f"{n}: {item}" for n, item in missing))
        names = list(dict.fromkeys(n for n, _ in missing if n in self._track)) or \
            [p.name for p in self.procs]
        lines += [self.describe(n) for n in names]
        return "\n".join(lines)

    def stop_all(self, producers: int) -> None:
        """Stop the first ``producers`` nodes together, then the rest (the recorder last,
        so it takes what is still in flight and closes the bag complete)."""
        first, rest = self.procs[:producers], self.procs[producers:]
        for p in first:
            p.signal(signal.SIGTERM)
        for p in first:
            p.stop(timeout_s=10.0)
        for p in rest:
            p.stop(timeout_s=20.0)
