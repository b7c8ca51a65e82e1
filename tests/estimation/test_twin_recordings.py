"""Severity estimation on recordings of the time-domain twin: the integrator's Craig–Bampton
Newmark stepper with the fault injected with parameters the estimator is not told (it has
the rotor file, and starts from the file's values), white measurement noise on every sample.
The estimator's model (harmonic balance of the full FE model) is not the recording's: the
truth must lie inside the reported 95 % interval all the same, and the interval must be
narrow enough to say something."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from rotor_twin.estimation import estimate_fault, estimate_unbalance, order_vectors
from rotor_twin.estimation.recording import twin_recording
from rotor_twin.io.rotor_file import load_model, parse_rotor_dict, yaml_load
from rotor_twin.model.assembly import build_model
from rotor_twin.paths import default_case

NOISE_M = 1.0e-6


@pytest.fixture(scope="module")
def model():
    return load_model(default_case("two_span.yaml"))


def _orders(rec, orders):
    return order_vectors(rec.t, rec.shaft_angle_rad, rec.speed_rad_s, rec.data, rec.probes,
                         orders)


def _check(est, truth, start):
    for k, v in truth.items():
        p = est[k]
        print(f"{k}: truth {v:.4g}, file's {start[k]:.4g}, estimate {p.value:.4g} "
              f"[{p.low:.4g}, {p.high:.4g}] chi2/dof {est.chi2_reduced:.3g}")
        assert p.contains(v), (k, v, p)
        # it moved from where it started to the truth
        assert abs(p.value - v) < 0.2 * abs(start[k] - v), (k, p.value, v, start[k])


def test_rub_clearance_stiffness_friction_from_a_twin_recording(model):
    truth = {"clearance_m": 9.0e-5, "contact_stiffness_n_per_m": 6.0e8, "friction": 0.2}
    rec = twin_recording(model, (420.0, 460.0, 500.0), fault="rub", values=truth,
                         noise_m=NOISE_M, seed=11)
    est = estimate_fault(model, _orders(rec, (1.0, 2.0, 3.0)), "rub")
    start = dict(next(s for s in model.fault_specs if s.name == "rub").params)
    _check(est, truth, start)
    assert est["clearance_m"].high / est["clearance_m"].low < 1.2
    assert est["contact_stiffness_n_per_m"].high / est["contact_stiffness_n_per_m"].low < 1.5
    assert est["friction"].high - est["friction"].low < 0.05


def test_crack_depth_from_a_twin_recording(model):
    truth = {"depth_ratio": 0.25}
    rec = twin_recording(model, (300.0, 380.0, 450.0), fault="crack", values=truth,
                         noise_m=NOISE_M, seed=12)
    est = estimate_fault(model, _orders(rec, (1.0, 2.0, 3.0)), "crack")
    _check(est, truth, {"depth_ratio": 0.4})
    assert est["depth_ratio"].high - est["depth_ratio"].low < 0.1


def test_unbalance_from_a_twin_recording(model):
    """The machine's unbalance (two planes, m·r and phase) differs from the rotor file's."""
    truth = {"8": (1.0e-2, 120.0), "24": (2.5e-2, -40.0)}
    raw = copy.deepcopy(yaml_load(open(default_case("two_span.yaml")).read()))
    raw["unbalances"] = [{"node": int(n), "mr_kg_m": mr, "phase_deg": ph}
                         for n, (mr, ph) in truth.items()]
    machine = build_model(parse_rotor_dict(raw, "machine"))
    rec = twin_recording(machine, (300.0, 450.0), noise_m=NOISE_M, seed=13)
    est = estimate_unbalance(model, _orders(rec, (1.0,)), list(truth))
    for node, (mr, ph) in truth.items():
        m, p = est[f"mr_kg_m@{node}"], est[f"phase_deg@{node}"]
        d = (p.value - ph + 180.0) % 360.0 - 180.0
        print(f"plane {node}: m*r truth {mr:.4g}, estimate {m.value:.4g} [{m.low:.4g}, "
              f"{m.high:.4g}]; phase truth {ph:.1f}, estimate {p.value:.2f} "
              f"+- {p.high - p.value:.2f} deg")
        assert m.contains(mr), m
        assert abs(d) <= p.high - p.value, (d, p)
        assert (m.high - m.low) / mr < 0.1 and p.high - p.value < 3.0
    assert np.isfinite(est.chi2_reduced)
