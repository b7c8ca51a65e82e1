"""The twin's integrator (Craig–Bampton + compiled Newmark) follows speed-dependent
bearings through a speed change: after a ramp, the steady orbit of a Jeffcott rotor on
speed-dependent supports is the closed form with the supports at the new speed (not at
the speed the run started at); the updates do not depend on how the samples are batched;
a speed outside a refusing table is refused as a command."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rotor_twin.io.rotor_file import parse_rotor_dict
from rotor_twin.model.assembly import build_model
from rotor_twin.model.bearings import FOLLOW_BAND
from rotor_twin.solvers.twin_simulation import TwinSimulation

E, NU, L, D = 2.0e11, 0.3, 1.0, 0.08
MD, ECC = 40.0, 1e-4
K0, C0, W0 = 2.0e6, 300.0, 400.0
FS = 10_000.0


def support(w):
    return K0 * (1.0 + w / W0), C0 * (1.0 + 0.5 * w / W0)


def jeffcott(table_speeds=None):
    """A 40 kg disk at midspan of a light, stiff shaft: the supports set the critical
    speed (358 rad/s with them at 300 rad/s, 411 at 640)."""
    if table_speeds is None:
        table_speeds = np.linspace(0.0, 1200.0, 13)
    k, c = support(table_speeds)
    table = {"speeds_rad_s": table_speeds.tolist(), "kxx": k.tolist(), "kyy": k.tolist(),
             "cxx": c.tolist(), "cyy": c.tolist(), "interpolation": "linear"}
    seg = {"length_m": L / 2, "od_m": D, "subdivide": 4}
    return build_model(parse_rotor_dict({
        "materials": {"m": {"youngs_modulus_pa": E, "density_kg_m3": 1.0, "poisson": NU}},
        "shafts": [{"material": "m", "segments": [seg, seg]}],
        "disks": [{"node": 2, "mass_kg": MD, "diametral_kg_m2": 0.2}],
        "bearings": [{"name": "a", "node": 1, "table": table},
                     {"name": "b", "node": 3, "table": table}],
        "unbalances": [{"node": 2, "mr_kg_m": MD * ECC}],
        "probes": [{"name": "x2", "node": 2}],
        "speed": {"max_rad_s": 1200.0, "default_rad_s": 300.0},
    }, "jeffcott"))


def closed_form(w):
    """Disk orbit (complex 1× amplitude of x) on supports k(Ω) + iΩc(Ω) in series with
    the simply supported Timoshenko shaft's midspan stiffness."""
    A, I = math.pi * D**2 / 4, math.pi * D**4 / 64  # noqa: E741
    kappa = 6 * (1 + NU) / (7 + 6 * NU)
    ks = 1.0 / (L**3 / (48 * E * I) + L / (4 * kappa * E / (2 * (1 + NU)) * A))
    k, c = support(w)
    Z = 1.0 / (1.0 / ks + 1.0 / (2.0 * (k + 1j * w * c)))
    return MD * ECC * w**2 / (Z - MD * w**2)


def one_x(blocks, w):
    """1× amplitude of the probe over the last whole periods (projection)."""
    t = np.concatenate([b.t0_s + np.arange(b.probes.shape[1]) / FS for b in blocks])
    x = np.concatenate([b.probes[0] for b in blocks])
    th = np.concatenate([b.shaft_angle_rad for b in blocks])
    n_per = int((t[-1] - t[0]) * w / (2 * math.pi))
    sel = th > th[-1] - 2 * math.pi * n_per
    return abs(2 * np.mean(x[sel] * np.exp(-1j * th[sel])))


def test_orbit_after_a_ramp_is_the_closed_form_at_the_new_speed():
    m = jeffcott()
    sim = TwinSimulation(m, initial_speed_rad_s=300.0, sample_rate_hz=FS)
    sim.step_blocks(1000, 2)
    assert sim.command_speed(500.0, 2000.0).accepted  # 0.1 s ramp
    sim.step_blocks(1000, 3)
    assert sim.speed_rad_s == 500.0
    assert sim.stepper.bearing_speed == 500.0  # taken where the ramp ended
    blocks = [sim.step_block(1000) for _ in range(12)]  # 1.2 s at 500 rad/s
    a = one_x(blocks, 500.0)
    assert a == pytest.approx(abs(closed_form(500.0)), rel=1e-2)
    # the supports frozen where the run began give a very different orbit
    assert abs(abs(_frozen(500.0, *support(300.0))) / a - 1) > 0.2


def _frozen(w, k, c):
    A, I = math.pi * D**2 / 4, math.pi * D**4 / 64  # noqa: E741
    kappa = 6 * (1 + NU) / (7 + 6 * NU)
    ks = 1.0 / (L**3 / (48 * E * I) + L / (4 * kappa * E / (2 * (1 + NU)) * A))
    Z = 1.0 / (1.0 / ks + 1.0 / (2.0 * (k + 1j * w * c)))
    return MD * ECC * w**2 / (Z - MD * w**2)


# the shaft is nearly massless (ρ = 1 kg/m³): its few retained modes are far above what
# the step resolves, harmless for average-acceleration Newmark (unconditionally stable)
@pytest.mark.filterwarnings("ignore::rotor_twin.errors.TimeStepWarning")
def test_simulate_follows_the_tables_through_a_ramp():
    from rotor_twin.solvers.time_response import simulate

    w = 500.0
    T = 2 * math.pi / w
    r = simulate(jeffcott(), 300.0, 0.1 + 200 * T, ramp_to=w, ramp_rate=2000.0, nodes=["2"],
                 n_modes=2, steps_per_rev=200)
    sel = r.t > r.t[-1] - 150 * T + 1e-12
    a = abs(2 * np.mean(r.outputs[sel, 0] * np.exp(-1j * r.theta[sel, 0])))
    assert a == pytest.approx(abs(closed_form(w)), rel=1e-2)
    assert abs(abs(_frozen(w, *support(300.0))) / a - 1) > 0.2


def test_bearing_updates_do_not_depend_on_how_the_samples_are_batched():
    m = jeffcott()
    runs = []
    for per_call in (1, 5):
        sim = TwinSimulation(m, initial_speed_rad_s=300.0, sample_rate_hz=FS)
        assert sim.command_speed(420.0, 600.0).accepted
        out = []
        for _ in range(10 // per_call):
            out += sim.step_blocks(200, per_call)
        runs.append((np.concatenate([b.probes for b in out], axis=1),
                     sim.stepper.bearing_speed))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1] != 300.0


def test_constant_speed_takes_the_bearings_once():
    sim = TwinSimulation(jeffcott(), initial_speed_rad_s=640.0, sample_rate_hz=FS)
    K = sim.stepper.integ.K
    sim.step_blocks(500, 2)
    assert sim.stepper.bearing_speed == 640.0 and sim.stepper.integ.K is K


def test_speed_outside_a_refusing_table_is_refused():
    m = jeffcott(np.linspace(200.0, 1200.0, 11))
    sim = TwinSimulation(m, initial_speed_rad_s=300.0, sample_rate_hz=FS)
    res = sim.command_speed(150.0)
    assert not res.accepted and "bearing 'a'" in res.reason and "200..1200" in res.reason
    assert sim.target_rad_s == 300.0
    with pytest.raises(ValueError, match="initial_speed_rad_s: .*outside its coefficient"):
        TwinSimulation(m, initial_speed_rad_s=100.0)


def test_follower_matrices_and_band():
    """On the identity basis the follower's matrices are the model rebuilt at that speed;
    updates come where the speed leaves the band or settles elsewhere."""
    from rotor_twin.model.bearings import SpeedFollower

    m = jeffcott()
    f = SpeedFollower(m.supports, np.eye(m.n_dof), m.K, m.C)
    for w in (120.0, 640.0):
        K, C = f.matrices(w)
        ref = m.at_speed(w)
        np.testing.assert_allclose(K, ref.K, rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(C, ref.C, rtol=1e-12, atol=1e-9)
    w = np.r_[np.linspace(400.0, 401.9, 20), np.linspace(402.1, 410.0, 5), [410.0, 410.0]]
    assert f.outside_band(w, 400.0, 400.0) == 20  # 402.1 > 400 (1 + FOLLOW_BAND)
    held = 410.0 * (1 - 0.8 * FOLLOW_BAND)  # within the band of 409 and 410
    assert f.outside_band(np.array([409.0, 410.0, 410.0]), held, 408.5) == 2  # settled
    assert f.outside_band(np.full(5, 410.0), 410.0, 410.0) == 5
    assert FOLLOW_BAND == 5e-3
