"""The launcher under accidents: killed itself, a node killed under it, a run longer than
any wall-clock limit. The launcher runs as a user starts it (``rotor-twin launch`` in a
process of its own) or in-process; nodes on the test's own ROS_DOMAIN_ID (loopback).
Waits are on conditions (status files, output lines, bag growth), never timed asserts."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from rotor_twin.nodes import status

# a cold kernel cache makes the first start-up compile for minutes: the launcher waits
# for it (that is the point), so the tests do too
pytestmark = [pytest.mark.ros, pytest.mark.timeout(1200)]

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"
NODE_NAMES = ("integrator", "steady_state", "comparator", "recorder")


def _gone(pid: int) -> bool:
    """Whether ``pid`` no longer runs (a zombie counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def _wait(cond, timeout_s: float, what: str) -> None:
    ev = threading.Event()
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        ev.wait(0.05)


class LauncherProcess:
    """``rotor-twin launch ...`` as a child process, its output collected line by line."""

    def __init__(self, out: Path, *args: str) -> None:
        self.out = out
        self.logs = out / "logs"
        cmd = [sys.executable, "-m", "rotor_twin.cli.main", "launch", str(CONFIG),
               "--output", str(out), *args]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, start_new_session=True)
        self.stdout: list[str] = []
        self.stderr: list[str] = []
        self._threads = [threading.Thread(target=self._read, args=(s, sink), daemon=True)
                         for s, sink in ((self.proc.stdout, self.stdout),
                                         (self.proc.stderr, self.stderr))]
        for t in self._threads:
            t.start()

    @staticmethod
    def _read(stream, sink: list[str]) -> None:
        for line in stream:
            sink.append(line.rstrip("\n"))

    def said(self, text: str) -> bool:
        """A line of its output (progress lines go to stderr, the summary to stdout)."""
        return any(text in line for line in self.stdout + self.stderr)

    def status(self, node: str) -> status.NodeStatus | None:
        return status.read_status(status.status_path(self.logs, node))

    def node_pids(self) -> dict[str, int]:
        return {n: st.pid for n in NODE_NAMES if (st := self.status(n)) is not None}

    def finish(self, timeout_s: float) -> int:
        rc = self.proc.wait(timeout=timeout_s)
        for t in self._threads:
            t.join(timeout=5)
        return rc

    def kill_all(self) -> None:
        """Teardown: nothing of this run may survive the test."""
        for pid in [self.proc.pid, *self.node_pids().values()]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def output(self) -> str:
        return "\n".join(self.stdout + self.stderr)


def _tracebacks(logs: Path, names=NODE_NAMES) -> dict[str, str]:
    out = {}
    for n in names:
        text = (logs / f"{n}.log").read_text(errors="replace")
        if "Traceback" in text or "Exception" in text:
            out[n] = text[-3000:]
    return out


def _probe_sequences(bag_dir: Path) -> list[int]:
    from rotor_twin.io.bag_reader import open_bag

    with open_bag(bag_dir) as bag:
        return [int(bag.decode(m).sequence) for m in bag.messages(["/rotor/probes"])]


@pytest.mark.parametrize("when", ["during start-up", "while running"])
def test_killed_launcher_leaves_no_node_running(tmp_path, ros_domain_id, when):
    """SIGKILL of the launcher: every node ends within seconds (the kernel sends them
    SIGTERM), the recorder closing its bag."""
    run = LauncherProcess(tmp_path / "run", "--duration", "600", "--mode", "fast")
    try:
        if when == "during start-up":
            _wait(lambda: len(run.node_pids()) == 4, 120, "the four nodes to report")
        else:
            _wait(lambda: run.said("node set up") or run.proc.poll() is not None, 600,
                  "the node set to come up")
            assert run.proc.poll() is None, run.output()
            mcap = run.out / "bag" / "bag_0.mcap"
            _wait(lambda: mcap.exists() and mcap.stat().st_size > 200_000, 120,
                  "the recorder to write blocks")
        pids = run.node_pids()
        run.proc.send_signal(signal.SIGKILL)
        run.finish(10)
        t_kill = time.monotonic()
        _wait(lambda: all(_gone(p) for p in pids.values()), 10.0,
              f"the nodes {pids} to end after the launcher was killed")
        print(f"{when}: all nodes gone {time.monotonic() - t_kill:.2f} s after SIGKILL")
    finally:
        run.kill_all()
    for n in NODE_NAMES:
        assert run.status(n).phase.startswith(("stopped", "failed")) or n == "recorder", \
            (n, run.status(n))
    assert not _tracebacks(run.logs)
    if when == "while running":  # the recorder got SIGTERM and closed the bag complete
        from rotor_twin.io.bag_reader import open_bag

        with open_bag(run.out / "bag") as bag:
            assert not bag.truncated
        seqs = _probe_sequences(run.out / "bag")
        assert len(seqs) > 50 and seqs == list(range(len(seqs)))
    else:  # a node in start-up ends at once, whatever it was doing
        st = run.status("integrator")
        assert st.phase.startswith("stopped by SIGTERM during start-up"), st


@pytest.mark.parametrize("victim", ["integrator", "comparator", "recorder"])
def test_killed_node_ends_the_run_with_a_clear_message(tmp_path, ros_domain_id, victim):
    """SIGKILL of a node: the launcher names it, how it ended and its last log lines,
    stops the others cleanly (no traceback in their logs) and closes the bag, which
    holds every block without a gap (the recorder killed: up to its last chunk)."""
    run = LauncherProcess(tmp_path / "run", "--duration", "600", "--mode", "fast")
    try:
        _wait(lambda: run.said("node set up") or run.proc.poll() is not None, 600,
              "the node set to come up")
        assert run.proc.poll() is None, run.output()
        mcap = run.out / "bag" / "bag_0.mcap"
        _wait(lambda: mcap.exists() and mcap.stat().st_size > 200_000, 120,
              "the recorder to write blocks")
        pid = run.node_pids()[victim]
        os.kill(pid, signal.SIGKILL)
        rc = run.finish(120)
    finally:
        run.kill_all()
    err = "\n".join(run.stderr)
    assert rc == 1, run.output()
    assert f"error: node {victim} was killed by SIGKILL while running to t = 600 s" in err
    assert f"log: {run.logs / (victim + '.log')}" in err and "last lines:" in err
    others = [n for n in NODE_NAMES if n != victim]
    for n in others:
        log = (run.logs / f"{n}.log").read_text(errors="replace")[-3000:]
        assert run.status(n).phase.startswith("stopped"), (n, run.status(n), err, log)
        assert _gone(run.status(n).pid)
    assert not _tracebacks(run.logs, others), _tracebacks(run.logs, others)
    assert ("cut short" if victim == "recorder" else "closed complete") in err
    from rotor_twin.io.bag_reader import open_bag

    with open_bag(run.out / "bag") as bag:  # closed, or (the recorder killed) reindexed
        assert not bag.truncated, bag.truncation_message
    seqs = _probe_sequences(run.out / "bag")
    assert len(seqs) > 50 and seqs == list(range(len(seqs)))


def test_duration_run_longer_than_the_stall_limit_completes(tmp_path, ros_domain_id,
                                                            monkeypatch):
    """A --duration run is limited by progress (simulated time advancing), not by its
    length: with a stall limit of 2 s, a run that takes several times that completes,
    and its end is taken from the integrator's own report."""
    from rotor_twin.nodes import launch as launch_mod

    monkeypatch.setattr(launch_mod, "RUN_STALL_S", 2.0)
    cfg = tmp_path / "twin.yaml"
    text = CONFIG.read_text()
    assert "    max_real_time_factor: 0.0" in text
    cfg.write_text(text.replace("    max_real_time_factor: 0.0", "    max_real_time_factor: 2.0"))
    duration = 10.0
    res = launch_mod.launch(cfg, output_dir=tmp_path / "run", duration_s=duration,
                            mode="fast", progress=lambda s: None)
    assert res.sim_time_s >= duration - 1e-6
    assert res.wall_time_s - res.startup_s > 2 * 2.0  # it ran longer than the limit
    n_blocks = round(duration * 10_000.0 / 100)
    assert res.integrator_blocks == n_blocks == res.topic_counts["/rotor/probes"]
    seqs = _probe_sequences(res.bag_dir)
    assert seqs == list(range(n_blocks))
    assert not _tracebacks(tmp_path / "run" / "logs")


def test_end_of_a_run_is_read_from_the_integrators_report():
    """/clock's last message may be lost; the integrator's report of being held at the
    hold says the run reached it. An older hold does not."""
    from rotor_twin.nodes.launch import at_hold

    held = {"held": "True", "hold_until_s": "400.0", "sim_time_s": "400.0"}
    assert at_hold(399.99, held, 400.0)
    assert at_hold(400.0, {}, 400.0)
    assert not at_hold(399.99, {**held, "hold_until_s": "390.0"}, 400.0)
    assert not at_hold(399.99, {**held, "held": "False"}, 400.0)
    assert not at_hold(399.99, {}, 400.0)
