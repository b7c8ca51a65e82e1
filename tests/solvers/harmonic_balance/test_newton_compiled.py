"""The compiled one-frequency Newton loop (newton_compiled) against the Python
loop of ``HarmonicBalanceProblem.newton`` (the reference) on the dual rotor's
partial rub (kc = 1e6 N/m, 25 terms on ω1/5, Craig–Bampton 10 modes), and its
pieces against numpy: the compiled real FFT and the LU solve."""

import dataclasses

import numpy as np
import pytest
from rotor_twin.dense_solve import lu_factor, lu_solve
from rotor_twin.errors import HarmonicBalanceConvergenceError
from rotor_twin.solvers.harmonic_balance.api import linear_structure, resolve_faults
from rotor_twin.solvers.harmonic_balance.fft_compiled import (
    fft_inplace,
    fft_tables,
    irfft_two,
    rfft_two,
)
from rotor_twin.solvers.harmonic_balance.harmonics import (
    HarmonicSet,
    box,
    collapse_to_one_frequency,
)
from rotor_twin.solvers.harmonic_balance.solve import (
    HarmonicBalanceProblem,
    NewtonOptions,
)

SOFT = {"partial_rub": {"contact_stiffness_n_per_m": 1e6}}


@pytest.mark.parametrize("n", [4, 8, 32, 256])
def test_compiled_fft_matches_numpy(n):
    rng = np.random.default_rng(n)
    tables, work = fft_tables(n), np.empty((2, n))
    x = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    for sign, ref in ((-1.0, np.fft.fft(x)), (1.0, n * np.fft.ifft(x))):
        xr, xi = x.real.copy(), x.imag.copy()
        fft_inplace(xr, xi, tables, sign)
        assert np.abs(xr + 1j * xi - ref).max() < 1e-13 * np.abs(ref).max()
    a, b = rng.standard_normal(n), rng.standard_normal(n)
    ha, hb = np.empty(n // 2 + 1, complex), np.empty(n // 2 + 1, complex)
    rfft_two(a, b, tables, ha, hb, work)
    for got, sig in ((ha, a), (hb, b)):
        ref = np.fft.rfft(sig)
        assert np.abs(got - ref).max() < 1e-13 * np.abs(ref).max()
    # inverse, with non-real mean and Nyquist lines (ignored, as by numpy)
    sa, sb = np.fft.rfft(a) * (1 + 0.5j), np.fft.rfft(b) + 0.3j
    out_a, out_b = np.empty(n), np.empty(n)
    irfft_two(sa, sb, tables, out_a, out_b, work)
    for got, spec in ((out_a, sa), (out_b, sb)):
        ref = np.fft.irfft(spec, n)
        assert np.abs(got - ref).max() < 1e-13 * np.abs(ref).max()


def test_fft_tables_reject_other_lengths():
    with pytest.raises(ValueError, match="power of two"):
        fft_tables(96)


def test_lu_solve_matches_numpy_and_flags_singular():
    rng = np.random.default_rng(3)
    J = rng.standard_normal((98, 98))
    r = rng.standard_normal(98)
    lu, piv, info = lu_factor(J.copy())
    assert info == 0
    x = lu_solve(lu, piv, r)
    np.testing.assert_allclose(x, np.linalg.solve(J, r), rtol=0, atol=1e-11 * np.abs(x).max())
    J[:, 5] = 0.0
    assert lu_factor(J)[2] > 0


@pytest.fixture(scope="module")
def dual_cms(dual_rotor):
    model, objs = resolve_faults(dual_rotor, ["partial_rub"], SOFT)
    return linear_structure(model, objs, 10), objs, collapse_to_one_frequency(
        box((3, 3), (1.0, 1.4)))


@pytest.fixture
def prob(dual_cms):
    structure, objs, hset = dual_cms
    return HarmonicBalanceProblem(structure, objs, hset)


def _both(prob, z0, speed, lin, opt):
    """(compiled, Python) Newton results, or the HarmonicBalanceConvergenceError raised."""
    out = []
    for flag in (True, False):
        prob.compiled_newton = flag
        assert (prob._compiled_newton() is not None) == flag
        try:
            out.append(prob.newton(z0, speed, lin, opt))
        except HarmonicBalanceConvergenceError as exc:
            out.append(exc)
    prob.compiled_newton = True
    return out


def _same_solution(a, b):
    za, ita, resa, Fa = a
    zb, itb, resb, Fb = b
    assert ita == itb
    assert np.abs(za - zb).max() < 1e-9 * np.abs(zb).max()
    assert np.abs(Fa - Fb).max() < 1e-9 * np.abs(Fb).max()
    assert resa < 1e-9 and resb < 1e-9


@pytest.mark.parametrize("speed", [100.0, 200.0, 320.0])
def test_compiled_newton_equals_python_loop(prob, speed):
    lin = prob.cache.get(speed)
    z0 = prob.pack(lin.Q_lin_nl)
    fast, ref = _both(prob, z0, speed, lin, NewtonOptions())
    _same_solution(fast, ref)
    assert np.abs(fast[3]).max() > 10.0  # in contact
    assert fast[1] >= 3


@pytest.mark.parametrize("opt", [NewtonOptions(reuse_ratio=0.0), NewtonOptions(broyden=False),
                                 NewtonOptions(line_search=False)],
                         ids=["plain Newton", "chord", "no line search"])
def test_compiled_newton_options(prob, opt):
    lin = prob.cache.get(200.0)
    _same_solution(*_both(prob, 3.0 * prob.pack(lin.Q_lin_nl), 200.0, lin, opt))


def test_force_factor_is_honoured(prob):
    lin = prob.cache.get(150.0)
    z0 = prob.pack(lin.Q_lin_nl)
    full = _both(prob, z0, 150.0, lin, NewtonOptions())[0]
    prob.force_factor = 0.3
    fast, ref = _both(prob, z0, 150.0, lin, NewtonOptions())
    prob.force_factor = 1.0
    _same_solution(fast, ref)
    assert np.abs(fast[0] - full[0]).max() > 0.01 * np.abs(full[0]).max()


def test_same_failures(prob):
    speed = 200.0
    lin = prob.cache.get(speed)
    z0 = prob.pack(lin.Q_lin_nl)
    fast, ref = _both(prob, z0, speed, lin, NewtonOptions(max_iter=2))
    assert isinstance(fast, HarmonicBalanceConvergenceError)
    assert isinstance(ref, HarmonicBalanceConvergenceError)
    assert fast.iterations == ref.iterations == 2
    assert fast.residual == pytest.approx(ref.residual, rel=1e-6)
    assert str(fast) == str(ref)
    # a singular Jacobian: no linear stiffness beyond the mean, start out of contact
    Zc = np.zeros_like(lin.Zc)
    Zc[0] = np.eye(prob.m) * 1e6
    Q_lin = np.zeros_like(lin.Q_lin)
    Q_lin[0, lin.nl_dofs] = 1e-5
    sing = dataclasses.replace(lin, Zc=Zc, Q_lin=Q_lin)
    fast, ref = _both(prob, np.zeros(prob.n_unknowns), speed, sing, NewtonOptions())
    for exc in (fast, ref):
        assert isinstance(exc, HarmonicBalanceConvergenceError)
        assert str(exc).endswith("singular Jacobian")
    assert str(fast) == str(ref)


def test_robust_solve_and_fallbacks(prob, dual_cms):
    """``solve`` (scaled restarts, homotopy) gives the Python loop's solution; a
    grid that is not a power of two and the torus set take the Python loop."""
    speed = 320.0
    prob.compiled_newton = False
    ref = prob.solve(speed, stability=False)
    prob.compiled_newton = True
    sol = prob.solve(speed, stability=False)
    assert np.abs(sol.Q_nl - ref.Q_nl).max() < 1e-9 * np.abs(ref.Q_nl).max()
    structure, objs, h1 = dual_cms
    odd = HarmonicSet(h1.base_ratios, h1.indices, h1.rotor_index, (240,), "",
                      h1.labels, h1.origin)
    p240 = HarmonicBalanceProblem(structure, objs, odd)
    assert p240._compiled_residual() is not None and p240._compiled_newton() is None
    s240 = p240.solve(speed, stability=False)
    assert np.abs(s240.Q_nl - ref.Q_nl).max() < 1e-2 * np.abs(ref.Q_nl).max()
    torus = HarmonicBalanceProblem(structure, objs, box((3, 3), (1.0, 1.4)))
    assert torus._compiled_newton() is None
