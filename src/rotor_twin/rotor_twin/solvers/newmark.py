"""Full-order Newmark-β with Newton–Raphson per step, as in the paper Eq. (3)–(8).

Readable reference implementation (NumPy, one dense solve per Newton
iteration); the fast path is ``solvers.kernel`` through ``solvers.stepper``.
Per step n → n+1 (a0..a5 from :func:`newmark_coefficients`):

    ẋ_{n+1} = x̃̇ + a1 x_{n+1},  ẍ_{n+1} = x̃̈ + a0 x_{n+1}              (4)–(5)
    J Δx = F_{n+1} − M ẍ − (C + Ω G) ẋ − K x − f_nl(x, ẋ)                (7)–(8)
    J = a0 M + a1 (C + Ω G + ∂f/∂ẋ) + K + ∂f/∂x

The fault force and its Jacobian are re-evaluated at every iteration, and the
speed, angle and unbalance are those at t_{n+1} (Ω may vary with time).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rotor_twin.errors import TimeStepConvergenceError
from rotor_twin.model.assembly import RotorModel
from rotor_twin.solvers.kernel import newmark_coefficients


@dataclass
class NewmarkHistory:
    """Full state history of a reference run (rows = steps, incl. t = 0)."""

    t: np.ndarray
    q: np.ndarray  # [N+1, n]
    qd: np.ndarray
    speed: np.ndarray  # reference speed, rad/s
    theta: np.ndarray  # reference angle, rad
    contact: np.ndarray  # [N+1, n_faults] bool
    iterations: np.ndarray  # Newton iterations per step


def _fault_terms(faults, ratios, q, qd, theta, omega):
    """Fault force (n,) and Jacobians ∂f/∂q, ∂f/∂q̇ (n×n) on the full model."""
    n = q.size
    f = np.zeros(n)
    Jq = np.zeros((n, n))
    Jd = np.zeros((n, n))
    flags = np.zeros(len(faults), dtype=bool)
    for k, flt in enumerate(faults):
        if not flt.active:
            continue
        d = np.asarray(flt.dofs, dtype=int)
        r = ratios[int(getattr(flt, "rotor", 0))]
        fl, jq, jd = flt.evaluate(q[d][None], qd[d][None], np.array([r * theta]),
                                  np.array([r * omega]))
        f[d] += fl[0]
        Jq[np.ix_(d, d)] += jq[0]
        Jd[np.ix_(d, d)] += jd[0]
        flags[k] = np.any(fl[0] != 0.0)
    return f, Jq, Jd, flags


def newmark_full(model: RotorModel, dt: float, omega: np.ndarray, theta: np.ndarray,
                 alpha: np.ndarray, *, faults: list | None = None, omega0: float | None = None,
                 beta: float = 0.25, gamma: float = 0.5, rtol: float = 1e-10,
                 max_iter: int = 30) -> NewmarkHistory:
    """Integrate the full model over ``len(omega)`` steps of ``dt``.

    ``omega``, ``theta``, ``alpha``: reference speed, angle and angular
    acceleration at the end of each step (see ``solvers.speed_profile``).
    Starts at rest; ``omega0`` is the speed at t = 0 (default ``omega[0]``).
    """
    faults = list(faults or [])
    M, C, K = model.M, model.C, model.K
    ratios = model.speed_ratios
    n_steps, n = len(omega), model.n_dof
    w0 = float(omega[0] if omega0 is None else omega0)

    def force(w, th, al):
        return model.unbalance_force(ratios * th, ratios * w, ratios * al)

    def step(x_n, v_n, acc_n, h, w, th, al):
        """One Newton-iterated step of size h; None if it does not converge."""
        c0, c1, c2, c3, c4, c5 = newmark_coefficients(h, beta, gamma)
        D = C + model.gyroscopic(w)
        vt = -c1 * x_n - c4 * v_n - c5 * acc_n  # Eq. (4)
        at = -c0 * x_n - c2 * v_n - c3 * acc_n
        F = force(w, th, al)
        x = x_n.copy()
        for it in range(1, max_iter + 1):
            v, acc = vt + c1 * x, at + c0 * x  # Eq. (5)
            fn, Jq, Jd, _ = _fault_terms(faults, ratios, x, v, th, w)
            R = F - M @ acc - D @ v - K @ x - fn  # Eq. (7)
            J = c0 * M + c1 * (D + Jd) + K + Jq
            dx = np.linalg.solve(J, R)  # Eq. (8)
            x += dx
            if np.max(np.abs(dx)) <= rtol * max(np.max(np.abs(x)), 1e-300):
                return x, vt + c1 * x, at + c0 * x, it, 0.0
        return None, x, vt + c1 * x, it, float(np.max(np.abs(dx)))

    q = np.zeros((n_steps + 1, n))
    qd = np.zeros((n_steps + 1, n))
    contact = np.zeros((n_steps + 1, len(faults)), dtype=bool)
    its = np.zeros(n_steps + 1, dtype=int)
    qdd = np.linalg.solve(M, force(w0, 0.0, 0.0))
    w_prev, th_prev = w0, 0.0
    for k in range(n_steps):
        w, th, al = omega[k], theta[k], alpha[k]
        x, v, a, it, res = step(q[k], qd[k], qdd, dt, w, th, al)
        last = (v, a)  # on failure: last iterate's displacement and velocity
        for nsub in (4, 16):  # retry a failed step with substeps
            if x is not None:
                break
            xs, vs, acs = q[k], qd[k], qdd
            alpha_s = (w - w_prev) / dt
            for s in range(nsub):
                tau = (s + 1) * dt / nsub
                ws = w if s == nsub - 1 else w_prev + alpha_s * tau
                ths = th if s == nsub - 1 else th_prev + w_prev * tau + 0.5 * alpha_s * tau**2
                xs, vs, acs, it, res = step(xs, vs, acs, dt / nsub, ws, ths, al)
                if xs is None:
                    last = (vs, acs)
                    break
            x, v, a = xs, vs, acs
        if x is None:
            states = {getattr(f, "name", f"fault{i}"): {
                "q": last[0][np.asarray(f.dofs)].tolist(),
                "qd": last[1][np.asarray(f.dofs)].tolist()} for i, f in enumerate(faults)}
            raise TimeStepConvergenceError(dt * (k + 1), w, res, states)
        q[k + 1], qd[k + 1], qdd = x, v, a
        its[k + 1] = it
        w_prev, th_prev = w, th
        _, _, _, contact[k + 1] = _fault_terms(faults, ratios, x, v, th, w)
    t = dt * np.arange(n_steps + 1)
    return NewmarkHistory(t, q, qd, np.r_[w0, omega], np.r_[0.0, theta], contact, its)
