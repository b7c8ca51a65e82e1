"""The model-based comparator on generated cases it was not tuned on: the twin's own stepper
(Craig–Bampton, as the integrator), probe noise, order tracking, the comparator — through
the study's generator (scripts/diagnosis_study.py), CI-sized.

Independent expectations: the injected fault (kind, place, time) and, for oil whirl, the
linearised film's threshold."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("diagnosis_study",
                                               ROOT / "scripts" / "diagnosis_study.py")
study = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("diagnosis_study", study)
_spec.loader.exec_module(study)

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def run(case):
    return study.score(study.run_case(case))


def crack_case(nodes, depth, speed, offset_deg, t_inj=1.5):
    a, b = nodes
    spec = {"kind": "crack", "nodes": [a, b], "depth_ratio": depth,
            "angle_offset_deg": offset_deg, "active": False}
    return study.Case(f"crack {a}-{b} {depth} {speed}", "crack", "", "crack",
                      f"element {a}-{b}", speed,
                      [(t_inj, "inject", "c"), (t_inj + 2.5, "clear", "c")], t_inj,
                      t_inj + 2.5, t_inj + 5.0, faults={"c": spec}, seed=7)


def test_crack_at_another_element_and_speed_is_flagged_and_located():
    # not the default scenario's crack (element 21-22 at half the first critical): a
    # shallower crack at element 23-24 just above the first critical, where its 2× is only
    # about 1 % of the 1×
    s = run(crack_case((23, 24), 0.25, 450.0, 70.0))
    assert s["detected"] and s["delay_s"] < 2.0, s["all_flags"]
    assert s["location_near"], s["first_kind_location"]
    assert s["wrong_kinds"] == [] and s["false_before"] == 0
    assert s["still_active"] == [] and s["flags_after_clear"] == 0


def test_deeper_crack_below_half_critical_is_flagged():
    # the "deeper crack missed where a shallower one is found" (150 rad/s)
    s = run(crack_case((21, 22), 0.5, 150.0, 200.0, t_inj=2.5))
    assert s["detected"] and s["delay_s"] < 2.5, s["all_flags"]
    assert s["location_near"] and s["wrong_kinds"] == []


def test_rub_report_carries_evidence_levels_and_clears_once():
    # the rotor file's own rub (node 24, 80 µm, 1e9 N/m) at 450 rad/s, then cleared
    model = study._load()
    kept: list = []
    study.simulate(model, 450.0, [(1.0, "inject", "rub"), (3.0, "clear", "rub")], 5.5, 1,
                   keep=kept)
    comp, flags = kept[0], kept[1:]
    raised = [f for f in flags if f.kind == "rub" and f.active]
    assert raised and raised[0].plane == "node 24"
    ev = raised[0].evidence
    for key in ("residual_sigma", "location", "locations_ranked", "clearance",
                "contact_stiffness_fitted", "1x_major_node 24"):
        assert key in ev, key
    assert all(isinstance(v, str) for v in ev.values())
    assert raised[0].level in (1, 2) and 0.5 <= raised[0].confidence <= 1.0
    # onset: the start of the first window that showed it (one 32-revolution window, 0.45 s,
    # may start before the injection at 1 s)
    assert 1.0 - 0.45 <= raised[0].onset_s <= 1.5
    cleared = [f for f in flags if f.kind == "rub" and not f.active]
    assert len(cleared) == 1 and cleared[0].level == 0 and cleared[0].message.endswith(
        "cleared")
    assert comp.flags == [] and comp.status().level == 0
    cal = comp.calibration()
    assert cal["windows"] > 15 and cal["monitor_exceedance_fraction"] < 0.5


def test_noise_free_probes_healthy_then_rub():
    # the node set's integrator publishes noise-free probes: the window's noise floor is
    # then ~0 and the model's own error sets the uncertainty (also of the isotropic rotor's
    # ~0 backward circle); the default scenario's ramp to 450 rad/s, then the file's rub
    model = study._load()
    kept: list = []
    study.simulate(model, 420.0, [(0.3, "speed", (450.0, 100.0)), (2.0, "inject", "rub"),
                                  (3.5, "clear", "rub")], 5.0, 1, keep=kept, noise_m=0.0)
    flags = kept[1:]
    raised = [f for f in flags if f.active]
    assert raised and all(f.kind == "rub" and f.plane == "node 24" for f in raised), [
        (f.kind, f.plane, f.onset_s) for f in flags]
    assert 2.0 - 0.45 <= raised[0].onset_s < 3.0
    assert [f.kind for f in flags if not f.active] == ["rub"]


def test_rub_at_a_seal_of_the_other_plane():
    # a light seal rub at node 8 (the file's rub is at node 24): clearance 15 % inside the
    # healthy orbit there; the comparator knows both seals' clearances
    model = study._load()
    r8 = study.healthy_radius(model, 8, 500.0)
    spec = {"kind": "rub", "node": 8, "clearance_m": 0.85 * r8,
            "contact_stiffness_n_per_m": 5e8, "friction": 0.15, "active": False}
    case = study.Case("rub n8", "rub", "", "rub", "node 8", 500.0,
                      [(1.5, "inject", "r"), (4.0, "clear", "r")], 1.5, 4.0, 6.5,
                      clearances={8: (0.85 * r8, 5e8), 24: (1.5 * 116e-6, 1e9)},
                      faults={"r": spec}, seed=3)
    s = run(case)
    assert s["detected"] and s["delay_s"] < 1.0, s["all_flags"]
    assert s["location_ok"], s["first_kind_location"]
    assert s["false_before"] == 0 and s["still_active"] == []


def test_crack_injected_during_a_run_up_is_flagged_within_two_seconds():
    spec = {"kind": "crack", "nodes": [21, 22], "depth_ratio": 0.3, "angle_offset_deg": 10.0,
            "active": False}
    case = study.Case("crack run-up", "ramp_crack", "", "crack", "element 21-22", 200.0,
                      [(1.0, "speed", (600.0, 60.0)), (3.0, "inject", "c")], 3.0, math.inf,
                      6.0, faults={"c": spec}, seed=5)
    s = run(case)
    assert s["detected"] and s["delay_s"] < 2.0, s["all_flags"]
    assert s["false_before"] == 0 and s["wrong_kinds"] == []


def test_healthy_ramps_through_both_criticals_raise_nothing():
    # 300 → 700 rad/s at 100 rad/s² and back at 40 rad/s², with a seal at node 24 whose
    # clearance the healthy orbit exceeds near the critical (the healthy model has no seal:
    # an orbit over the clearance that the model predicts is not a rub)
    case = study.Case("healthy ramps", "healthy", "", "", "", 300.0,
                      [(1.0, "speed", (700.0, 100.0)), (6.0, "speed", (300.0, 40.0))],
                      math.inf, math.inf, 17.0, clearances={24: (80e-6, 1e9), 8: (60e-6, 5e8)},
                      seed=11)
    s = run(case)
    assert s["all_flags"] == []


@pytest.fixture(scope="module")
def film_threshold():
    from rotor_twin.diagnosis.candidates import candidates_from_model

    return candidates_from_model(study._load()).films[0].threshold_rad_s


def film_case(th, start, top):
    t_cross = 1.0 + (th - start) / 20.0
    return study.Case("film", "oil_whirl", "", "oil_whirl" if top > th else "",
                      "bearing right_outboard", start, [(1.0, "speed", (top, 20.0))],
                      t_cross if top > th else 1.0, math.inf,
                      1.0 + (top - start) / 20.0 + 3.5, film=True, seed=2)


def test_oil_whirl_above_the_threshold(film_threshold):
    s = run(film_case(film_threshold, 0.95 * film_threshold, 1.1 * film_threshold))
    assert s["detected"] and s["location_ok"], s["all_flags"]
    assert s["delay_s"] < 3.0  # from the threshold crossing (the whirl must grow first)
    assert s["wrong_kinds"] == [] and s["false_before"] == 0


def test_nothing_below_the_threshold(film_threshold):
    s = run(film_case(film_threshold, 0.75 * film_threshold, 0.8 * film_threshold))
    assert s["all_flags"] == []
