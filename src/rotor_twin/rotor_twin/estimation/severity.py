"""Severity estimation: the fault parameters that explain measured order vectors.

The harmonic-balance prediction of every probe's orders at every steady speed is fitted to
the measured order vectors with ``scipy.optimize.least_squares``, each weighted by its
uncertainty: the standard error of the order estimate (the recording's noise) and the
model's own relative uncertainty ``model_uncertainty`` ε (1σ, default 1 % as the
comparator's: the twin's 20-mode Craig–Bampton model differs from the full FE model by
0.1–2 % in 1×; for a real machine set it from the model's validation) in quadrature,
``σ² = σ_noise² + (ε |V_measured|)²``. Without ε a long, quiet recording claims a precision
the model does not have (the truth fell outside the intervals of twin recordings). The
covariance of the parameters is ``(JᵀJ)⁻¹`` of the weighted residual's Jacobian (scaled up
by the reduced χ² when the fit is worse than that), and the intervals are ±1.96 σ (95 %).
Positive parameters (clearance, contact stiffness) are fitted in their logarithm, so their
intervals are multiplicative.

- ``rub``: clearance, contact stiffness, friction of the rotor file's rub (HB);
- ``crack``: depth ratio of the rotor file's crack (HB);
- ``unbalance``: m·r and phase per plane — linear in the 1× vectors, solved directly with
  the model's influence coefficients (:mod:`rotor_twin.analysis.balancing`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rotor_twin.errors import UserError
from rotor_twin.estimation.orders import OrderVectors
from rotor_twin.model.assembly import RotorModel

Z95 = 1.959963984540054
MODEL_UNCERTAINTY = 0.01  # relative 1σ of the model's order predictions

#: fitted parameters per fault kind: (key, fitted in log, lower, upper bound)
PARAMETERS = {
    "rub": [("clearance_m", True, 1e-7, 1e-2), ("contact_stiffness_n_per_m", True, 1e5, 1e12),
            ("friction", False, 0.0, 1.0)],
    "crack": [("depth_ratio", False, 0.0, 0.95)],
}


@dataclass
class ParameterEstimate:
    name: str
    value: float
    low: float  # 95 % interval
    high: float
    sigma: float  # standard deviation (in the fitted scale: log for log parameters)
    log: bool

    def contains(self, x: float) -> bool:
        return self.low <= x <= self.high


@dataclass
class Estimate:
    fault: str
    parameters: list[ParameterEstimate]
    chi2_reduced: float
    n_residuals: int
    converged: bool
    message: str
    extra: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> ParameterEstimate:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def to_dict(self) -> dict:
        return {"fault": self.fault, "converged": self.converged, "message": self.message,
                "chi2_reduced": self.chi2_reduced, "n_residuals": self.n_residuals,
                "parameters": {p.name: {"value": p.value, "low_95": p.low, "high_95": p.high}
                               for p in self.parameters}}


def _uncertainty(sigma_noise: np.ndarray, measured: np.ndarray, eps: float) -> np.ndarray:
    """Standard uncertainty (per real and imaginary part) of each order vector: the noise of
    its estimate and the model's relative uncertainty, in quadrature."""
    if not 0.0 <= eps < 1.0:
        raise UserError(f"model_uncertainty must be in [0, 1), got {eps}")
    return np.sqrt(sigma_noise**2 + 0.5 * (eps * np.abs(measured)) ** 2)


def _covariance(J: np.ndarray, chi2_red: float) -> np.ndarray:
    """``(JᵀJ)⁻¹`` (scaled by the reduced χ² when above 1), by eigen-decomposition with the
    eigenvalues floored at machine precision × the largest. A direction the data hardly
    constrain (e.g. a rub's clearance and contact stiffness from one speed) then gets the
    huge variance it has: a pseudo-inverse would drop it and claim a precision the fit
    does not have."""
    JtJ = J.T @ J
    w, V = np.linalg.eigh(JtJ)
    top = float(w.max()) if w.size else 0.0
    if top <= 0:
        return np.full(JtJ.shape, np.inf)
    w = np.maximum(w, np.finfo(float).eps * top)
    cov = (V / w) @ V.T
    return cov * max(1.0, chi2_red)


def _probe_rows(model: RotorModel, probes: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    names = [p.name for p in model.probes]
    idx = []
    for p in probes:
        if p not in names:
            raise UserError(f"probe {p!r} of the recording is not in {model.source} "
                            f"(probes: {', '.join(names)})")
        idx.append(names.index(p))
    nodes = np.array([model.probes[i].node for i in idx])
    ang = np.array([model.probes[i].angle_rad for i in idx])
    return nodes, ang


def predict_orders(model: RotorModel, fault: str, values: dict[str, float],
                   speeds: np.ndarray, probes: Sequence[str], orders: np.ndarray,
                   harmonics: int = 3) -> np.ndarray:
    """HB prediction [S, P, O] of the probes' order vectors with the fault's ``values``."""
    from rotor_twin.faults.resolve import resolve_faults
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    sub = 2 if np.any(np.abs(orders - np.round(orders)) > 1e-9) else 1
    model2, objs = resolve_faults(model, [fault], {fault: values})
    nodes, ang = _probe_rows(model2, probes)
    out = np.zeros((len(speeds), len(probes), len(orders)), dtype=complex)
    for s, w in enumerate(speeds):
        sol = steady_state(model2, float(w), objs, harmonics=harmonics * sub, subharmonic=sub,
                           stability=False, use_cache=False)
        freq_orders = sol.frequencies / w
        dofs = np.ravel(np.column_stack([4 * nodes, 4 * nodes + 1]))
        H = sol.harmonics(dofs)  # [n_h, 2P]
        X, Y = H[:, 0::2], H[:, 1::2]
        reading = np.cos(ang)[None, :] * X + np.sin(ang)[None, :] * Y  # [n_h, P]
        for o, k in enumerate(orders):
            sel = np.abs(freq_orders - k) < 1e-6
            out[s, :, o] = reading[sel].sum(axis=0) if sel.any() else 0.0
    return out


def estimate_fault(model: RotorModel, measured: OrderVectors, fault: str, *,
                   kind: str | None = None, initial: dict[str, float] | None = None,
                   fit: Sequence[str] | None = None, harmonics: int = 3,
                   noise_floor_m: float | None = None,
                   model_uncertainty: float = MODEL_UNCERTAINTY) -> Estimate:
    """Fit the parameters of the rotor file's fault ``fault`` (kind rub or crack) to the
    measured order vectors. ``fit``: which parameters (default: all of the kind's);
    ``initial``: starting values (default: the rotor file's); ``model_uncertainty``: the
    model's relative 1σ per order vector (module docstring)."""
    from scipy.optimize import least_squares

    spec = next((s for s in model.fault_specs if s.name == fault), None)
    if spec is None:
        raise UserError(f"{model.source} has no fault {fault!r} "
                        f"(faults: {', '.join(s.name for s in model.fault_specs) or 'none'})")
    kind = kind or ("rub" if spec.kind in ("rub", "partial_rub") else spec.kind)
    if kind not in PARAMETERS:
        raise UserError(f"severity estimation of a {spec.kind} fault is not available "
                        f"(rub, crack, unbalance)")
    table = [p for p in PARAMETERS[kind] if fit is None or p[0] in fit]
    if not table:
        raise UserError(f"--fit names none of {[p[0] for p in PARAMETERS[kind]]}")
    start = dict(spec.params)
    start.update(initial or {})
    x0 = np.array([np.log(max(float(start[k]), lo if lo > 0 else 1e-12)) if lg
                   else float(start[k]) for k, lg, lo, _ in table])
    lb = np.array([np.log(lo) if lg else lo for _, lg, lo, _ in table])
    ub = np.array([np.log(hi) if lg else hi for _, lg, _, hi in table])
    x0 = np.clip(x0, lb + 1e-9, ub - 1e-9)
    floor = noise_floor_m if noise_floor_m is not None else 1e-3 * float(
        np.abs(measured.vectors).max())
    meas = measured.vectors
    sig = _uncertainty(np.maximum(measured.sigma, floor), meas, model_uncertainty)

    def values(x):
        return {k: float(np.exp(v) if lg else v) for (k, lg, _, _), v in zip(table, x,
                                                                             strict=True)}

    def residual(x):
        try:
            pred = predict_orders(model, fault, values(x), measured.speeds_rad_s,
                                  measured.probes, measured.orders, harmonics)
        except Exception:  # noqa: BLE001 - a failed HB solve: a large residual, not a crash
            return np.full(2 * meas.size, 1e6)
        r = (pred - meas) / sig
        return np.concatenate([r.real.ravel(), r.imag.ravel()])

    steps = np.array([0.02 if lg else 0.01 * max(hi - lo, 1e-6) for _, lg, lo, hi in table])
    # finite-difference steps (relative to x): 2 % in log parameters, 1 % of the range else
    res = least_squares(residual, x0, bounds=(lb, ub), x_scale="jac", method="trf",
                        diff_step=steps / np.maximum(np.abs(x0), 1e-12),
                        max_nfev=60 * len(table))
    m, n = res.fun.size, len(table)
    chi2 = float(2 * res.cost / max(m - n, 1))
    cov = _covariance(res.jac, chi2)
    out = []
    for i, (k, lg, lo, hi) in enumerate(table):
        c = cov[i, i]
        s = float(np.sqrt(c)) if c >= 0 else 0.0  # inf: not constrained by the data
        v = res.x[i]
        # the interval is clipped to the parameter's admissible range (PARAMETERS): an
        # unconstrained parameter reports that whole range
        if lg:
            out.append(ParameterEstimate(k, float(np.exp(v)),
                                         float(np.exp(max(v - Z95 * s, np.log(lo)))),
                                         float(np.exp(min(v + Z95 * s, np.log(hi)))), s, True))
        else:
            out.append(ParameterEstimate(k, float(v), max(float(v - Z95 * s), lo),
                                         min(float(v + Z95 * s), hi), s, False))
    return Estimate(fault=fault, parameters=out, chi2_reduced=chi2, n_residuals=m,
                    converged=bool(res.success), message=str(res.message),
                    extra={"nfev": int(res.nfev)})


def estimate_unbalance(model: RotorModel, measured: OrderVectors,
                       planes: Sequence[str | int], *,
                       model_uncertainty: float = MODEL_UNCERTAINTY) -> Estimate:
    """m·r (kg·m) and phase (deg) per plane from the 1× vectors: weighted linear least
    squares with the model's influence coefficients (the whole unbalance, the rotor file's
    own left out of the model); weights from the noise and ``model_uncertainty``."""
    from rotor_twin.analysis.balancing import model_influence

    V1, s1 = measured.order(1.0)
    A = model_influence(model, planes, measured.speeds_rad_s, measured.probes)  # [S, P, K]
    S, P, K = A.shape
    s1 = _uncertainty(np.maximum(s1, 1e-3 * np.abs(V1).max()), V1, model_uncertainty)
    w = 1.0 / s1.reshape(S * P)
    Af = A.reshape(S * P, K) * w[:, None]
    b = V1.reshape(S * P) * w
    # real form: unknowns [Re W, Im W]
    Ar = np.block([[Af.real, -Af.imag], [Af.imag, Af.real]])
    br = np.concatenate([b.real, b.imag])
    x, *_ = np.linalg.lstsq(Ar, br, rcond=None)
    r = Ar @ x - br
    chi2 = float(r @ r / max(len(br) - 2 * K, 1))
    cov = _covariance(Ar, chi2)
    out = []
    for k, node in enumerate(planes):
        re, im = x[k], x[K + k]
        C = cov[np.ix_([k, K + k], [k, K + k])]
        mag = float(np.hypot(re, im))
        g_mag = np.array([re, im]) / max(mag, 1e-300)
        g_ph = np.array([-im, re]) / max(mag * mag, 1e-300)
        s_mag = float(np.sqrt(g_mag @ C @ g_mag))
        s_ph = float(np.degrees(np.sqrt(g_ph @ C @ g_ph)))
        ph = float(np.degrees(np.arctan2(im, re)))
        out.append(ParameterEstimate(f"mr_kg_m@{node}", mag, mag - Z95 * s_mag,
                                     mag + Z95 * s_mag, s_mag, False))
        out.append(ParameterEstimate(f"phase_deg@{node}", ph, ph - Z95 * s_ph, ph + Z95 * s_ph,
                                     s_ph, False))
    return Estimate(fault="unbalance", parameters=out, chi2_reduced=chi2,
                    n_residuals=len(br), converged=True, message="linear least squares")
