"""Parameters of the twin's nodes: descriptors, live changes applied, others refused.

Through the standard parameter services (what ``ros2 param describe/set`` calls): a
live-applicable change takes effect on the running node (the default ramp of the next
speed command, read back from the probe data's own speed slope), a change that cannot
apply live is refused with its reason, and a value outside the declared range is refused
(and stops a node at start-up with a clear error).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"


def _result(nodes, future, what: str):
    nodes.wait(future.done, 30.0, what)
    return future.result()


def test_integrator_parameters_described_live_applied_others_refused(ros_node, tmp_path,
                                                                     node_processes):
    from rcl_interfaces.msg import ParameterType
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rotor_twin.nodes import common

    from rotor_twin_msgs.msg import ProbeBlock, SpeedCommand
    from rotor_twin_msgs.srv import SetSpeed

    nodes = node_processes
    blocks, commands = [], []
    ros_node.create_subscription(ProbeBlock, common.PROBES_TOPIC, blocks.append,
                                 common.PROBES_PUB_QOS)  # reliable, every block
    ros_node.create_subscription(SpeedCommand, common.SPEED_COMMAND_TOPIC, commands.append,
                                 common.LATCHED_SUB_QOS)
    log = tmp_path / "integrator.log"
    nodes.start("integrator", log, "mode:=fast", "max_real_time_factor:=2.0",
                "initial_speed_rad_s:=300.0", params_file=CONFIG)
    params = AsyncParameterClient(ros_node, "integrator")
    assert params.wait_for_services(timeout_sec=60.0), log.read_text()
    # its services answer once the node spins (after the model and the stepper are built)
    nodes.wait(lambda: len(blocks) > 20, 180.0, "first blocks")

    # descriptors: what, unit, range, read-only where a change cannot apply live
    names = ["rotor_file", "sample_rate_hz", "default_ramp_rad_s2", "initial_speed_rad_s",
             "faults_active"]
    desc = {d.name: d for d in _result(nodes, params.describe_parameters(names),
                                       "describe").descriptors}
    assert desc["rotor_file"].read_only and "restart" in desc["rotor_file"].additional_constraints
    assert "[Hz]" in desc["sample_rate_hz"].description
    assert desc["sample_rate_hz"].read_only
    assert desc["default_ramp_rad_s2"].floating_point_range[0].from_value > 0
    assert not desc["default_ramp_rad_s2"].read_only
    assert "[rad/s^2]" in desc["default_ramp_rad_s2"].description
    # "unset" is a parameter without a value, not a sentinel
    assert desc["faults_active"].type == ParameterType.PARAMETER_STRING_ARRAY
    unset = _result(nodes, params.get_parameters(["faults_active"]), "get").values
    assert all(v.type == ParameterType.PARAMETER_NOT_SET for v in unset)  # no value
    got = _result(nodes, params.get_parameters(["initial_speed_rad_s"]), "get").values
    assert got[0].double_value == 300.0

    # refused: cannot apply live (read-only, with the reason), out of range
    res = _result(nodes, params.set_parameters([Parameter("rotor_file", value="dual_rotor.yaml")]),
                  "set rotor_file").results[0]
    assert not res.successful and "read-only" in res.reason
    res = _result(nodes, params.set_parameters([Parameter("default_ramp_rad_s2", value=-5.0)]),
                  "set a negative ramp").results[0]
    assert not res.successful and res.reason
    res = _result(nodes, params.set_parameters([Parameter("block_size", value=7)]),
                  "set block_size").results[0]
    assert not res.successful and "read-only" in res.reason

    # applied live: the next speed command with ramp 0 uses the new default ramp
    res = _result(nodes, params.set_parameters([Parameter("default_ramp_rad_s2", value=160.0)]),
                  "set the default ramp").results[0]
    assert res.successful, res.reason
    client = ros_node.create_client(SetSpeed, common.SET_SPEED_SERVICE)
    assert client.wait_for_service(timeout_sec=30.0)
    answer = _result(nodes, client.call_async(SetSpeed.Request(target_rad_s=340.0,
                                                               source="test")), "set_speed")
    assert answer.accepted, answer.reason
    nodes.wait(lambda: blocks[-1].speed_rad_s[-1] == 340.0, 60.0, "speed at 340 rad/s")
    assert commands[-1].ramp_rad_s2 == 160.0 and commands[-1].source == "test"
    taken = list(blocks)  # (the spin thread keeps appending)
    t = np.concatenate([common.stamp_s(b.header.stamp)
                        + np.arange(b.samples_per_probe) / b.sample_rate_hz for b in taken])
    w = np.concatenate([np.asarray(b.speed_rad_s) for b in taken])
    ramp = (w > 300.0 + 1e-6) & (w < 340.0 - 1e-6)
    assert ramp.sum() > 500
    assert np.polyfit(t[ramp], w[ramp], 1)[0] == pytest.approx(160.0, rel=1e-3)
    # the value read back is the one applied
    got = _result(nodes, params.get_parameters(["default_ramp_rad_s2"]), "get").values
    assert got[0].double_value == 160.0


@pytest.mark.parametrize("override", ["n_modes:=0", "initial_speed_rad_s:=300"])
def test_a_bad_value_at_start_up_stops_the_node_with_a_clear_error(override, recorder_domain):
    # out of its range; an integer where a double is declared
    proc = subprocess.run(
        [sys.executable, "-m", "rotor_twin.nodes.integrator", "--ros-args",
         "--params-file", str(CONFIG), "-p", override],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    name = override.split(":=")[0]
    assert f"error: parameter {name}" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
