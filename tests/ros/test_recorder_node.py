"""The recorder node in a subprocess records a talker completely and closes cleanly on signals."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from rotor_twin.io.bag_reader import open_bag

pytestmark = pytest.mark.ros

N = 150  # messages per topic, ~3 s at 50 Hz
CHATTER = "/test/chatter"


def _wait_for(condition: Any, timeout: float, what: str) -> None:
    """Poll a graph condition (DDS matching has no event to wait on) until true or timeout."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.02)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_recorder_records_talker(tmp_path: Path, talker_node: Any, signum: int) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from std_msgs.msg import String

    bag = tmp_path / "rec"
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pub_chatter = talker_node.create_publisher(String, CHATTER, qos)
    pub_diag = talker_node.create_publisher(DiagnosticArray, "/diagnostics", qos)
    status_seen = threading.Event()
    status_values: dict[str, str] = {}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == "recorder: bag":
                status_values.update({kv.key: kv.value for kv in st.values})
                status_seen.set()

    talker_node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)

    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rotor_twin.nodes.recorder",
            "--ros-args",
            "-p",
            f"bag_dir:={bag}",
            "-p",
            f"topics:=['{CHATTER}', '/diagnostics']",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        _wait_for(
            lambda: pub_chatter.get_subscription_count() >= 1
            and pub_diag.get_subscription_count() >= 2,  # the recorder and ourselves
            30.0,
            "the recorder to subscribe",
        )
        assert status_seen.wait(10.0), "no 'recorder: bag' status on /diagnostics"
        assert {"messages written", "bytes", "file"} <= set(status_values)

        for i in range(N):
            pub_chatter.publish(String(data=f"seq {i}"))
            diag = DiagnosticArray()
            diag.status = [
                DiagnosticStatus(
                    level=DiagnosticStatus.OK,
                    name="talker: seq",
                    hardware_id="test",
                    values=[KeyValue(key="seq", value=str(i))],
                )
            ]
            pub_diag.publish(diag)
            time.sleep(0.02)  # pacing (~50 Hz), not synchronisation
        # Reliable delivery: every message is acknowledged by the recorder's reader.
        assert pub_chatter.wait_for_all_acked(Duration(seconds=10))
        assert pub_diag.wait_for_all_acked(Duration(seconds=10))
        proc.send_signal(signum)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, out
    assert "bag closed" in out, out

    with open_bag(bag) as b:
        assert not b.truncated
        chatter, diag_seqs, own_status = [], [], 0
        for rec in b.records():
            msg = b.decode(rec)
            if rec.topic == CHATTER:
                chatter.append(int(msg.data.split()[1]))
            elif rec.topic == "/diagnostics":
                for st in msg.status:
                    if st.name == "talker: seq":
                        diag_seqs.append(int(st.values[0].value))
                    elif st.name == "recorder: bag":
                        own_status += 1
            assert rec.publish_time_ns <= rec.log_time_ns + 1_000_000  # source before receive
        topics = b.topics()
    # Subscribed before the first message: everything from 0 to N-1, no gap, no duplicate.
    assert chatter == list(range(N))
    assert diag_seqs == list(range(N))
    assert topics[CHATTER].message_count == N
    assert topics["/diagnostics"].message_count == N + own_status
    assert "reliability: reliable" in topics[CHATTER].offered_qos_profiles

    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic == CHATTER]
        texts = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages(conns)]
    assert texts == [f"seq {i}" for i in range(N)]
