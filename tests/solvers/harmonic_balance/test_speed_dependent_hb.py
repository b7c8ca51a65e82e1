"""Harmonic balance on a rotor with a speed-dependent bearing: the condensed linear
part at each speed equals the one of the rotor rebuilt there with constant coefficients
(exact condensation and Craig–Bampton), its speed derivative matches differences, and a
continuation branch satisfies the rebuilt rotor's equations at its points."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from rotor_twin.faults.resolve import resolve_faults
from rotor_twin.io.rotor_file import parse_rotor_dict
from rotor_twin.model.assembly import build_model
from rotor_twin.reduction.craig_bampton import craig_bampton
from rotor_twin.solvers.harmonic_balance import api
from rotor_twin.solvers.harmonic_balance.condensation import (
    LinearStructure,
    ReducedStructure,
    condense,
)
from rotor_twin.solvers.harmonic_balance.harmonics import for_model
from rotor_twin.solvers.harmonic_balance.solve import HarmonicBalanceProblem

sys.path.insert(0, str(Path(__file__).parents[2] / "analysis"))
from test_speed_dependent import rebuilt_at, table_case  # noqa: E402


@pytest.fixture(scope="module")
def table_model():
    return build_model(parse_rotor_dict(table_case(), "table"))


@pytest.fixture(scope="module")
def setup(table_model):
    m = table_model
    hs = for_model(m.speed_ratios, 3)
    nl = np.array([m.dof_index(24, "x"), m.dof_index(24, "y")])
    return m, hs, nl


@pytest.mark.parametrize("w", [180.0, 455.5, 930.0])
def test_exact_condensation_follows_the_bearing(setup, w):
    m, hs, nl = setup
    c = condense(LinearStructure.from_rotor_model(m), nl, hs, w, derivative=True)
    ref = condense(LinearStructure.from_rotor_model(rebuilt_at(w)), nl, hs, w)
    np.testing.assert_allclose(c.Zc, ref.Zc, rtol=1e-10, atol=1e-10 * np.abs(ref.Zc).max())
    np.testing.assert_allclose(c.Q_lin, ref.Q_lin, rtol=1e-9,
                               atol=1e-10 * np.abs(ref.Q_lin).max())
    h = 1e-5 * w
    st = LinearStructure.from_rotor_model(m)
    cp, cm = condense(st, nl, hs, w + h), condense(st, nl, hs, w - h)
    np.testing.assert_allclose(c.dZc, (cp.Zc - cm.Zc) / (2 * h), rtol=1e-5,
                               atol=1e-6 * np.abs(c.dZc).max())
    np.testing.assert_allclose(c.dQ_lin_nl, (cp.Q_lin_nl - cm.Q_lin_nl) / (2 * h), rtol=1e-5,
                               atol=1e-6 * np.abs(c.dQ_lin_nl).max())


@pytest.mark.parametrize("w", [180.0, 700.0])
def test_craig_bampton_structure_follows_the_bearing_exactly(setup, w):
    """With the bearing's DOFs in the interface the bearing block enters the reduced
    matrices exactly: the CMS-10 structure at speed w equals the CMS-10 reduction of the
    rebuilt rotor with the same interface."""
    m, hs, nl = setup
    _, objs = resolve_faults(m, ["rub"])
    rs = api.linear_structure(m, objs, 10)
    iface = np.r_[nl, m.supports.dofs]
    ref = ReducedStructure.from_reduced_model(craig_bampton(rebuilt_at(w), iface, 10),
                                              list(m.dof_names))
    a, b = condense(rs, nl, hs, w, derivative=True), condense(ref, nl, hs, w)
    np.testing.assert_allclose(a.Zc, b.Zc, rtol=1e-10, atol=1e-10 * np.abs(b.Zc).max())
    h = 1e-5 * w
    cp, cm = condense(rs, nl, hs, w + h), condense(rs, nl, hs, w - h)
    np.testing.assert_allclose(a.dZc, (cp.Zc - cm.Zc) / (2 * h), rtol=1e-5,
                               atol=1e-6 * np.abs(a.dZc).max())


def test_continuation_satisfies_the_rebuilt_rotor_at_its_points(setup):
    m, hs, nl = setup
    br = api.sweep(m, 300.0, 700.0, ["rub"], node=24)
    assert not br.failures and len(br.points) > 20
    _, objs = resolve_faults(m, ["rub"])
    checked = 0
    for p in br.points[::6]:
        ref = HarmonicBalanceProblem(LinearStructure.from_rotor_model(rebuilt_at(p.speed)),
                                     objs, hs)
        lin = ref.cache.get(p.speed)
        r, _, F = ref.residual(p.solution.z, p.speed, False, lin)
        assert np.abs(r).max() < 1e-7 * ref.force_scale(lin, F)
        checked += 1
    assert checked >= 4
    # the bearing moves the branch: the same rotor frozen at one speed gives another one
    frozen = api.sweep(m.at_speed(300.0), 300.0, 700.0, ["rub"], node=24)
    assert abs(max(frozen.amplitudes) - max(br.amplitudes)) > 1e-3 * max(br.amplitudes)
