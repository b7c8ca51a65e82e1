"""The Foxglove bridge over the Foxglove WebSocket protocol: a client subscribes to the
probe channel and decodes blocks that are the integrator's, bit for bit."""

from __future__ import annotations

import json
import struct
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"


def test_websocket_client_gets_the_integrators_probe_blocks(ros_node, node_processes,
                                                             tmp_path):
    from rclpy.serialization import deserialize_message
    from rotor_twin.nodes import common
    from ws_client import WebSocket

    from rotor_twin_msgs.msg import ProbeBlock

    nodes = node_processes
    direct: dict[int, ProbeBlock] = {}
    port: list[int] = []
    ros_node.create_subscription(ProbeBlock, common.PROBES_TOPIC,
                                 lambda m: direct.setdefault(int(m.sequence), m),
                                 common.PROBES_PUB_QOS)
    ros_node.create_subscription(
        common.DiagnosticArray, common.DIAGNOSTICS_TOPIC,
        lambda m: port.extend(int(kv.value) for st in m.status
                              if st.name == "foxglove_bridge: server"
                              for kv in st.values if kv.key == "port"), common.EVENTS_QOS)
    nodes.start("foxglove_bridge", tmp_path / "bridge.log", "port:=0", params_file=CONFIG)
    nodes.start("integrator", tmp_path / "integrator.log", "mode:=fast",
                "max_real_time_factor:=1.0", "initial_speed_rad_s:=300.0",
                "wait_for_subscribers:=2", params_file=CONFIG)
    nodes.wait(lambda: port and len(direct) > 5, 240.0, "the bridge's port and first blocks")

    ws = WebSocket("127.0.0.1", port[-1], "foxglove.sdk.v1")
    try:
        assert ws.headers.get("sec-websocket-protocol") == "foxglove.sdk.v1"
        channels = {}
        deadline = time.monotonic() + 30
        while not {"/probes", "/view/vectors"} <= set(channels):
            assert time.monotonic() < deadline, channels
            op, data = ws.recv()
            if op == 1:
                msg = json.loads(data)
                if msg.get("op") == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
        probes = channels["/probes"]
        assert (probes["encoding"], probes["schemaName"], probes["schemaEncoding"]) == \
            ("cdr", "rotor_twin_msgs/msg/ProbeBlock", "ros2msg")
        assert "float64[] data" in probes["schema"]
        ws.send_json({"op": "subscribe", "subscriptions": [
            {"id": 1, "channelId": probes["id"]},
            {"id": 2, "channelId": channels["/view/vectors"]["id"]}]})
        got, vectors = [], []
        deadline = time.monotonic() + 60
        while len(got) < 10 or not vectors:
            assert time.monotonic() < deadline, (len(got), len(vectors))
            op, data = ws.recv()
            if op != 2 or data[0] != 0x01:  # MessageData
                continue
            sub, log_ns = struct.unpack_from("<IQ", data, 1)
            payload = data[13:]
            if sub == 1:
                got.append((log_ns, deserialize_message(payload, ProbeBlock)))
            elif sub == 2:
                vectors.append(json.loads(payload))
    finally:
        ws.close()

    # every block received over the WebSocket is the integrator's block of that sequence
    nodes.wait(lambda: all(b.sequence in direct for _, b in got), 30.0, "direct blocks")
    for log_ns, b in got:
        d = direct[int(b.sequence)]
        assert list(b.data) == list(d.data)  # bit-exact
        assert list(b.probe_names) == list(d.probe_names) and b.machine == d.machine
        assert (b.header.stamp.sec, b.header.stamp.nanosec) == \
            (d.header.stamp.sec, d.header.stamp.nanosec)
        assert log_ns == b.header.stamp.sec * 10**9 + b.header.stamp.nanosec
    # the 1x view: every probe, a vibration of the unbalanced rotor at 300 rad/s
    v = vectors[-1]["probes"]
    assert [p["name"] for p in v] == list(got[0][1].probe_names)
    assert all(p["measured"]["order1"]["amplitude_um"] > 0.1 for p in v), v
