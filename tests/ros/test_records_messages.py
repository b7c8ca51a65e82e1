"""Records cross the ROS edge and come back unchanged: FaultFlag <-> FaultReport and
Prediction <-> SteadyStatePrediction, through real CDR serialisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.ros


def _roundtrip(msg):
    from rclpy.serialization import deserialize_message, serialize_message

    return deserialize_message(serialize_message(msg), type(msg))


def test_fault_flag_survives_a_fault_report():
    from rotor_twin.nodes.messages import fault_flag_to_msg
    from rotor_twin.records import WARN, FaultFlag

    flag = FaultFlag("rub", "node 3", WARN, 0.83, "rub suspected", {"contact_fraction": "0.4"},
                     onset_s=1.25, active=True)
    msg = _roundtrip(fault_flag_to_msg(flag, 2.5, "m1"))
    # the frame id names the plane as a frame; the machine is a field of its own
    assert (msg.header.frame_id, msg.machine) == ("node_3", "m1")
    back = FaultFlag.from_msg(msg)
    assert (back.kind, back.plane, back.active) == ("rub", "node 3", True)
    assert back.confidence == flag.confidence
    assert back.onset_s == pytest.approx(1.25, abs=1e-9)
    assert back.stamp_s == pytest.approx(2.5, abs=1e-9)
    assert back.evidence == {"plane": "node 3", "contact_fraction": "0.4"}
    # the report does not carry the comparator's level and text
    assert back.level is None and back.message == ""


def test_prediction_survives_a_steady_state_prediction(two_span):
    from builtin_interfaces.msg import Time
    from rotor_twin.nodes.messages import prediction_to_msg
    from rotor_twin.nodes.prediction import linear_steady_state
    from rotor_twin.records import Prediction

    pred = linear_steady_state(two_span, 300.0, n_harmonics=3)
    msg = _roundtrip(prediction_to_msg(pred, Time(sec=4, nanosec=500_000_000), "two_span"))
    back = Prediction.from_msg(msg)
    assert back.speed_ref_rad_s == pred.speed_ref_rad_s
    assert back.probe_names == pred.probe_names
    for name in ("speeds_rad_s", "harmonic_frequencies_rad_s", "harmonic_indices",
                 "amplitudes", "orbit_x", "orbit_y"):
        np.testing.assert_array_equal(getattr(back, name), getattr(pred, name), err_msg=name)
    assert (back.stable, back.converged, back.message) == (pred.stable, pred.converged,
                                                          pred.message)
    assert back.solve_time_s == pred.solve_time_s
    assert back.stamp_s == 4.5 and math.isnan(pred.stamp_s)


def test_stability_is_explicit_unknown_stable_or_unstable(two_span):
    from dataclasses import replace

    from builtin_interfaces.msg import Time
    from rotor_twin.nodes.messages import prediction_to_msg
    from rotor_twin.nodes.prediction import linear_steady_state
    from rotor_twin.records import Prediction

    from rotor_twin_msgs.msg import SteadyStatePrediction as M

    pred = linear_steady_state(two_span, 300.0, n_harmonics=1)
    for stable, code in ((True, M.STABILITY_STABLE), (False, M.STABILITY_UNSTABLE),
                         (None, M.STABILITY_UNKNOWN)):
        msg = _roundtrip(prediction_to_msg(replace(pred, stable=stable), Time(), "m1"))
        assert msg.stability == code and msg.machine == "m1" and msg.header.frame_id == ""
        assert Prediction.from_msg(msg).stable is stable


def test_severity_survives_a_fault_report():
    from rotor_twin.nodes.messages import fault_flag_to_msg
    from rotor_twin.records import SEVERITY_ESTIMATED, SEVERITY_FAILED, WARN, FaultFlag, Severity

    from rotor_twin_msgs.msg import SeverityEstimate

    assert (SeverityEstimate.STATUS_NONE, SeverityEstimate.STATUS_ESTIMATED,
            SeverityEstimate.STATUS_FAILED) == (0, SEVERITY_ESTIMATED, SEVERITY_FAILED)
    sev = Severity(SEVERITY_ESTIMATED, "rub", ["clearance_m", "friction"], ["m", "1"],
                   [7.1e-5, 0.21], [6.2e-5, 0.15], [8.3e-5, 0.27], [450.0], 1.7,
                   "one steady speed: intervals wide")
    flag = FaultFlag("rub", "node 24", WARN, 0.9, "", {}, 1.0, severity=sev)
    back = FaultFlag.from_msg(_roundtrip(fault_flag_to_msg(flag, 2.0)))
    assert back.severity == sev
    assert back.severity.interval("friction") == (0.21, 0.15, 0.27)
    failed = Severity(SEVERITY_FAILED, "crack", reason="no steady speed")
    back = FaultFlag.from_msg(_roundtrip(fault_flag_to_msg(
        FaultFlag("crack", "element 21-22", WARN, 0.9, "", {}, 1.0, severity=failed), 2.0)))
    assert back.severity.status == SEVERITY_FAILED and back.severity.reason == "no steady speed"
    assert back.severity.names == [] and math.isnan(back.severity.chi2_reduced)
    # a flag without an estimate: STATUS_NONE on the wire, None back
    msg = _roundtrip(fault_flag_to_msg(FaultFlag("oil_whirl", "bearing b", WARN, 0.9, "", {},
                                                 1.0), 2.0))
    assert msg.severity.status == SeverityEstimate.STATUS_NONE
    assert FaultFlag.from_msg(msg).severity is None


OLD_FAULT_REPORT = """std_msgs/Header header
string KIND_RUB="rub"
string machine
string kind
float64 confidence
diagnostic_msgs/KeyValue[] evidence
builtin_interfaces/Time onset
bool active
"""


@pytest.mark.parametrize("hash_", ["", "RIHS01_" + "0" * 64])
def test_a_bag_recorded_before_the_severity_field_still_reads(tmp_path, hash_):
    """A FaultReport of the old definition (no ``severity``), with no type hash or an old
    one: the analysis decodes it by the bag's schema and the flag has no severity."""
    from mcap_ros2._dynamic import serialize_dynamic
    from rotor_twin.analysis.recording import load_recording
    from rotor_twin.io.bag_writer import BagWriter
    from rotor_twin.io.msgdef import DELIMITER, MessageDefinition, full_text

    type_name = "rotor_twin_msgs/msg/FaultReport"
    # the old root text, the installed dependencies (Header, Time, KeyValue), no
    # SeverityEstimate
    sections = full_text(type_name).split(DELIMITER)
    deps = [s for s in sections[1:] if "SeverityEstimate" not in s.splitlines()[0]]
    assert len(deps) == len(sections) - 2
    old = DELIMITER.join([OLD_FAULT_REPORT, *deps])
    encode = serialize_dynamic(type_name, old)[type_name]
    cdr = encode({"header": {"stamp": {"sec": 2, "nanosec": 500_000_000}, "frame_id": "node_24"},
                  "machine": "m", "kind": "rub", "confidence": 0.9,
                  "evidence": [{"key": "plane", "value": "node 24"}],
                  "onset": {"sec": 1, "nanosec": 0}, "active": True})
    bag = tmp_path / "old"
    with BagWriter(bag) as w:
        w.add_topic("/rotor/fault_reports", type_name, [{"reliability": "reliable"}],
                    definition=MessageDefinition(type_name, "ros2msg", old),
                    topic_type_hash=hash_)
        w.write("/rotor/fault_reports", cdr, 2_500_000_000)
    rec = load_recording(bag)
    (flag,) = rec.faults
    assert (flag.kind, flag.plane, flag.active, flag.confidence) == ("rub", "node 24", True, 0.9)
    assert flag.stamp_s == 2.5 and flag.severity is None
