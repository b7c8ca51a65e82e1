"""Detection studies (``solver: diagnosis``): the study file's checks, and a few cases of the
twin's chain (stepper, noise, tracker, comparator) run through the study machinery with
expectations from the physics: a seal the healthy orbit never reaches exerts no force (the
run is the healthy machine's: nothing may be flagged), a rub whose healthy orbit exceeds
the clearance by half and a deep crack are found, at their place."""

from __future__ import annotations

import pytest
from rotor_twin.io.rotor_file import load_model
from rotor_twin.paths import default_case
from rotor_twin.studies import StudyError, parse_study, read_table, run_study
from rotor_twin.studies.detection import healthy_radius

SHORT = {"settle_s": 1.0, "fault_s": 2.5}


def _study(**kw):
    base = {"name": "det", "rotor": "two_span.yaml", "solver": "diagnosis", "faults": ["rub"],
            "diagnosis": SHORT,
            "parameters": [{"path": "speed", "values": [460.0]},
                           {"path": "faults.rub.clearance_m", "values": [7.5e-5]}]}
    return parse_study({**base, **kw}, "<test>")


def test_study_file_checks():
    s = _study()
    assert s.diagnosis["fault_s"] == 2.5 and s.diagnosis["n_revs"] == 32  # default kept
    with pytest.raises(StudyError, match="one fault"):
        _study(faults=["rub", "crack"])
    with pytest.raises(StudyError, match="unknown keys"):
        _study(diagnosis={"window_s": 1.0})
    with pytest.raises(StudyError, match="positive"):
        _study(diagnosis={"fault_s": 0})
    with pytest.raises(StudyError, match="solver: diagnosis"):
        _study(solver="harmonic_balance", diagnosis={"fault_s": 1.0})


def test_detection_cases_through_the_study(tmp_path):
    model = load_model(default_case("two_span.yaml"))
    r = healthy_radius(model, model.node_index(24), 460.0)
    touching, free = r / 1.5, r / 0.6  # interference 1.5 and 0.6
    rub = _study(parameters=[{"path": "speed", "values": [460.0]},
                             {"path": "faults.rub.clearance_m", "values": [touching, free]}])
    crack = _study(faults=["crack"],
                   parameters=[{"path": "speed", "values": [450.0]},
                               {"path": "faults.crack.depth_ratio", "values": [0.45]}])
    run_study(rub, tmp_path / "rub", workers=0, progress=False)
    run_study(crack, tmp_path / "crack", workers=0, progress=False)
    t = read_table(tmp_path / "rub").to_pylist()
    c = read_table(tmp_path / "crack").to_pylist()
    for row in t + c:
        print({k: row[k] for k in ("interference", "detected", "delay_s", "location",
                                   "kinds_flagged", "flags_before", "windows")})
        assert row["converged"], row["error"]
        assert row["flags_before"] == 0  # healthy running: no flag before the injection
    hit, miss = t
    assert hit["interference"] == pytest.approx(1.5) and miss["interference"] == pytest.approx(0.6)
    assert hit["detected"] == 1.0 and hit["location"] == "node 24"
    assert 0 < hit["delay_s"] <= SHORT["fault_s"]
    assert miss["detected"] == 0.0 and miss["kinds_flagged"] == ""
    (cr,) = c
    assert cr["detected"] == 1.0 and cr["true_location"] == "element 21-22"
    a = int(cr["location"].split()[1].split("-")[0])
    assert abs(a - 21) <= 1, cr["location"]
