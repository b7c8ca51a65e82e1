"""The comparator's healthy reference and fault signatures against independent solutions:
direct solves of the linear model, order tracking of a synthesised ramp, the library's
harmonic balance."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rotor_twin.diagnosis.candidates import candidates_from_model
from rotor_twin.diagnosis.features import extract_features
from rotor_twin.diagnosis.reference import HealthyReference, to_circles
from rotor_twin.diagnosis.residuals import window_residual
from rotor_twin.diagnosis.signatures import CRACK_ORDERS, SignatureBank, crack_depth_from_scale
from rotor_twin.io.rotor_file import load_model

CONFIG = Path(__file__).resolve().parents[2] / "config"


@pytest.fixture(scope="module")
def model():
    return load_model(CONFIG / "two_span.yaml")


@pytest.fixture(scope="module")
def reference(model):
    return HealthyReference(model, [model.node_index(24), model.node_index(8)])


def direct(model, speed, rotor=0):
    r = model.speed_ratios[rotor]
    w = r * speed
    Z = model.K - w * w * model.M + 1j * w * model.damping_with_gyroscopic(speed)
    return np.linalg.solve(Z, w * w * model.unbalance_vectors()[rotor])


@pytest.mark.parametrize("speed", [37.0, 214.5, 429.0, 450.0, 551.0, 999.0])
def test_pole_residue_unbalance_response_is_the_direct_solve(model, reference, speed):
    X = direct(model, speed)
    got = reference.unbalance_response(speed)[0, 0]
    assert np.max(np.abs(got - X[reference.rows])) < 1e-6 * np.max(np.abs(X[reference.rows]))


def test_dual_rotor_lines_at_each_rotors_order():
    m = load_model(CONFIG / "dual_rotor.yaml")
    ref = HealthyReference(m, [m.node_index(4)])
    assert ref.rotor_orders == pytest.approx(list(m.speed_ratios))
    got = ref.unbalance_response(300.0)[0]
    for j in range(m.n_rotors):
        X = direct(m, 300.0, j)
        # (the dual rotor's companion pencil is less well conditioned: 1e-5 relative)
        assert np.max(np.abs(got[j] - X[ref.rows])) < 1e-4 * np.max(np.abs(X[ref.rows]))


def test_receptance_rows_are_the_inverse_dynamic_stiffness(model, reference):
    speed, order = 450.0, 2.0
    w = order * speed
    Z = (model.K - w * w * model.M
         + 1j * w * (model.C + model.gyroscopic(speed)))
    H = reference.receptance(speed, order)
    np.testing.assert_allclose(H @ Z, np.eye(model.n_dof)[reference.rows], atol=1e-9)


def test_ramp_leakage_is_predicted(model, reference):
    """A run-up through the first critical at 200 rad/s², synthesised from direct solves at
    every sample's speed (quasi-steady 1× only): the tracked windows leak 1× into ½× and
    2×; the residual against the reference's window spectrum leaves a small part of it."""
    fs = 5000.0
    t = np.arange(int(2.0 * fs)) / fs
    w = 350.0 + 200.0 * t
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) / fs)])
    grid = np.linspace(w[0], w[-1], 801)
    X = np.array([direct(model, s)[reference.rows[:2]] for s in grid])
    xs = np.interp(w, grid, X[:, 0].real) + 1j * np.interp(w, grid, X[:, 0].imag)
    ys = np.interp(w, grid, X[:, 1].real) + 1j * np.interp(w, grid, X[:, 1].imag)
    x = np.real(xs * np.exp(1j * theta))
    y = np.real(ys * np.exp(1j * theta))
    feats = extract_features(x, y, fs, shaft_angle_rad=theta, n_revs=32, step_revs=16)
    ref1 = HealthyReference(model, [model.node_index(24)])
    orders = (0.5, 1.0, 2.0, 3.0)
    leak, left = [], []
    for f in feats:
        res = window_residual([f], ref1, orders, 0.0)
        leak.append(np.abs(res.measured[[0, 2]]).max())
        left.append(np.abs(res.raw[[0, 2]]).max())
        # 1× itself: the window average of the quasi-steady response
        assert np.max(np.abs(res.raw[1])) < 0.02 * np.max(np.abs(res.measured[1]))
    assert max(leak) > 0.2e-6  # the leakage is there ...
    assert max(left) < 0.1 * max(leak)  # ... and predicted


def test_first_order_crack_signature_is_harmonic_balance_at_small_depth(model, reference):
    """The bank's crack columns (first order about the healthy solution, reference depth)
    against the library's harmonic balance with a shallow crack (a/D 0.05, scaled)."""
    from rotor_twin.faults import registry
    from rotor_twin.faults.crack import stiffness_reduction
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    cands = candidates_from_model(model, film_thresholds=False)
    bank = SignatureBank(model, reference, cands, (1.0, 2.0, 3.0))
    i = [c.label for c in cands.cracks].index("element 21-22")
    speed, depth, off = 300.0, 0.05, 40.0
    sig = bank.at(speed)
    crack = registry.make_fault(model, "c", "crack", {"nodes": [21, 22], "depth_ratio": depth,
                                                      "angle_offset_deg": off})
    sol = steady_state(model, speed, faults=[crack], harmonics=4, stability=False)
    circ = to_circles(sol.harmonics()[:, reference.rows])
    beta = np.array(stiffness_reduction(depth))
    phi = np.radians(off)
    for j, k in enumerate(CRACK_ORDERS[:2]):
        kk = int(k)
        pred = beta @ (np.exp(1j * (kk - 1) * phi) * sig.crack_a[i, :, j]
                       + np.exp(1j * (kk + 1) * phi) * sig.crack_b[i, :, j])
        hb = circ[kk] - (to_circles(reference.sync_xy(speed)) if kk == 1 else 0)
        assert np.linalg.norm(pred - hb) < 0.08 * np.linalg.norm(hb), k
    # and the depth its loss says
    assert crack_depth_from_scale(beta[0]) == pytest.approx(depth, abs=1e-3)


def test_candidates_from_the_rotor_file(model):
    c = candidates_from_model(model)
    # the rub fault's plane (node 24, 80 µm) and the seal of diagnosis.clearances (node 8)
    assert [(r.label, r.clearance_m) for r in c.rubs] == [("node 8", 60e-6), ("node 24", 80e-6)]
    labels = [x.label for x in c.cracks]
    assert "element 21-22" in labels and "element 16-17" not in labels  # hollow coupling
    assert len(labels) == len(model.elements) - 1
    film, = c.films
    assert film.label == "bearing right_outboard"
    assert film.threshold_rad_s == pytest.approx(707.4, abs=1.0)
    assert film.whirl_ratio == pytest.approx(0.47, abs=0.01)


def test_bearing_table_reference_is_the_rotor_rebuilt_at_each_speed():
    # a table bearing has no constant pencil: the reference solves at each speed; the
    # expectation is the rotor typed in with the coefficients interpolated independently
    import sys

    from rotor_twin.io.rotor_file import parse_rotor_dict
    from rotor_twin.model.assembly import build_model

    sys.path.insert(0, str(Path(__file__).parents[1] / "analysis"))
    from test_speed_dependent import rebuilt_at, table_case

    m = build_model(parse_rotor_dict(table_case(), "table"))
    planes = [m.node_index(24), m.node_index(8)]
    ref = HealthyReference(m, planes)
    for s in (260.0, 515.0):
        exact = HealthyReference(rebuilt_at(s), planes).sync_xy(s)
        got = ref.sync_xy(s)
        # (the pencil of the rebuilt rotor is exact to ~1e-7: pole-residue round-off)
        assert np.allclose(got, exact, rtol=1e-6, atol=1e-6 * np.abs(exact).max())
        H = ref.receptance(s, 2.0)
        He = HealthyReference(rebuilt_at(s), planes).receptance(s, 2.0)
        assert np.allclose(H, He, rtol=1e-8, atol=1e-9 * np.abs(He).max())
