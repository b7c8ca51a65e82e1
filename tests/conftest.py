"""Shared test fixtures.

Network isolation: DDS traffic stays on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) and
every test gets a ROS_DOMAIN_ID of its own (also inherited by subprocesses it starts).

ROS fixtures (rclpy imported lazily, so tests without ROS do not need it):

- ``ros_domain_id``: the test's domain id (int, 1..101); also in ``os.environ``.
- ``ros_node``: an rclpy node in its own ``Context`` on that domain, spun by a
  ``SingleThreadedExecutor`` in a background thread; shut down cleanly at teardown.
  Wait on ``threading.Event``s set from callbacks, never on bare sleeps.
"""

from __future__ import annotations

import itertools
import os
import re
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

_DEFAULT_ENV = {
    "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
    "ROS_PYTHON_CHECK_FIELDS": "1",
    "MPLBACKEND": "Agg",
    # Small dense eigenproblems run 3-10x slower with threaded BLAS on 2 shared cores.
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
}
for _k, _v in _DEFAULT_ENV.items():
    os.environ.setdefault(_k, _v)

# Property-based tests: random examples while developing; in CI (CI=true) a fixed
# sequence, so a run on main is reproducible.
try:
    from hypothesis import settings as _hyp_settings

    _hyp_settings.register_profile("ci", derandomize=True, database=None)
    if os.environ.get("CI"):
        _hyp_settings.load_profile("ci")
except ImportError:  # pragma: no cover - hypothesis is in requirements.lock
    pass

# Base of this run's domain ids: the one ./twin chose for the run, else derived from the PID.
# Each test claims a free id from there (a machine-wide file lock, rotor_twin.nodes.domain),
# so concurrent runs (another checkout's tests, a twin) never share a domain.
_BASE_DOMAIN = int(os.environ.get("ROS_DOMAIN_ID") or (os.getpid() % 101 + 1))
_domain_counter = itertools.count()


def claim_test_domain():
    """Claim a free ROS domain id for one test (held until ``release()``)."""
    from rotor_twin.nodes.domain import claim_free_domain

    return claim_free_domain(_BASE_DOMAIN + next(_domain_counter))


_CONFIG = Path(__file__).resolve().parents[1] / "config"


@pytest.fixture(scope="session")
def two_span():
    """The paper's case A (config/two_span.yaml), assembled once per run."""
    from rotor_twin.io.rotor_file import load_model

    return load_model(_CONFIG / "two_span.yaml")


@pytest.fixture(scope="session")
def dual_rotor():
    """The paper's case B (config/dual_rotor.yaml), assembled once per run."""
    from rotor_twin.io.rotor_file import load_model

    return load_model(_CONFIG / "dual_rotor.yaml")


def launch_default_scenario(output_dir: Path, config: Path | None = None):
    """Run the default scenario (config/scenario_default.yaml, fast mode) with the
    launcher on a domain of its own; the LaunchResult."""
    from rotor_twin.nodes.launch import launch
    from rotor_twin.nodes.scenario import load_scenario

    claim = claim_test_domain()
    before = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(claim.domain_id)
    try:
        return launch(config or _CONFIG / "twin.yaml", output_dir=output_dir,
                      scenario=load_scenario(_CONFIG / "scenario_default.yaml"),
                      progress=lambda s: None)
    finally:
        if before is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = before
        claim.release()


@pytest.fixture(scope="session")
def launch_default():
    """:func:`launch_default_scenario`, for a test that runs the scenario once more."""
    return launch_default_scenario


@pytest.fixture(scope="session")
def default_scenario_run(tmp_path_factory):
    """The default scenario run once for the session (shared by the determinism, bag-time
    and replay tests): the launcher's LaunchResult, its bag under ``result.bag_dir``."""
    return launch_default_scenario(tmp_path_factory.mktemp("default_run") / "run")


@pytest.fixture(autouse=True)
def ros_domain_id(monkeypatch) -> Iterator[int]:
    """Give each test its own ROS_DOMAIN_ID; insist that discovery stays on localhost."""
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST", (
        "tests must run with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
    )
    claim = claim_test_domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(claim.domain_id))
    try:
        yield claim.domain_id
    finally:
        claim.release()


@pytest.fixture
def ros_node(request, ros_domain_id):
    """An rclpy node on the test's domain, spun in a background thread."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    name = "test_" + re.sub(r"\W", "_", request.node.name)[:40]
    node = rclpy.create_node(name, context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)

    def spin():
        try:
            executor.spin()
        except ExternalShutdownException:
            pass

    thread = threading.Thread(target=spin, name="ros-executor", daemon=True)
    thread.start()
    try:
        yield node
    finally:
        executor.shutdown(timeout_sec=2.0)
        thread.join(timeout=5.0)
        executor.remove_node(node)
        node.destroy_node()
        rclpy.shutdown(context=ctx)


class NodeProcesses:
    """Twin nodes as separate processes (``python -m rotor_twin.nodes.<module>``) on the
    test's domain, each in its own process group; what is still running at teardown is
    stopped (SIGINT, then SIGKILL)."""

    def __init__(self) -> None:
        self.procs: list = []
        self.params_file = None  # default --params-file for start()

    def start(self, module: str, log, *params: str, params_file=None, ros_args=()):
        """Start ``rotor_twin.nodes.<module>`` with ``-p`` params and extra ``--ros-args``
        (e.g. ``["-r", "__ns:=/rotor"]``)."""
        import subprocess
        import sys

        cmd = [sys.executable, "-m", f"rotor_twin.nodes.{module}", "--ros-args"]
        params_file = params_file or self.params_file
        if params_file is not None:
            cmd += ["--params-file", str(params_file)]
        for p in params:
            cmd += ["-p", p]
        cmd += list(ros_args)
        env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
        proc = subprocess.Popen(cmd, stdout=open(log, "wb"), stderr=subprocess.STDOUT,
                                env=env, start_new_session=True)
        self.procs.append(proc)
        return proc

    @staticmethod
    def stop(proc) -> None:
        """SIGINT to the process group, SIGKILL if it has not ended after 20 s."""
        import signal
        import subprocess

        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()

    @staticmethod
    def wait(cond, timeout: float, what: str, period: float = 0.02) -> None:
        """Wait until ``cond()`` holds; fail naming ``what`` after ``timeout`` s."""
        import time

        ev = threading.Event()
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what}")
            ev.wait(period)

    def stop_all(self) -> None:
        for proc in self.procs:
            self.stop(proc)


@pytest.fixture
def small_disk(tmp_path):
    """``make(size_kb) -> Path``: a tmpfs of that size, a disk that really fills up (ENOSPC).

    Needs root and a working ``mount`` (skips, saying so, otherwise); unmounted at teardown."""
    import subprocess

    mounts: list[Path] = []

    def make(size_kb: int) -> Path:
        if os.geteuid() != 0:
            pytest.skip("a small disk is a tmpfs mount, which needs root")
        where = tmp_path / f"disk{len(mounts)}"
        where.mkdir()
        res = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={int(size_kb)}k", "tmpfs",
                              str(where)], capture_output=True, text=True)
        if res.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {res.stderr.strip()}")
        mounts.append(where)
        return where

    try:
        yield make
    finally:
        for m in reversed(mounts):
            subprocess.run(["umount", "-l", str(m)], capture_output=True)


@pytest.fixture
def node_processes():
    """Start twin nodes in separate processes; all are stopped at teardown."""
    procs = NodeProcesses()
    try:
        yield procs
    finally:
        procs.stop_all()

