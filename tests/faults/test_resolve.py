"""One fault resolver: names are built and switched on, objects taken as given, inactive
faults left out, replaced bearings removed; callers say which faults they mean."""

import dataclasses

import numpy as np
import pytest
from rotor_twin.faults import build_faults
from rotor_twin.faults.resolve import file_faults, resolve_faults


def _bearings(model) -> set[str]:
    return {b.name for b in model.bearings}


def test_names_are_switched_on_with_overrides(two_span):
    assert not any(s.active for s in two_span.fault_specs if s.name in ("rub", "crack"))
    model, objs = resolve_faults(two_span, ["crack", "rub"],
                                 {"rub": {"clearance_m": 2.5e-4}})
    assert [f.name for f in objs] == ["crack", "rub"] and all(f.active for f in objs)
    assert objs[1].values["clearance_m"] == 2.5e-4
    assert model is two_span  # neither replaces a bearing


def test_an_oil_film_replaces_its_bearing_only_while_active(two_span):
    model, objs = resolve_faults(two_span, ["oil_whirl"])
    assert [f.name for f in objs] == ["oil_whirl"]
    assert _bearings(two_span) - _bearings(model) == {"right_outboard"}
    # the same film switched off exerts no force and must leave the bearing in place
    off, = build_faults(two_span, ["oil_whirl"])
    assert not off.active
    model, objs = resolve_faults(two_span, [off])
    assert objs == [] and _bearings(model) == _bearings(two_span)
    # its linear stiffness is still there: the model is the file's
    np.testing.assert_array_equal(model.K, two_span.K)


def test_objects_are_taken_as_given_after_the_names(two_span):
    rub, = build_faults(two_span, ["rub"], {"rub": {"active": True}})
    _, objs = resolve_faults(two_span, [rub, "crack"])
    assert objs[0].name == "crack" and objs[1] is rub


def test_no_faults_and_the_files_faults_are_explicit(two_span):
    assert resolve_faults(two_span, []) == (two_span, [])
    assert file_faults(two_span) == []  # the file switches none on
    marked = dataclasses.replace(two_span, fault_specs=[
        dataclasses.replace(s, active=s.name in ("oil_whirl", "crack"))
        for s in two_span.fault_specs])
    assert file_faults(marked) == ["crack", "oil_whirl"]  # file order
    with pytest.raises(TypeError, match="file_faults"):
        resolve_faults(two_span, None)
    with pytest.raises(TypeError, match="sequence"):
        resolve_faults(two_span, "rub")
