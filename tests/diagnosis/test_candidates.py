"""Rub and crack candidates from the rotor file (``diagnosis:``), and its validation."""

from __future__ import annotations

from pathlib import Path

import pytest
from rotor_twin.diagnosis.candidates import candidates_from_model
from rotor_twin.errors import RotorFileError
from rotor_twin.io.rotor_file import parse_rotor_dict, yaml_load
from rotor_twin.model.assembly import build_model

CONFIG = Path(__file__).resolve().parents[2] / "config" / "two_span.yaml"


def model_with(diagnosis):
    data = yaml_load(CONFIG.read_text())
    data["diagnosis"] = diagnosis
    return build_model(parse_rotor_dict(data, "test.yaml"))


def test_clearances_and_marked_elements_become_candidates():
    m = model_with({"clearances": [{"name": "seal_8", "node": 8, "clearance_m": 6e-5,
                                    "friction": 0.2}],
                    "crack_candidates": [[21, 22], [9, 8]]})
    c = candidates_from_model(m, film_thresholds=False)
    assert [(r.label, r.clearance_m) for r in c.rubs] == [("node 8", 6e-5), ("node 24", 8e-5)]
    assert c.rub_at(m.node_index(8)).friction == 0.2
    assert c.rub_at(m.node_index(8)).contact_stiffness_n_per_m == 1e9  # the default
    assert [x.label for x in c.cracks] == ["element 8-9", "element 21-22"]


@pytest.mark.parametrize("diag,entry,words", [
    ({"clearance": []}, "diagnosis", "unknown key 'clearance'"),
    ({"clearances": [{"node": 8}]}, "diagnosis.clearances[0]", "clearance_m"),
    ({"clearances": [{"node": 99, "clearance_m": 1e-4}]}, "diagnosis.clearances[0].node",
     "does not exist"),
    ({"clearances": [{"node": 8, "clearance_m": -1e-4}]},
     "diagnosis.clearances[0].clearance_m", "> 0"),
    ({"crack_candidates": [[21]]}, "diagnosis.crack_candidates[0]", "pair of node numbers"),
    ({"crack_candidates": "some"}, "diagnosis.crack_candidates", "expected a list"),
])
def test_bad_diagnosis_section_is_refused_with_its_entry(diag, entry, words):
    with pytest.raises(RotorFileError) as e:
        model_with(diag)
    assert e.value.entry == entry and words in str(e.value)


def test_crack_candidate_must_be_one_solid_element():
    with pytest.raises(RotorFileError, match="not the two ends of one shaft element"):
        candidates_from_model(model_with({"crack_candidates": [[21, 23]]}),
                              film_thresholds=False)
    with pytest.raises(RotorFileError, match="hollow"):
        candidates_from_model(model_with({"crack_candidates": [[16, 17]]}),
                              film_thresholds=False)
