"""Comparator on synthetic probe streams with known signatures (toy one-mode rotor)."""

import numpy as np
import pytest
from rotor_twin.diagnosis.comparator import ERROR, OK, WARN, Comparator, ComparatorConfig
from synthetic import (
    WN,
    clip_radius,
    healthy_1x,
    healthy_orbit,
    prediction_for,
    probe_stream,
    run_comparator,
    speed_profile,
)

FS = 5000.0


def _active_kinds(updates, after_s=-np.inf):
    return {fl.kind for f, fls in updates if f.t_start_s >= after_s for fl in fls if fl.active}


def _first_onset(updates, kind):
    for f, fls in updates:
        for fl in fls:
            if fl.kind == kind and fl.active:
                return f.t_end_s, fl
    return None, None


def _record(duration, segments, fault=None, t_on=None):
    t = np.arange(int(duration * FS)) / FS
    w, theta = speed_profile(t, segments)
    z = healthy_orbit(t, w, theta)
    if fault is not None:
        z = np.where(t >= t_on, fault(t, w, theta, z), z)
    return t, w, theta, probe_stream(t, z)


def test_healthy_with_speed_changes_raises_nothing():
    t, _w, theta, s = _record(9.0, [(0, 380.0), (2.5, 450.0), (5.5, 410.0)])
    comp = Comparator(ComparatorConfig(natural_frequencies_rad_s=(WN,)))
    feats, updates = run_comparator(t, s, theta, comp, clearance_m=150e-6)
    assert len(feats) > 30
    assert _active_kinds(updates) == set()
    assert comp.status().level == OK
    # the transient after each change is there (free whirl at ωn beside 1×): scored
    # without the settling rule, some windows would flag
    raw = Comparator(ComparatorConfig(natural_frequencies_rad_s=(WN,)))
    scores = [raw.score(f, prediction_for(f.speed_rad_s))[0] for f in feats]
    assert max(max(sc.values()) for sc in scores) > 0.5


def test_settling_after_speed_change_then_compares():
    t, _w, theta, s = _record(5.0, [(0, 400.0), (1.5, 450.0)])
    comp = Comparator(ComparatorConfig(settle_time_s=0.8, settle_revs=32))
    feats, _updates = run_comparator(t, s, theta, comp)
    settled = []
    # replay to read the settled state per window
    comp = Comparator(ComparatorConfig(settle_time_s=0.8, settle_revs=32))
    for f in feats:
        comp.update(f, None)
        settled.append((f.t_start_s, f.speed_rad_s, comp.settled))
    ramp_end = 1.5 + 0.3
    for t0, _, ok in settled:
        if ramp_end - 0.5 < t0 < ramp_end + 0.8 - 1e-6:
            assert not ok, f"window at {t0:.2f} s should still be settling"
        if t0 > ramp_end + 0.8 + 0.5:
            assert ok


def rub_fault(t, w, theta, z):
    # a static offset pushes the orbit against a 150 µm clearance, which it cannot pass
    return clip_radius(z * 1.6 + 80e-6, 100e-6)


def crack_fault(t, w, theta, z):
    h = healthy_1x(w)
    return 0.93 * z + 0.18 * np.abs(h) * np.exp(2j * theta + 0.4j) + 0.02 * np.abs(h) * np.exp(
        3j * theta)


def whirl_fault(t, w, theta, z):
    return z + 0.4 * np.abs(healthy_1x(w)) * np.exp(1j * 0.45 * theta)


def whip_fault(t, w, theta, z):
    # locked at the natural frequency ωn = 429 rad/s with the shaft at 1000 rad/s
    return z + 0.6 * np.abs(healthy_1x(w)) * np.exp(1j * WN * t)


@pytest.mark.parametrize("kind,fault,speed,clearance", [
    ("rub", rub_fault, 450.0, 100e-6),
    ("rub", rub_fault, 450.0, None),  # no clearance known: flattened orbit, harmonics
    ("crack", crack_fault, 450.0, 150e-6),
    ("oil_whirl", whirl_fault, 450.0, 150e-6),
    ("oil_whip", whip_fault, 1000.0, None),
])
def test_fault_flagged_quickly_without_cross_flags(kind, fault, speed, clearance):
    t_on = 2.0
    t, _w, theta, s = _record(5.0, [(0, speed)], fault, t_on)
    cfg = ComparatorConfig(natural_frequencies_rad_s=(WN, 1180.0),
                           critical_speeds_rad_s=(WN,))
    comp = Comparator(cfg)
    _, updates = run_comparator(t, s, theta, comp, clearance_m=clearance)
    assert _active_kinds(updates, after_s=-1) == {kind}, [
        (round(f.t_start_s, 2), comp.last_scores) for f, _ in updates[-1:]]
    t_flag, flag = _first_onset(updates, kind)
    assert t_flag - t_on < 2.0, f"{kind} flagged {t_flag - t_on:.2f} s after onset"
    # the onset is the start of the first window that showed it
    assert t_on - 1.0 <= flag.onset_s <= t_flag
    assert 0.5 <= flag.confidence <= 1.0
    assert flag.level in (WARN, ERROR)
    assert flag.evidence and all(isinstance(v, str) for v in flag.evidence.values())
    assert comp.status().level == flag.level


def test_rub_evidence_names_features_and_expected_1x():
    t, _w, theta, s = _record(4.0, [(0, 450.0)], rub_fault, 1.0)
    comp = Comparator()
    _, updates = run_comparator(t, s, theta, comp, clearance_m=100e-6)
    _, flag = _first_onset(updates, "rub")
    ev = flag.evidence
    assert "contact_fraction" in ev and "1x_deviation" in ev and "1x_expected_x" in ev


def test_flag_clears_with_hysteresis_when_signature_goes():
    t = np.arange(int(7.0 * FS)) / FS
    w, theta = speed_profile(t, [(0, 450.0)])
    z = healthy_orbit(t, w, theta)
    on = (t >= 1.5) & (t < 4.0)
    z = np.where(on, whirl_fault(t, w, theta, z), z)
    comp = Comparator(ComparatorConfig(clear_windows=3))
    _, updates = run_comparator(t, probe_stream(t, z), theta, comp)
    cleared = [(f, fl) for f, fls in updates for fl in fls if not fl.active]
    assert len(cleared) == 1
    f_clear, fl = cleared[0]
    assert fl.kind == "oil_whirl" and fl.level == OK
    # cleared after the fault stopped, but only once three clean windows passed
    assert f_clear.t_start_s >= 4.0
    n_clean_before = sum(1 for f, _ in updates if 4.0 <= f.t_start_s <= f_clear.t_start_s)
    assert n_clean_before >= 3
    assert comp.flags == [] and comp.status().level == OK


def test_whip_recognised_by_frequency_lock_without_known_natural_frequency():
    # the line stays at 180 rad/s as the speed goes 420 → 470 rad/s: locked, not tracking
    t = np.arange(int(8.0 * FS)) / FS
    w, theta = speed_profile(t, [(0, 420.0), (4.0, 470.0)])
    z = healthy_orbit(t, w, theta) + 15e-6 * np.exp(1j * 180.0 * t)
    comp = Comparator(ComparatorConfig())
    _, updates = run_comparator(t, probe_stream(t, z), theta, comp)
    assert "oil_whip" in _active_kinds(updates, after_s=4.5)
    assert "oil_whip" not in _active_kinds([u for u in updates if u[0].t_end_s < 4.0])


def test_sync_change_without_fault_signature():
    # a changed unbalance: the 1× grows 40 % and turns 30°, nothing else
    t, _w, theta, s = _record(4.0, [(0, 450.0)], lambda t, w, th, z: z * 1.4 * np.exp(0.5j), 1.0)
    comp = Comparator()
    _, updates = run_comparator(t, s, theta, comp)
    assert _active_kinds(updates) == {"sync_change"}
    # without a prediction there is nothing to compare the 1× with
    comp = Comparator()
    _, updates = run_comparator(t, s, theta, comp, predict=None)
    assert _active_kinds(updates) == set()


@pytest.mark.parametrize("speeds", [[(0, 450.0)], [(0, 420.0), (2.0, 450.0)]])
def test_orbit_over_clearance_matching_prediction_is_not_a_rub(speeds):
    # the healthy model has no seal: a healthy orbit larger than the clearance, 1× equal to
    # the prediction and no rub harmonics, is not a rub (the former false flag)
    t, _w, theta, s = _record(5.0, speeds)
    r_healthy = float(np.abs(healthy_1x(450.0)))
    comp = Comparator()
    feats, updates = run_comparator(t, s, theta, comp, clearance_m=0.7 * r_healthy)
    late = [f for f in feats if f.t_start_s > 3.0]
    assert late and min(f.contact_fraction for f in late) > 0.9  # really over the clearance
    assert _active_kinds(updates) == set()
    assert comp.last_scores["rub"] < 0.1
    assert "not a rub" in comp.last_evidence["rub"]["rub_rule"]


def test_orbit_over_clearance_with_1x_departure_is_a_rub():
    # the same plane and clearance; now the contact holds the orbit at 0.9 of the healthy
    # radius and shifts its phase by 20°: contact plus a departure from the prediction
    r_healthy = float(np.abs(healthy_1x(450.0)))
    t, _w, theta, s = _record(5.0, [(0, 450.0)],
                              lambda t, w, th, z: 0.8 * z * np.exp(0.35j), 2.0)
    comp = Comparator()
    _, updates = run_comparator(t, s, theta, comp, clearance_m=0.7 * r_healthy)
    assert _active_kinds(updates) == {"rub"}
    t_flag, flag = _first_onset(updates, "rub")
    assert t_flag - 2.0 < 2.0
    assert "1x_deviation" in flag.evidence and "contact_fraction" in flag.evidence
    # below the clearance the same 1× change is not a rub but a 1× change
    comp = Comparator()
    _, updates = run_comparator(t, s, theta, comp, clearance_m=2.0 * r_healthy)
    assert _active_kinds(updates) == {"sync_change"}
