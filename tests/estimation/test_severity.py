"""Severity estimation on synthetic recordings: probe series made with fault parameters the
estimator is not told (it starts from the rotor file's values), measurement noise added;
the truth must lie inside the reported 95 % interval."""

from __future__ import annotations

import numpy as np
import pytest
from rotor_twin.estimation import estimate_fault, estimate_unbalance, order_vectors
from rotor_twin.faults.resolve import resolve_faults
from rotor_twin.io.rotor_file import load_model
from rotor_twin.paths import default_case
from rotor_twin.solvers.harmonic_balance.api import steady_state

SPR = 64  # samples per revolution


@pytest.fixture(scope="module")
def model():
    return load_model(default_case("two_span.yaml"))


def recording(model, fault, values, speeds, noise_m, seed, revs=60):
    """A probe series at constant speeds, held ``revs`` revolutions each: the HB periodic
    solution with ``values`` (the 'machine'), sampled, plus white noise."""
    rng = np.random.default_rng(seed)
    m2, objs = resolve_faults(model, [fault], {fault: values})
    nodes = np.array([p.node for p in m2.probes])
    ang = np.array([p.angle_rad for p in m2.probes])
    dofs = np.ravel(np.column_stack([4 * nodes, 4 * nodes + 1]))
    T, TH, W, D = [], [], [], []
    t0 = 0.0
    for w in speeds:
        sol = steady_state(m2, w, objs, harmonics=3, stability=False, use_cache=False)
        th = np.arange(revs * SPR) * 2 * np.pi / SPR
        t = th / w
        q, _ = sol.time_response(t, dofs)
        x = np.cos(ang)[None, :] * q[:, 0::2] + np.sin(ang)[None, :] * q[:, 1::2]
        T.append(t0 + t)
        TH.append(th)
        W.append(np.full(len(t), w))
        D.append(x.T + noise_m * rng.standard_normal(x.T.shape))
        t0 += t[-1] + 1.0 / w
    names = [p.name for p in m2.probes]
    return (np.concatenate(T), np.concatenate(TH), np.concatenate(W), np.hstack(D), names)


def test_order_vectors_of_a_known_signal():
    th = np.arange(40 * SPR) * 2 * np.pi / SPR
    w = np.full(len(th), 300.0)
    V = [2e-5 * np.exp(0.3j), 5e-6 * np.exp(-1j), 1e-6 * np.exp(2j), 3e-6]
    x = sum(np.real(v * np.exp(1j * k * th)) for v, k in zip(V, (1, 2, 3, 0.5), strict=True))
    ov = order_vectors(th / 300.0, th, w, x[None, :], ["p"], settle_revolutions=4)
    assert np.allclose(ov.vectors[0, 0], V, atol=1e-12)


@pytest.mark.parametrize(("seed", "truth"), [
    (1, {"clearance_m": 6.5e-5, "contact_stiffness_n_per_m": 1.6e9}),
    (2, {"clearance_m": 9.0e-5, "contact_stiffness_n_per_m": 6e8}),
])
def test_rub_estimate_holds_the_truth(model, seed, truth):
    speeds = [420.0, 460.0, 500.0]
    noise = 1e-6  # m, on every sample (about 1-2 % of the orbit)
    t, th, w, d, names = recording(model, "rub", {**truth, "friction": 0.15}, speeds, noise,
                                   seed)
    ov = order_vectors(t, th, w, d, names, orders=(1.0, 2.0, 3.0))
    est = estimate_fault(model, ov, "rub", fit=["clearance_m", "contact_stiffness_n_per_m"])
    for k, v in truth.items():
        p = est[k]
        print(f"{k}: truth {v:.4g}, estimate {p.value:.4g} [{p.low:.4g}, {p.high:.4g}]")
        assert p.contains(v), (k, v, p)
        assert p.high / p.low < 3.0  # an interval that says something


def test_unbalance_estimate_holds_the_truth(model):
    """1× recording from the unbalance response of a rotor whose unbalance differs from the
    file's (the estimator is told the planes only)."""
    from rotor_twin.analysis.balancing import model_influence

    planes = ["8", "24"]
    truth = np.array([7e-3 * np.exp(1j * np.radians(40)), 3e-2 * np.exp(1j * np.radians(-110))])
    speeds = np.array([300.0, 450.0])
    A = model_influence(model, planes, speeds)
    rng = np.random.default_rng(5)
    T, TH, W, D = [], [], [], []
    t0 = 0.0
    for s, sp in enumerate(speeds):
        th = np.arange(60 * SPR) * 2 * np.pi / SPR
        V = A[s] @ truth
        x = np.real(V[:, None] * np.exp(1j * th)[None, :]) + 5e-7 * rng.standard_normal(
            (len(V), len(th)))
        T.append(t0 + th / sp)
        TH.append(th)
        W.append(np.full(len(th), sp))
        D.append(x)
        t0 = T[-1][-1] + 1.0
    ov = order_vectors(np.concatenate(T), np.concatenate(TH), np.concatenate(W), np.hstack(D),
                       [p.name for p in model.probes], orders=(1.0,))
    est = estimate_unbalance(model, ov, planes)
    for k, node in enumerate(planes):
        mr, ph = est[f"mr_kg_m@{node}"], est[f"phase_deg@{node}"]
        print(f"plane {node}: m*r truth {abs(truth[k]):.4g}, estimate {mr.value:.4g} "
              f"[{mr.low:.4g}, {mr.high:.4g}]; phase truth "
              f"{np.degrees(np.angle(truth[k])):.1f}, estimate {ph.value:.1f} +- "
              f"{ph.high - ph.value:.2f} deg")
        assert mr.contains(abs(truth[k])), mr
        d = (np.degrees(np.angle(truth[k])) - ph.value + 180) % 360 - 180
        assert abs(d) <= ph.high - ph.value, (d, ph)


def test_crack_depth_estimate_holds_the_truth(model):
    speeds = [300.0, 380.0, 450.0]
    truth = 0.3
    t, th, w, d, names = recording(model, "crack", {"depth_ratio": truth}, speeds, 2e-7, 3)
    ov = order_vectors(t, th, w, d, names, orders=(1.0, 2.0, 3.0))
    est = estimate_fault(model, ov, "crack")
    p = est["depth_ratio"]
    print(f"depth_ratio: truth {truth}, estimate {p.value:.4f} [{p.low:.4f}, {p.high:.4f}]")
    assert p.contains(truth), p
    assert p.high - p.low < 0.1
