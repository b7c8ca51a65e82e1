"""Severity of a raised flag, estimated by the comparator from its own windows.

The twin's stepper (Craig–Bampton + Newmark, as the integrator) runs the rotor file's rub
injected with a clearance, contact stiffness and friction the comparator is not told (it
has the rotor file's); probe noise; the order tracker; the comparator. Independent
expectation: the injected values must lie inside the reported 95 % intervals (the
estimator's model, harmonic balance of the full FE model, is not the recording's), and a
location with no rotor-file fault to fit must fail with a reason rather than invent one."""

from __future__ import annotations

import numpy as np
import pytest
from rotor_twin.diagnosis.candidates import measurement_planes
from rotor_twin.diagnosis.comparator import Comparator
from rotor_twin.diagnosis.severity import SeverityEstimator
from rotor_twin.diagnosis.tracker import OrderTracker
from rotor_twin.estimation.flag_severity import fit_severity
from rotor_twin.io.rotor_file import load_model
from rotor_twin.paths import default_case
from rotor_twin.records import SEVERITY_ESTIMATED, SEVERITY_FAILED, FaultFlag
from rotor_twin.solvers.twin_simulation import TwinSimulation

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

NOISE_M = 0.5e-6
TRUTH = {"clearance_m": 7.0e-5, "contact_stiffness_n_per_m": 6.0e8, "friction": 0.2}


def _run(model, speed, values, t_inject, duration, seed=5, fault="rub"):
    """Stepper → noise → tracker → comparator; (comparator, flags, due requests)."""
    sim = TwinSimulation(model, n_modes=20, sample_rate_hz=10_000.0,
                         initial_speed_rad_s=speed)
    planes = measurement_planes(model)
    tracker = OrderTracker(planes, n_revs=32, step_revs=16)
    comp = Comparator(model, planes, severity_fit=fit_severity)
    rng = np.random.default_rng(seed)
    flags, requested, due = [], [], []
    injected = False
    while sim.time_s < duration:
        if not injected and sim.time_s >= t_inject - 1e-9:
            r = sim.command_fault(fault, "", "inject", {k: repr(v) for k, v in values.items()})
            assert r.accepted, r.reason
            injected = True
        b = sim.step_block(1000)
        assert b is not None, sim.last_failure
        t = b.t0_s + np.arange(b.probes.shape[1]) / b.sample_rate_hz
        noisy = b.probes + rng.normal(0.0, NOISE_M, b.probes.shape)
        for f in tracker.push(t, noisy, shaft_angle_rad=b.shaft_angle_rad):
            flags += comp.update(f)
            requested += comp.severity_requested
            due += comp.severity_due
        if due:
            break
    return comp, flags, requested, due


def test_raised_crack_flag_carries_a_severity_whose_interval_holds_the_truth():
    """The rotor file's crack (element 21-22, a/D 0.4 in the file) injected at a/D 0.3, at
    one steady speed: its 2×/3× fix the depth."""
    model = load_model(default_case("two_span.yaml"))
    truth = 0.3
    comp, flags, requested, due = _run(model, 380.0, {"depth_ratio": truth}, 1.0, 6.0,
                                       fault="crack")
    crack = [f for f in flags if f.kind == "crack" and f.active]
    assert crack and crack[0].plane == "element 21-22", [(f.kind, f.plane) for f in flags]
    assert [r.flag.kind for r in requested] == ["crack"] and due == requested
    req = due[0]
    assert req.fault == "crack" and req.reason == ""
    assert all(w[0].t_start_s >= crack[0].onset_s for w in req.windows)
    sev = req.run()
    assert sev.status == SEVERITY_ESTIMATED, sev.reason
    assert sev.names == ["depth_ratio"] and sev.units == ["1"]
    assert sev.speeds_rad_s == pytest.approx([380.0], rel=1e-3)
    value, low, high = sev.interval("depth_ratio")
    print(f"depth_ratio: truth {truth}, file's 0.4, estimate {value:.4g} [{low:.4g}, "
          f"{high:.4g}] chi2/dof {sev.chi2_reduced:.3g}")
    assert low <= truth <= high
    assert high - low < 0.1 and abs(value - truth) < 0.2 * abs(0.4 - truth)
    assert "not constrained" not in sev.reason


def test_raised_rub_flag_at_one_speed_reports_honest_intervals():
    """At one steady speed the full annular rub's orbit is a synchronous circle: its 1×
    fixes two combinations of clearance, contact stiffness and friction, not three. The
    estimate must not claim more (a pseudo-inverse covariance once gave the clearance ±1 %,
    10 % off the truth): the truth inside every interval, the unconstrained parameters
    named — and the fitted values and the truth predict the same 1×, so the wide interval
    is the physics, not the fit."""
    from rotor_twin.estimation.severity import predict_orders

    model = load_model(default_case("two_span.yaml"))
    comp, flags, requested, due = _run(model, 450.0, TRUTH, 1.0, 6.0)
    rub = [f for f in flags if f.kind == "rub" and f.active]
    assert rub and rub[0].plane == "node 24", [(f.kind, f.plane) for f in flags]
    assert [r.flag.kind for r in requested] == ["rub"] and due == requested
    req = due[0]
    assert req.fault == "rub" and req.reason == ""
    sev = req.run()
    assert sev.status == SEVERITY_ESTIMATED, sev.reason
    assert sev.names == list(TRUTH) and sev.units == ["m", "N/m", "1"]
    for name, truth in TRUTH.items():
        value, low, high = sev.interval(name)
        print(f"{name}: truth {truth:.4g}, estimate {value:.4g} [{low:.4g}, {high:.4g}]")
        assert low <= truth <= high, (name, truth, value, low, high)
    assert "clearance and contact stiffness are not separable" in sev.reason
    assert "clearance_m" in sev.reason.split("not separable")[1]
    fitted = dict(zip(sev.names, sev.values, strict=True))
    probes = [p[0] for p in req.probes]
    a, b = (predict_orders(model, "rub", v, np.array([450.0]), probes, np.array([1.0]))
            for v in (fitted, TRUTH))
    assert np.abs(a - b).max() < 0.01 * np.abs(b).max()
    assert abs(fitted["clearance_m"] - TRUTH["clearance_m"]) > 0.05 * TRUTH["clearance_m"]


def test_a_flag_at_a_location_without_a_rotor_file_fault_fails_with_the_reason():
    model = load_model(default_case("two_span.yaml"))
    est = SeverityEstimator(model, measurement_planes(model), fit_severity)
    flag = FaultFlag("crack", "element 3-4", 1, 0.9, "", {}, 1.0)
    req = est.request(flag, 1.5)
    assert req is not None and req.fault == ""
    sev = req.run()
    assert sev.status == SEVERITY_FAILED and "element 3-4" in sev.reason
    # oil whirl has no estimator: no request at all
    assert est.request(FaultFlag("oil_whirl", "bearing x", 1, 0.9, "", {}, 1.0), 1.5) is None
