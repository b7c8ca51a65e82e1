"""Pseudo-arclength continuation of harmonic-balance solutions in speed.

State ``y = (z / z_s, Ω / Ω_s)``; predictor along the unit tangent t of
``r(z, Ω) = 0``; corrector: Newton on ``[r(z, Ω); tᵀ(y − y_pred)] = 0`` (the
∂r/∂Ω column is frozen at the last converged point, the z-block is exact).
Step control: ds grows when the corrector needs few iterations, shrinks when
it needs many, and halves on failure down to ``ds_min`` (then the failure is
recorded with its speed and residual). Folds (turning points) are where the
tangent's Ω component changes sign; they are located by a quadratic fit
through the three neighbouring points.
"""

from __future__ import annotations

import itertools
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rotor_twin.errors import HarmonicBalanceConvergenceError
from rotor_twin.solvers.harmonic_balance.results import Branch, BranchPoint, PeriodicSolution
from rotor_twin.solvers.harmonic_balance.solve import (
    HarmonicBalanceProblem,
    NewtonOptions,
)


@dataclass
class ContinuationOptions:
    ds: float = 0.01  # initial step (scaled arclength)
    ds_min: float = 1e-4
    ds_max: float = 0.1
    max_points: int = 2000
    target_iterations: int = 5
    max_corrector_iterations: int = 12
    tol: float = 1e-8
    stability: bool = True
    amplitude_scale: float = 0.0  # typical |z| (m) for scaling; default |z| at the start
    skip_gaps: bool = True  # after a failure, restart further on (the gap is reported)
    gap_step: float = 0.005  # restart trials at k·gap_step·|to − from|, k = 1..8


def _tangent(J: np.ndarray, r_w: np.ndarray, prev: np.ndarray | None) -> np.ndarray:
    """Unit null vector of [J, r_Ω] (scaled), oriented like ``prev``."""
    n = J.shape[0]
    A = np.zeros((n + 1, n + 1))
    A[:n, :n], A[:n, n] = J, r_w
    A[n] = prev if prev is not None else np.r_[np.zeros(n), 1.0]
    b = np.zeros(n + 1)
    b[n] = 1.0
    t = np.linalg.solve(A, b)
    t /= np.linalg.norm(t)
    if prev is not None and t @ prev < 0:
        t = -t
    return t


def continue_branch(problem: HarmonicBalanceProblem, speed_from: float, speed_to: float,
                    output: Callable[[PeriodicSolution], float], *,
                    options: ContinuationOptions | None = None, z0: np.ndarray | None = None,
                    progress: bool = False, label: str = "") -> Branch:
    """Follow the branch from ``speed_from`` toward ``speed_to`` (through folds).

    ``output(solution)`` is the amplitude recorded per point (e.g. the orbit
    radius at a node). Every point carries converged/residual/stability.
    """
    opt = options or ContinuationOptions()
    nopt = NewtonOptions(tol=opt.tol)
    t_start = time.perf_counter()
    sign = 1.0 if speed_to >= speed_from else -1.0
    w_s = abs(speed_to - speed_from) or 1.0
    lo = min(speed_from, speed_to)
    bar = _progress(progress, label, speed_from, speed_to)

    sol = problem.solve(speed_from, z0=z0, options=nopt, stability=opt.stability)
    z_s = max(float(np.abs(sol.z).max()), opt.amplitude_scale, 1e-30)
    points = [_point(sol, output)]
    failures: list[dict] = []
    z, w = sol.z.copy(), float(speed_from)

    def scaled_jac(zc, wc):
        lin = problem.cache.get(wc, derivative=True)
        r, J, F = problem.residual(zc, wc, True, lin)
        r_w = problem.residual_dspeed(zc, wc)
        scale = problem.force_scale(lin, F)
        return r / scale, J * z_s / scale, r_w * w_s / scale, scale

    _, Js, rws, fscale = scaled_jac(z, w)
    t = _tangent(Js, rws, None)
    if t[-1] * sign < 0:
        t = -t
    ds = opt.ds
    tangents = [t]
    while len(points) < opt.max_points:
        y = np.r_[z / z_s, w / w_s]
        ok = False
        while ds >= opt.ds_min:
            yp = y + ds * t
            try:
                yc, its, sol_c = _correct(problem, yp, t, z_s, w_s, rws, fscale, opt)
                ok = True
                break
            except HarmonicBalanceConvergenceError as exc:
                last = exc
                ds *= 0.5
        if not ok:
            corner = _through_corner(problem, y, t, points, z_s, w_s, rws, fscale, opt)
            if corner is None:
                failure = {"speed": last.speed, "residual": last.residual,
                           "message": str(last)}
                failures.append(failure)
                restart = (_skip_gap(problem, w, sign, w_s, nopt, opt, z)
                           if opt.skip_gaps else None)
                if restart is None:
                    break
                failure["restarted_at"] = restart.speed
                z, w = restart.z.copy(), restart.speed
                if opt.stability:
                    from rotor_twin.solvers.harmonic_balance.stability import floquet_stability

                    restart.stability = floquet_stability(problem, restart)
                points.append(_point(restart, output))
                points[-1].gap_before = True
                _, Js, rws, fscale = scaled_jac(z, w)
                t = _tangent(Js, rws, None)
                if t[-1] * sign < 0:
                    t = -t
                tangents.append(t)
                ds = opt.ds
                if (sign > 0 and w >= speed_to) or (sign < 0 and w <= speed_to):
                    break
                continue
            yc, its, sol_c, t = corner
            ds = opt.ds
        z_new, w_new = yc[:-1] * z_s, yc[-1] * w_s
        if (w_new - speed_to) * sign > 0 and (w - speed_to) * sign < 0:
            # land on the end speed exactly (interpolated start, Newton at fixed speed)
            frac = (speed_to - w) / (w_new - w)
            try:
                sol_c = problem.solve(speed_to, z0=z + frac * (z_new - z), options=nopt,
                                      stability=False)
                z_new, w_new = sol_c.z, float(speed_to)
            except HarmonicBalanceConvergenceError:
                pass
        z, w = z_new, w_new
        if opt.stability:
            from rotor_twin.solvers.harmonic_balance.stability import floquet_stability

            sol_c.stability = floquet_stability(problem, sol_c)
        points.append(_point(sol_c, output))
        _, Js, rws, fscale = scaled_jac(z, w)
        t = _tangent(Js, rws, t)
        tangents.append(t)
        if its <= opt.target_iterations - 2:
            ds *= 2.0
        elif its <= opt.target_iterations:
            ds *= 1.3
        elif its > opt.target_iterations + 3:
            ds *= 0.5
        ds = min(ds, opt.ds_max)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"{w:.1f} rad/s")
        if (sign > 0 and w >= speed_to) or (sign < 0 and w <= speed_to) or w < lo - 0.5 * w_s:
            break
    if bar is not None:
        bar.close()
    folds = _folds(points, tangents)
    return Branch(points=points, folds=folds, failures=failures, node_label=label,
                  bifurcations=_bifurcations(points), time_s=time.perf_counter() - t_start)


def _skip_gap(problem, w, sign, w_s, nopt, opt, z_last=None):
    """Restart past a region where the corrector fails: at speeds further
    along, Newton from the last converged state, then from the linear
    response (no homotopy: a band without a periodic response on the torus,
    e.g. a quasi-periodic or chaotic one, must not cost seconds per probe);
    the first that converges restarts the branch."""
    quick = NewtonOptions(tol=nopt.tol, max_iter=20)
    for k in range(1, 9):
        w_try = w + sign * k * opt.gap_step * w_s
        if w_try <= 0:
            return None
        for start in ([z_last] if z_last is not None else []) + [None]:
            try:
                return problem.solve(w_try, z0=start, options=quick, stability=False,
                                     robust=False)
            except HarmonicBalanceConvergenceError:
                continue
    return None


def _through_corner(problem, y, t, points, z_s, w_s, rws, scale, opt):
    """Non-smooth turning point (e.g. a contact branch meeting the no-contact
    branch at grazing): the branch continues with the speed direction
    reversed. Try the tangent with its Ω component flipped; accept a point
    that moves away from the previous one."""
    if len(points) < 2:
        return None
    t_ref = t.copy()
    t_ref[-1] = -t_ref[-1]
    t_ref /= np.linalg.norm(t_ref)
    prev = points[-2].solution
    y_prev = np.r_[prev.z / z_s, prev.speed / w_s]
    d0 = np.linalg.norm(y - y_prev)
    for ds in (10 * opt.ds_min, 100 * opt.ds_min, 0.1 * opt.ds_max):
        try:
            yc, its, sol = _correct(problem, y + ds * t_ref, t_ref, z_s, w_s, rws, scale, opt)
        except HarmonicBalanceConvergenceError:
            continue
        if np.linalg.norm(yc - y_prev) > d0 and np.linalg.norm(yc - y) > 0.5 * ds:
            return yc, its, sol, t_ref
    return None


def _correct(problem, yp, t, z_s, w_s, rws, scale, opt):
    y = yp.copy()
    res = np.inf
    for it in range(1, opt.max_corrector_iterations + 1):
        z, w = y[:-1] * z_s, y[-1] * w_s
        if w <= 0:
            raise HarmonicBalanceConvergenceError(w, res, it, "speed left the positive range")
        lin = problem.cache.get(w)
        r, J, F = problem.residual(z, w, True, lin)
        if not np.all(np.isfinite(r)):
            raise HarmonicBalanceConvergenceError(w, res, it, "fault forces not finite here")
        res = np.abs(r).max() / max(scale, problem.force_scale(lin, F))
        g = t @ (y - yp)
        if res < opt.tol and abs(g) < 1e-9:
            sol = problem.make_solution(z, w, lin, F, it, res, 0.0)
            return y, it, sol
        n = len(z)
        A = np.zeros((n + 1, n + 1))
        A[:n, :n] = J * z_s / scale
        A[:n, n] = rws
        A[n] = t
        try:
            dy = -np.linalg.solve(A, np.r_[r / scale, g])
        except np.linalg.LinAlgError:
            raise HarmonicBalanceConvergenceError(w, res, it,
                                                  "singular extended Jacobian") from None
        y = y + dy
        if not np.all(np.isfinite(y)):
            break
    raise HarmonicBalanceConvergenceError(y[-1] * w_s, res, opt.max_corrector_iterations,
                           "corrector did not converge")


def _point(sol: PeriodicSolution, output) -> BranchPoint:
    st = sol.stability
    return BranchPoint(speed=sol.speed, solution=sol, converged=sol.converged,
                       residual=sol.residual, stable=None if st is None else st.stable,
                       kind="unknown" if st is None else st.kind, amplitude=float(output(sol)))


def _folds(points: list[BranchPoint], tangents: list[np.ndarray]) -> list[dict]:
    out = []
    for i in range(1, len(points) - 1):
        a, b = tangents[i - 1][-1], tangents[i][-1]
        c = tangents[i + 1][-1]
        if np.sign(b) != np.sign(c) and b != 0:
            j = i + 1
        elif np.sign(a) != np.sign(b):
            j = i
        else:
            continue
        if any(abs(f["index"] - j) <= 1 for f in out):
            continue
        k = int(np.clip(j, 1, len(points) - 2))
        s = np.array([-1.0, 0.0, 1.0])
        wv = np.array([points[k + d].speed for d in (-1, 0, 1)])
        av = np.array([points[k + d].amplitude for d in (-1, 0, 1)])
        cw = np.polyfit(s, wv, 2)
        ca = np.polyfit(s, av, 2)
        s0 = float(np.clip(-cw[1] / (2 * cw[0]), -1, 1)) if cw[0] != 0 else 0.0
        w0, a0 = float(np.polyval(cw, s0)), float(np.polyval(ca, s0))
        is_max = cw[0] < 0  # Ω has a local maximum: reached sweeping up
        before, after = points[k - 1], points[k + 1]
        stable_side, other = (before, after) if is_max else (after, before)
        if stable_side.stable is False and other.stable:
            stable_side, other = other, stable_side
        kind = "jump_down" if other.amplitude < stable_side.amplitude else "jump_up"
        out.append({"index": j, "speed": w0, "amplitude": a0, "kind": kind,
                    "turn": "max_speed" if is_max else "min_speed"})
    return out


def _bifurcations(points: list[BranchPoint]) -> list[dict]:
    out = []
    for a, b in itertools.pairwise(points):
        if a.stable is None or b.stable is None or a.stable == b.stable:
            continue
        kind = b.kind if a.stable else a.kind
        out.append({"speed": 0.5 * (a.speed + b.speed), "kind": kind,
                    "change": "loses stability" if a.stable else "regains stability"})
    return out


def _progress(enabled: bool, label: str, a: float, b: float):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(desc=label or f"continuation {a:g}->{b:g} rad/s", unit="pt",
                file=sys.stderr, leave=False)


def fixed_speed_sweep(problem: HarmonicBalanceProblem, speeds,
                      output: Callable[[PeriodicSolution], float], *, stability: bool = False,
                      max_iter: int = 20, tol: float = 1e-8, progress: bool = False,
                      label: str = "") -> Branch:
    """Steady states at the given speeds in order (a run-up or run-down).

    Each speed starts Newton from a secant extrapolation of the last two
    converged states, then from the last state, then from the linear response
    (no homotopy). A speed where all fail is recorded in ``failures`` (speed,
    residual) and the next point is marked ``gap_before``: these are bands with
    no periodic response on the torus (quasi-periodic or chaotic motion, which
    Newmark confirms), not bridged. Follows the stable branch through a
    hysteresis region and jumps at its end, like a slow run-up.
    """
    nopt = NewtonOptions(tol=tol, max_iter=max_iter)
    t_start = time.perf_counter()
    speeds = np.asarray(speeds, float)
    bar = _progress(progress, label, float(speeds[0]), float(speeds[-1]))
    points: list[BranchPoint] = []
    failures: list[dict] = []
    hist: list[tuple[float, np.ndarray]] = []
    gap = False
    for w in speeds:
        starts = []
        if len(hist) == 2:
            (w0, z0), (w1, z1) = hist
            starts.append(z1 + (w - w1) / (w1 - w0) * (z1 - z0))
        if hist:
            starts.append(hist[-1][1])
        starts.append(None)
        sol, last = None, None
        for z0 in starts:
            try:
                sol = problem.solve(float(w), z0=z0, options=nopt, stability=False,
                                    robust=False)
                break
            except HarmonicBalanceConvergenceError as exc:
                last = exc
        if bar is not None:
            bar.update(1)
        if sol is None:
            failures.append({"speed": float(w), "residual": last.residual, "message": str(last)})
            hist, gap = [], True
            continue
        if stability:
            from rotor_twin.solvers.harmonic_balance.stability import floquet_stability

            sol.stability = floquet_stability(problem, sol)
        points.append(_point(sol, output))
        points[-1].gap_before = gap and len(points) > 1
        gap = False
        hist = (hist + [(float(w), sol.z)])[-2:]
    if bar is not None:
        bar.close()
    return Branch(points=points, folds=[], failures=failures, node_label=label,
                  bifurcations=[], time_s=time.perf_counter() - t_start)
