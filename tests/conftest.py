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
_BASE_DOMAIN = int(os.environ.get("ROS_DOMAIN_ID") or (os.getpid() % 101 + 1))
_domain_counter = itertools.count()


def _next_domain_id() -> int:
    return (_BASE_DOMAIN - 1 + next(_domain_counter)) % 101 + 1


_CONFIG = Path(__file__).resolve().parents[1] / "config"


@pytest.fixture(scope="session")
def two_span():
    """The paper's case A (config/two_span.yaml), assembled once per run."""
    from rotor_twin.model.assembly import load_model

    return load_model(_CONFIG / "two_span.yaml")


@pytest.fixture(scope="session")
def dual_rotor():
    """The paper's case B (config/dual_rotor.yaml), assembled once per run."""
    from rotor_twin.model.assembly import load_model

    return load_model(_CONFIG / "dual_rotor.yaml")


@pytest.fixture(autouse=True)
def ros_domain_id(monkeypatch) -> int:
    """Give each test its own ROS_DOMAIN_ID; insist that discovery stays on localhost."""
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST", (
        "tests must run with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
    )
    domain = _next_domain_id()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    return domain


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
