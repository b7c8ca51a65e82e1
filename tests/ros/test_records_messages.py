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
