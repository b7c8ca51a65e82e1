"""The SteadyStatePrediction message of a dual-rotor harmonic-balance prediction: its
``harmonic_indices`` are (l1, l2) on the rotor speeds although the default solve runs on
the equivalent one-frequency set (base ω1/5), so the comparator's 1× lookup still works."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pytestmark = pytest.mark.ros


def test_dual_rotor_prediction_message_keeps_multi_frequency_indices(dual_rotor):
    from rclpy.clock import Clock
    from rclpy.serialization import deserialize_message, serialize_message
    from rotor_twin.nodes.comparator import measurement_planes, sync_prediction
    from rotor_twin.nodes.prediction import SteadyStatePredictor
    from rotor_twin.nodes.steady_state import SteadyState

    from rotor_twin_msgs.msg import SteadyStatePrediction

    pred = SteadyStatePredictor(dual_rotor, faults=["partial_rub"]).predict(100.0)
    node = SimpleNamespace(get_clock=Clock, predictor=SimpleNamespace(model=dual_rotor),
                           machine="dual_rotor")
    msg = deserialize_message(serialize_message(SteadyState.to_msg(node, pred)),
                              SteadyStatePrediction)
    assert msg.n_base_frequencies == 2 and len(msg.harmonic_indices) == 2 * 25
    idx = np.asarray(msg.harmonic_indices).reshape(-1, msg.n_base_frequencies)
    # frequency of harmonic h = Σ_b idx[h, b] · base_b with the bases the rotor speeds
    np.testing.assert_allclose(idx @ np.asarray(msg.speeds_rad_s),
                               msg.harmonic_frequencies_rad_s, atol=1e-9)
    plane = measurement_planes(dual_rotor)[0]  # node 4, probes at 0° and 90°
    sync = sync_prediction(msg, plane)
    h = [tuple(r) for r in idx].index((1, 0))  # ω1
    assert sync is not None and sync.speed_rad_s == pytest.approx(100.0)
    assert sync.x == pytest.approx(complex(pred.amplitudes[plane.channel_a, h]), rel=1e-12)
    assert sync.y == pytest.approx(complex(pred.amplitudes[plane.channel_b, h]), rel=1e-12)
