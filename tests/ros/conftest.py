"""Setup for the recorder ROS tests: source tree importable, loopback DDS, own domain ids."""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

PKG_ROOT = Path(__file__).resolve().parents[2] / "src" / "rotor_twin"
if str(PKG_ROOT) not in sys.path:
    sys.path.insert(0, str(PKG_ROOT))

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")
os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "ros: needs rclpy and a DDS middleware (slower)")


@pytest.fixture
def recorder_domain(ros_domain_id: int, monkeypatch: pytest.MonkeyPatch) -> int:
    """The test's own ROS_DOMAIN_ID (claimed machine-wide by the top-level conftest,
    inherited by the subprocesses it starts)."""
    domain = ros_domain_id
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env_path = os.pathsep.join(p for p in (str(PKG_ROOT), os.environ.get("PYTHONPATH")) if p)
    monkeypatch.setenv("PYTHONPATH", env_path)
    return domain


@pytest.fixture
def talker_node(recorder_domain: int) -> Iterator[Any]:
    """An rclpy node in its own context on the test's domain, spun in a background thread."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    ctx = Context()
    rclpy.init(context=ctx, domain_id=recorder_domain)
    node = rclpy.create_node("test_talker", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)

    def spin() -> None:
        try:
            executor.spin()
        except ExternalShutdownException:
            pass

    thread = threading.Thread(target=spin, name="talker-executor", daemon=True)
    thread.start()
    try:
        yield node
    finally:
        executor.shutdown(timeout_sec=2.0)
        thread.join(timeout=5.0)
        executor.remove_node(node)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
