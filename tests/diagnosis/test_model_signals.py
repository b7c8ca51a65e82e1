"""Comparator on Newmark (Craig–Bampton) responses of the two-span rotor (paper case A).

The healthy prediction is the linear steady unbalance response solved directly here
(independent of the time integration); the measured features come from ``simulate``.
"""

from pathlib import Path

import numpy as np
import pytest
from rotor_twin.diagnosis.comparator import Comparator, ComparatorConfig
from rotor_twin.diagnosis.features import SyncPrediction, extract_features
from rotor_twin.io.rotor_file import load_model

simulate = pytest.importorskip("rotor_twin.solvers.time_response").simulate
pytest.importorskip("rotor_twin.faults.crack")

CONFIG = Path(__file__).resolve().parents[2] / "config" / "two_span.yaml"
FIRST_CRITICAL = 429.04


@pytest.fixture(scope="module")
def model():
    return load_model(CONFIG)


def linear_prediction(model, speed, node=24):
    """Steady 1× of the healthy linear model: (K − Ω²M + iΩ(C + ΩG)) X = Ω² U."""
    D = model.K - speed**2 * model.M + 1j * speed * model.damping_with_gyroscopic(speed)
    X = np.linalg.solve(D, speed**2 * model.unbalance_vectors()[0])
    return SyncPrediction(speed, complex(X[model.dof_index(node, "x")]),
                          complex(X[model.dof_index(node, "y")]))


def run(model, speed, duration, faults, clearance_m=None, node=24):
    r = simulate(model, speed, duration, faults=faults, n_modes=10, nodes=[node],
                 steps_per_rev=100)
    x, y = r.orbit(node)
    feats = extract_features(x, y, r.fs, shaft_angle_rad=r.theta[:, 0], t0=r.t[0], n_revs=32,
                             step_revs=16, plane=f"n{node}", clearance_m=clearance_m)
    comp = Comparator(ComparatorConfig(critical_speeds_rad_s=(FIRST_CRITICAL,)))
    pred = linear_prediction(model, speed, node)
    kinds = set()
    for f in feats:
        kinds |= {fl.kind for fl in comp.update(f, pred) if fl.active}
    return feats, kinds, comp, pred


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_healthy_450_matches_prediction_and_raises_nothing(model):
    feats, kinds, _, pred = run(model, 450.0, 2.0, None)
    f = feats[-1]
    # Newmark with 10 fixed-interface modes vs the full linear solve: within 3 %
    assert f.major(1.0) == pytest.approx(pred.major_m, rel=0.03)
    assert kinds == set()


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_healthy_450_over_the_seal_clearance_is_not_a_rub(model):
    # the healthy orbit at node 24 (116 µm) exceeds the 80 µm seal clearance, but it is
    # what the healthy model predicts and has no rub harmonics: no rub flag
    feats, kinds, comp, pred = run(model, 450.0, 2.0, None, clearance_m=8e-5)
    assert pred.major_m > 8e-5 and feats[-1].contact_fraction > 0.9
    assert kinds == set()
    assert comp.last_scores["rub"] < 0.1


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_rub_450_flagged_as_rub(model):
    # the 80 µm clearance at node 24 is known to the comparator at that plane
    feats, kinds, comp, pred = run(model, 450.0, 2.0, ["rub"], clearance_m=8e-5)
    f = feats[-1]
    # the rub clamps the orbit near the clearance: the 1× falls well below the healthy 116 µm
    assert f.major(1.0) < 0.9 * pred.major_m
    assert f.contact_fraction > 0.9
    assert kinds == {"rub"}
    assert "1x_deviation" in comp.flags[0].evidence


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_full_annular_rub_without_clearance_is_a_1x_change(model):
    # isotropic rotor, full annular rub: a circular orbit with no harmonics — without the
    # clearance, only the departure from the healthy 1× shows (documented limit)
    _, kinds, _, _ = run(model, 450.0, 2.0, ["rub"])
    assert kinds == {"sync_change"}


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_crack_near_half_critical_flagged_as_crack(model):
    speed = 0.5 * FIRST_CRITICAL  # 2× of the breathing crack excites the first mode
    feats_h, kinds_h, _, _ = run(model, speed, 3.0, None)
    feats_c, kinds_c, _, _ = run(model, speed, 3.0, ["crack"])
    assert kinds_h == set()
    assert feats_h[-1].ratio(2.0) < 0.01
    assert feats_c[-1].ratio(2.0) > 0.1
    assert kinds_c == {"crack"}
