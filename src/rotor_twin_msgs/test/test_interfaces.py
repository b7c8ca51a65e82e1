"""The generated interfaces of rotor_twin_msgs: importable, constants as declared, and
messages that survive CDR serialisation (run by `colcon test` through ament_cmake_pytest)."""

from rclpy.serialization import deserialize_message, serialize_message

from rotor_twin_msgs.msg import (
    FaultReport,
    HoldUntil,
    ProbeBlock,
    SeverityEstimate,
    SpeedCommand,
    SteadyStatePrediction,
)
from rotor_twin_msgs.srv import SetFault, SetSpeed


def test_enumerations_are_constants():
    assert (SetFault.Request.ACTION_INJECT, SetFault.Request.ACTION_CHANGE,
            SetFault.Request.ACTION_CLEAR) == (1, 2, 3)
    assert SetFault.Request.KIND_RUB == "rub"
    assert (SteadyStatePrediction.STABILITY_UNKNOWN, SteadyStatePrediction.STABILITY_STABLE,
            SteadyStatePrediction.STABILITY_UNSTABLE) == (0, 1, 2)
    assert SteadyStatePrediction().stability == SteadyStatePrediction.STABILITY_UNKNOWN
    assert FaultReport.KIND_OIL_WHIRL == "oil_whirl"
    assert (SeverityEstimate.STATUS_NONE, SeverityEstimate.STATUS_ESTIMATED,
            SeverityEstimate.STATUS_FAILED) == (0, 1, 2)
    assert FaultReport().severity.status == SeverityEstimate.STATUS_NONE


def test_stamped_messages_roundtrip():
    cmd = SpeedCommand(machine="m1", target_rad_s=450.0, ramp_rad_s2=50.0, source="test")
    cmd.header.stamp.sec = 3
    assert deserialize_message(serialize_message(cmd), SpeedCommand) == cmd
    hold = HoldUntil(sim_time_s=float("inf"))
    assert deserialize_message(serialize_message(hold), HoldUntil).sim_time_s == float("inf")
    block = ProbeBlock(machine="m1", probe_names=["a"], samples_per_probe=2, data=[1.0, 2.0])
    back = deserialize_message(serialize_message(block), ProbeBlock)
    assert back.machine == "m1" and list(back.data) == [1.0, 2.0]
    req = SetSpeed.Request(target_rad_s=1.0, source="me")
    assert deserialize_message(serialize_message(req), SetSpeed.Request) == req
