"""Node status reporting and the launcher's supervision, on plain Python child processes
(no ROS): progress is CPU time and phases, never a deadline; a stuck or dead node is named
with what it was doing and its log; a node dies with its parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest
from rotor_twin.nodes import status, supervisor
from rotor_twin.nodes.supervisor import LaunchError, NodeDied, NodeProcess, NodeSet, child_env


def _gone(pid: int) -> bool:
    """Whether ``pid`` no longer runs (a zombie counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def _child(tmp_path, name: str, body: str) -> list[str]:
    """A command running ``body`` after installing a StatusReporter named ``name``."""
    script = tmp_path / f"{name}.py"
    script.write_text("import sys, time\nfrom rotor_twin.nodes import status\n"
                      "status.die_with_parent()\n"
                      f"rep = status.StatusReporter({name!r}, heartbeat_s=0.2)\n"
                      "status.install(rep)\n" + textwrap.dedent(body))
    return [sys.executable, str(script)]


def test_reporter_writes_phase_busy_and_cpu_time(tmp_path, capsys):
    rep = status.StatusReporter("integrator", tmp_path, heartbeat_s=0.05)
    try:
        rep.set("compiling kernels: time stepping")
        st0 = status.read_status(status.status_path(tmp_path, "integrator"))
        assert st0 is not None and st0.phase == "compiling kernels: time stepping"
        assert st0.busy and st0.pid == os.getpid()
        t_end = time.process_time() + 0.3
        while time.process_time() < t_end:  # burn CPU: the heartbeat reports it
            pass
        time.sleep(0.2)
        st1 = status.read_status(status.status_path(tmp_path, "integrator"))
        assert st1.cpu_s >= st0.cpu_s + 0.25 and st1.beat > st0.beat
        rep.set("ready", busy=False)
        assert not status.read_status(status.status_path(tmp_path, "integrator")).busy
    finally:
        rep.close()
    assert status.read_status(status.status_path(tmp_path, "integrator")).phase == "stopped"
    out = capsys.readouterr().out
    assert "[status] integrator: compiling kernels: time stepping" in out
    assert "[status] integrator: ready" in out


def test_read_status_of_missing_or_broken_file_is_none(tmp_path):
    assert status.read_status(tmp_path / "none.status") is None
    (tmp_path / "bad.status").write_text("{not json")
    assert status.read_status(tmp_path / "bad.status") is None


def test_busy_node_using_cpu_is_waited_for_past_the_stall_time(tmp_path, monkeypatch):
    """A node that works (busy, CPU time advancing) for longer than the stall limit is
    never cut off; the wait ends when it reports ready. (The CPU time that counts as
    progress is scaled down with the test's short stall limit: on a machine loaded ten
    times over, the worker gets a few % of a core.)"""
    monkeypatch.setattr(supervisor, "CPU_PROGRESS_S", 0.01)
    env = child_env(tmp_path)
    cmd = _child(tmp_path, "worker", """
        rep.set("compiling kernels: time stepping")
        t = time.monotonic()
        while time.monotonic() - t < 4.0:
            pass
        rep.set("ready", busy=False)
        time.sleep(30)
    """)
    p = NodeProcess("worker", cmd, tmp_path / "worker.log", env)
    lines: list[str] = []
    nodes = NodeSet([p], say=lines.append)
    try:
        def ready():
            st = p.status()
            return [] if st and st.phase == "ready" else [("worker", "report ready")]

        t0 = time.monotonic()
        assert nodes.wait(ready, stall_s=1.5, what="worker did not come up")
        assert time.monotonic() - t0 > 3.0  # longer than the stall limit, and not failed
    finally:
        p.stop(timeout_s=5.0)
    assert "worker: compiling kernels: time stepping" in lines  # a lasting busy phase


def test_stuck_node_is_named_with_phase_log_and_last_lines(tmp_path):
    """Busy but not using CPU (waiting on something that never comes): the wait fails
    after the stall limit naming the node, its phase, its log and the log's last lines."""
    env = child_env(tmp_path)
    cmd = _child(tmp_path, "stuck", """
        print("loading something big", flush=True)
        rep.set("compiling kernels: rub")
        time.sleep(60)
    """)
    p = NodeProcess("stuck", cmd, tmp_path / "stuck.log", env)
    nodes = NodeSet([p], say=lambda s: None)
    try:
        with pytest.raises(LaunchError) as err:
            nodes.wait(lambda: [("stuck", "report ready")], stall_s=2.0,
                       what="the node set did not come up")
    finally:
        p.stop(timeout_s=5.0)
    msg = str(err.value)
    assert "the node set did not come up: no progress for 2 s" in msg
    assert "node stuck is busy: compiling kernels: rub" in msg
    assert str(tmp_path / "stuck.log") in msg and "loading something big" in msg


def test_dead_node_is_named_with_how_it_ended_and_last_lines(tmp_path):
    env = child_env(tmp_path)
    cmd = _child(tmp_path, "dies", """
        rep.set("loading model")
        print("ValueError: the rotor file is broken", flush=True)
        sys.exit(3)
    """)
    p = NodeProcess("dies", cmd, tmp_path / "dies.log", env)
    nodes = NodeSet([p], say=lambda s: None)
    try:
        with pytest.raises(NodeDied) as err:
            nodes.wait(lambda: False, stall_s=60.0, what="x",
                       context="while the node set was starting")
    finally:
        p.stop(timeout_s=5.0)
    msg = str(err.value)
    assert msg.startswith("node dies exited with status 3 while the node set was starting")
    assert "it was: loading model" in msg and "the rotor file is broken" in msg


def test_signal_during_wait_returns_false_without_error(tmp_path):
    stop = threading.Event()
    nodes = NodeSet([], say=lambda s: None, stop=stop)
    threading.Timer(0.3, stop.set).start()
    assert nodes.wait(lambda: False, stall_s=30.0, what="x") is False


@pytest.mark.parametrize("when", ["at once", "after start-up"])
def test_child_dies_with_its_parent(tmp_path, when):
    """SIGKILL of the parent (as of a launcher): the child gets SIGTERM from the kernel
    (PR_SET_PDEATHSIG) and ends; a child whose parent died before it could ask for that
    notices it (ROTOR_TWIN_PARENT_PID) and ends too."""
    delay = 0.0 if when == "at once" else 1.0
    parent = tmp_path / "parent.py"
    child = _child(tmp_path, "child", """
        rep.set("ready", busy=False)
        time.sleep(120)
    """)
    parent.write_text(textwrap.dedent(f"""
        import subprocess, sys, time
        from rotor_twin.nodes.supervisor import NodeProcess, child_env
        p = NodeProcess("child", {child!r}, {str(tmp_path / 'child.log')!r},
                        child_env({str(tmp_path)!r}))
        print(p.pid, flush=True)
        time.sleep(120)
    """))
    par = subprocess.Popen([sys.executable, str(parent)], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(par.stdout.readline())
        if delay:
            deadline = time.monotonic() + 60
            while (st := status.read_status(tmp_path / "child.status")) is None or \
                    st.phase != "ready":
                assert time.monotonic() < deadline, (tmp_path / "child.log").read_text()
                time.sleep(0.05)
        par.send_signal(signal.SIGKILL)
        par.wait(timeout=10)
        deadline = time.monotonic() + 10
        while not _gone(pid):
            assert time.monotonic() < deadline, f"child {pid} outlived its parent"
            time.sleep(0.05)
    finally:
        if par.poll() is None:
            par.kill()
        try:
            os.kill(pid, signal.SIGKILL)
        except (ProcessLookupError, UnboundLocalError):
            pass
