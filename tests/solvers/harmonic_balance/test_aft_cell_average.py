"""The AFT's cell-averaged arc window (one base frequency) and Newton's
Jacobian reuse, on the dual rotor's partial rub (kc = 1e6 N/m, see
test_dual_rotor.py): few samples with the window averaged over each sample's
cell against many point samples, and the chord steps against plain Newton."""

import numpy as np
import pytest
from rotor_twin.solvers.harmonic_balance.api import resolve_faults
from rotor_twin.solvers.harmonic_balance.condensation import LinearStructure
from rotor_twin.solvers.harmonic_balance.harmonics import (
    HarmonicSet,
    box,
    collapse_to_one_frequency,
)
from rotor_twin.solvers.harmonic_balance.solve import HarmonicBalanceProblem, NewtonOptions

SOFT = {"partial_rub": {"contact_stiffness_n_per_m": 1e6}}


@pytest.fixture(scope="module")
def dual_parts(dual_rotor):
    model, objs = resolve_faults(dual_rotor, ["partial_rub"], SOFT)
    return LinearStructure.from_rotor_model(model), objs, collapse_to_one_frequency(
        box((3, 3), (1.0, 1.4)))


def _problem(structure, objs, h1, n_samples, cell):
    hs = HarmonicSet(h1.base_ratios, h1.indices, h1.rotor_index, (n_samples,), "")
    prob = HarmonicBalanceProblem(structure, objs, hs)
    prob.aft.cell_average = cell
    return prob


@pytest.mark.parametrize("speed", [100.0, 250.0])
def test_256_cell_averaged_samples_match_16384_point_samples(dual_parts, speed):
    structure, objs, h1 = dual_parts
    assert h1.grid == (256,)  # the default grid of the collapsed 25-term set
    ref = _problem(structure, objs, h1, 16384, False).solve(speed, stability=False)
    few = _problem(structure, objs, h1, 256, True).solve(speed, stability=False)
    point = _problem(structure, objs, h1, 256, False)
    assert np.abs(ref.F_nl).max() > 50.0  # deep contact
    err = np.abs(few.Q_nl - ref.Q_nl).max() / np.abs(ref.Q_nl).max()
    assert err < 2e-3
    # the same 256 samples without the cell average are an order worse, or stall
    try:
        sol = point.solve(speed, stability=False, robust=False)
        assert np.abs(sol.Q_nl - ref.Q_nl).max() / np.abs(ref.Q_nl).max() > 3 * err
    except Exception as exc:  # ConvergenceError: Newton stalls on the edges
        assert "did not converge" in str(exc)


def test_jacobian_reuse_converges_to_the_newton_solution(dual_parts):
    structure, objs, h1 = dual_parts
    prob = _problem(structure, objs, h1, 256, True)
    lin = prob.cache.get(150.0)
    z0 = prob.pack(lin.Q_lin_nl)
    plain = prob.newton(z0, 150.0, lin, NewtonOptions(reuse_ratio=0.0))
    chord = prob.newton(z0, 150.0, lin, NewtonOptions())
    assert plain[2] < 1e-9 and chord[2] < 1e-9
    np.testing.assert_allclose(chord[0], plain[0], atol=1e-8 * np.abs(plain[0]).max())


def test_compiled_residual_equals_generic_path(dual_parts):
    """The compiled one-frequency residual and Jacobian against the generic
    n-D FFT path (complex blocks), at a point in contact."""
    structure, objs, h1 = dual_parts
    prob = _problem(structure, objs, h1, 256, True)
    sol = prob.solve(120.0, stability=False)
    z = sol.z * 1.01
    assert prob._compiled_residual() is not None
    r1, J1, F1 = prob.residual(z, 120.0)
    prob.aft.real_fft = False
    assert prob._compiled_residual() is None
    r2, J2, F2 = prob.residual(z, 120.0)
    np.testing.assert_allclose(r1, r2, atol=1e-10 * np.abs(r2).max())
    np.testing.assert_allclose(J1, J2, atol=1e-10 * np.abs(J2).max())
    np.testing.assert_allclose(F1, F2, atol=1e-10 * np.abs(F2).max())
