"""rotor_twin_msgs: the generated types work with rclpy (serialization, pub/sub, services)."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
PUBLISHER = HERE / "probe_block_publisher.py"


def _load_helper():
    spec = importlib.util.spec_from_file_location("probe_block_publisher", PUBLISHER)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_probe_block_from_other_process(ros_node, ros_domain_id, tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from rotor_twin_msgs.msg import ProbeBlock

    helper = _load_helper()
    topic = "/test/probe_block"
    received = []
    got = threading.Event()

    def on_block(msg):
        if not got.is_set():
            received.append(msg)
            got.set()

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    ros_node.create_subscription(ProbeBlock, topic, on_block, qos)

    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))
    log_path = tmp_path / "publisher.log"
    with open(log_path, "wb") as log_file:
        proc = subprocess.Popen(
            [sys.executable, str(PUBLISHER), topic],
            stdin=subprocess.PIPE,
            stdout=log_file,
            stderr=subprocess.STDOUT,
            env=env,
        )
    try:
        arrived = got.wait(timeout=60.0)
    finally:
        proc.stdin.close()  # tells the publisher to stop
        try:
            proc.wait(timeout=20.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    log = log_path.read_text(errors="replace")
    assert arrived, f"no ProbeBlock received within 60 s; publisher output:\n{log}"
    assert proc.returncode == 0, f"publisher exited with {proc.returncode}:\n{log}"

    msg = received[0]
    seq = msg.sequence
    t0, data, speed, angle, keyphasor = helper.block_values(seq)
    assert list(msg.probe_names) == helper.PROBES
    assert msg.samples_per_probe == helper.SAMPLES
    assert msg.sample_rate_hz == helper.RATE_HZ
    assert msg.machine == "rotor" and msg.header.frame_id == ""
    assert msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 == pytest.approx(t0, abs=1e-9)
    assert len(msg.data) == len(helper.PROBES) * helper.SAMPLES
    assert list(msg.data) == data  # bit-exact
    assert list(msg.speed_rad_s) == speed
    assert list(msg.shaft_angle_rad) == angle
    assert list(msg.keyphasor_times) == keyphasor
    assert len(keyphasor) >= 1


def test_set_speed_serialization_roundtrip():
    from rclpy.serialization import deserialize_message, serialize_message

    from rotor_twin_msgs.srv import SetSpeed

    req = SetSpeed.Request(target_rad_s=314.159, ramp_rad_s2=0.0, source="/m1/test: check")
    back = deserialize_message(serialize_message(req), SetSpeed.Request)
    assert back == req
    assert back.target_rad_s == 314.159 and back.source == "/m1/test: check"

    resp = SetSpeed.Response(accepted=False, reason="above trip speed", current_rad_s=12.5)
    back = deserialize_message(serialize_message(resp), SetSpeed.Response)
    assert back == resp
    assert back.reason == "above trip speed"


def test_other_interfaces_roundtrip():
    from diagnostic_msgs.msg import KeyValue
    from rclpy.serialization import deserialize_message, serialize_message

    from rotor_twin_msgs.msg import FaultReport, HarmonicAmplitude, SteadyStatePrediction
    from rotor_twin_msgs.srv import SetFault

    req = SetFault.Request(
        name="rub_disc",
        kind="rub",
        action=SetFault.Request.ACTION_INJECT,
        parameters=[KeyValue(key="clearance_m", value="1e-4")],
    )
    assert deserialize_message(serialize_message(req), SetFault.Request) == req

    pred = SteadyStatePrediction(
        speeds_rad_s=[100.0],
        harmonic_frequencies_rad_s=[100.0, 200.0],
        harmonic_indices=[1, 2],
        n_base_frequencies=1,
        probes=[HarmonicAmplitude(probe_name="brg1:x", real=[1e-5, 2e-6], imag=[-3e-6, 0.0])],
        orbit_x=[1e-5, 0.0],
        orbit_y=[0.0, 1e-5],
        stability=SteadyStatePrediction.STABILITY_STABLE,
        converged=True,
        solve_time_s=0.01,
        message="ok",
    )
    back = deserialize_message(serialize_message(pred), SteadyStatePrediction)
    assert back == pred
    assert list(back.probes[0].imag) == [-3e-6, 0.0]

    rep = FaultReport(
        kind="crack",
        confidence=0.8,
        active=True,
        evidence=[KeyValue(key="ratio_2x_1x", value="0.4")],
    )
    rep.onset.sec = 12
    assert deserialize_message(serialize_message(rep), FaultReport) == rep


def test_set_speed_service_call(ros_node):
    from rotor_twin_msgs.srv import SetSpeed

    def handle(request, response):
        response.accepted = request.target_rad_s <= 500.0
        response.reason = "" if response.accepted else "above trip speed"
        response.current_rad_s = 42.0
        return response

    ros_node.create_service(SetSpeed, "/test/set_speed", handle)
    client = ros_node.create_client(SetSpeed, "/test/set_speed")
    assert client.wait_for_service(timeout_sec=30.0)
    done = threading.Event()
    future = client.call_async(SetSpeed.Request(target_rad_s=600.0))
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(timeout=30.0)
    resp = future.result()
    assert not resp.accepted
    assert resp.reason == "above trip speed"
    assert resp.current_rad_s == 42.0


def test_ament_index_finds_packages():
    from ament_index_python.packages import get_package_share_directory

    msgs_share = Path(get_package_share_directory("rotor_twin_msgs"))
    for name in ("ProbeBlock", "HarmonicAmplitude", "SteadyStatePrediction", "FaultReport"):
        assert (msgs_share / "msg" / f"{name}.msg").is_file()
    for name in ("SetSpeed", "SetFault"):
        assert (msgs_share / "srv" / f"{name}.srv").is_file()
    twin_share = Path(get_package_share_directory("rotor_twin"))
    assert (twin_share / "package.xml").is_file()
