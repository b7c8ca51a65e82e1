"""Time-domain signatures of the crack and the oil film against independent
linear predictions (critical speed from the Campbell diagram; oil-whirl
threshold from the eigenvalues of the model with linearised film coefficients)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from rotor_twin.analysis.campbell import campbell
from rotor_twin.faults import build_faults
from rotor_twin.faults.oil_whirl import whirl_threshold
from rotor_twin.io.rotor_file import load_model
from rotor_twin.signals.order_tracking import (
    band_amplitude,
    full_spectrum,
    peak_order,
    track_orders,
    waterfall,
)
from rotor_twin.solvers.time_response import interface_deflection, simulate

SPR = 50
CONFIG = Path(__file__).resolve().parents[2] / "config"


def order_track(r, node, orders, n_revs, step_revs):
    x, y = r.orbit(node)
    return waterfall(np.vstack([x, y]), r.fs, shaft_angle_rad=r.theta[:, 0], t0=r.t[0],
                     n_revs=n_revs, step_revs=step_revs, orders=orders)


@pytest.fixture(scope="module")
def first_forward_critical(two_span):
    cr = campbell(two_span, np.linspace(0.0, 600.0, 13), n_modes=4)
    fwd = [c.speed_rad_s for c in cr.critical_speeds if c.whirl == "forward" and c.order == 1]
    return min(fwd)


def test_crack_2x_resonance_at_half_the_first_critical_in_a_run_up(two_span,
                                                                   first_forward_critical):
    """Breathing crack (element 21-22): in a slow run-up 150 -> 300 rad/s the 2x
    order at the cracked station peaks where 2 Omega meets the first forward mode;
    the healthy rotor has no 2x at all."""
    half = 0.5 * first_forward_critical
    kw = {"n_modes": 10, "nodes": [21], "ramp_to": 300.0, "ramp_rate": 50.0,
          "steps_per_rev": 64}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cracked = simulate(two_span, 150.0, 3.0, faults=["crack"], **kw)
        healthy = simulate(two_span, 150.0, 3.0, **kw)
    wf_c = order_track(cracked, "21", (1.0, 2.0), 8, 2)
    wf_h = order_track(healthy, "21", (1.0, 2.0), 8, 2)
    speed, a2, _ = wf_c.bode(2.0)
    k = int(np.argmax(a2))
    assert speed[k] == pytest.approx(half, rel=0.03), (speed[k], half)
    # a resonance, not a trend (broad: the first mode has ζ ≈ β0 ω/2 ≈ 0.2)
    assert 0.1 * speed.size < k < 0.9 * speed.size
    assert a2[0] < 0.5 * a2[k] and a2[-1] < 0.7 * a2[k]
    # healthy: the 2x order is leakage only (unbalance gives 1x)
    _, a2_h, _ = wf_h.bode(2.0)
    _, a1_h, _ = wf_h.bode(1.0)
    assert a2_h.max() < 2e-3 * a2[k]
    assert a2[k] > 0.02 * a1_h.max()  # the crack's 2x is a real signature


def journal_spectra(r, node, n_revs=32):
    """Hann full spectrum of the journal orbit per ``n_revs``-revolution window
    (rotor_twin.signals order tracking): (windows, orders, Z)."""
    x, y = r.orbit(node)
    win = track_orders(np.vstack([x, y]), r.fs, shaft_angle_rad=r.theta[:, 0], t0=r.t[0],
                       n_revs=n_revs, step_revs=n_revs)
    orders, Z = full_spectrum(win, hann=True)
    return win, orders, Z


def subsync(orders, Z, n_revs=32):
    """Sub-synchronous band amplitude (0.2-0.8x, both whirl directions) per window and
    the (order, amplitude) of the largest forward and backward lines."""
    band = band_amplitude(orders, Z, 0.2, 0.8, n_revs=n_revs)
    fwd = peak_order(orders, Z, (orders > 0.2) & (orders < 0.8))
    bwd = peak_order(orders, Z, (orders < -0.2) & (orders > -0.8))
    return band, fwd, bwd


def oil_setup(model):
    oil, = build_faults(model, ["oil_whirl"], overrides={"oil_whirl": {"active": True}})
    return oil, model.without_bearings([oil.replaces_bearing])


@pytest.fixture(scope="module")
def oil_threshold(two_span):
    """Onset speed of oil whirl from the linearised film coefficients and the rotor
    model's eigenvalues (independent of the time integration), and the whirl ratio there."""
    oil, lin = oil_setup(two_span)
    return whirl_threshold(lin, oil, 300.0, 1000.0)


@pytest.fixture(scope="module")
def quiet_two_span(tmp_path_factory):
    """The two-span rotor with 1 % of its unbalance: only a small-disturbance test
    of the linear threshold just below it (with the file's unbalance the 1x orbit at
    the film, ~20 µm, is as large as the static eccentricity, and at 0.9-0.95x the
    threshold the film answers it with a 1/2x subharmonic locked to the unbalance)."""
    data = yaml.safe_load((CONFIG / "two_span.yaml").read_text())
    for u in data["unbalances"]:
        u["mr_kg_m"] *= 0.01
    path = tmp_path_factory.mktemp("oil") / "two_span_quiet.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_model(path)


def run_oil(model, speed, duration, perturbation):
    """Newmark (CMS 10 modes, 50 steps/rev) from the static journal position, pushed
    by ``perturbation`` (fraction of the clearance) along x."""
    oil, lin = oil_setup(model)
    C = oil.values["clearance_m"]
    q0 = interface_deflection(lin, oil.dofs,
                              oil.static_position(speed) + np.array([perturbation * C, 0.0]))
    node = lin.node_labels[oil.dofs[0] // 4]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = simulate(model, speed, duration, faults=[oil], n_modes=10, nodes=[node],
                     steps_per_rev=SPR, initial_displacement=q0)
    return r, node, C


def test_oil_whirl_threshold_in_the_speed_range(two_span, oil_threshold):
    th, ratio = oil_threshold
    assert 0.0 < th < two_span.max_speed_rad_s
    assert 0.42 < ratio < 0.5  # the right rotor's first mode on the softened support


@pytest.mark.parametrize("factor,quiet", [(0.8, False), (0.95, True)])
def test_oil_film_below_threshold_subsynchronous_decays(two_span, quiet_two_span,
                                                        oil_threshold, factor, quiet):
    """Below the linear threshold a 3 % clearance kick of the journal dies out: with the
    file's unbalance at 0.8x threshold, with 1 % of it just below (0.95x)."""
    r, node, C = run_oil(quiet_two_span if quiet else two_span, factor * oil_threshold[0],
                         2.0, 0.03)
    _, orders, Z = journal_spectra(r, node)
    band, _, _ = subsync(orders, Z)
    assert band[0] > 0.002 * C  # the kick is seen in the first window
    assert band[-1] < 0.02 * band[0]


@pytest.mark.parametrize("factor", [1.05, 1.1, 1.2])
def test_oil_whirl_limit_cycle_above_threshold(two_span, oil_threshold, factor):
    """Above the threshold, with the rotor file's unbalance, the kick grows into a
    steady forward sub-synchronous whirl (a limit cycle) at 0.42-0.48x running speed
    that stays inside the clearance."""
    r, node, C = run_oil(two_span, factor * oil_threshold[0], 3.0, 0.03)
    win, orders, Z = journal_spectra(r, node)
    band, fwd, bwd = subsync(orders, Z)
    assert band[-1] > 10 * 0.03 * C  # grew far beyond the kick ...
    # ... and settled (with the unbalance the whirl and the 1x make a quasi-periodic
    # motion: the whirl amplitude beats by a few per cent window to window)
    tail = band[-4:]
    assert np.ptp(tail) < 0.15 * tail.mean()
    order = fwd[-4:, 0].mean()
    assert 0.42 <= order <= 0.48, order
    assert np.ptp(fwd[-4:, 0]) < 0.01  # a steady frequency
    assert np.all(bwd[-4:, 1] < 0.1 * fwd[-4:, 1])  # forward whirl
    x, y = r.orbit(node)
    last = r.t >= win.t_start[-1]
    eps = np.hypot(x[last], y[last]).max() / C
    assert 0.5 < eps < 0.95
