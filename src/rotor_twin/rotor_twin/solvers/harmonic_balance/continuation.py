"""Pseudo-arclength continuation of harmonic-balance solutions in speed.

State ``y = (z / z_s, Ω / Ω_s)``; predictor along the unit tangent t of
``r(z, Ω) = 0``; corrector: Newton on ``[r(z, Ω); tᵀ(y − y_pred)] = 0`` (the
∂r/∂Ω column is frozen at the last converged point, the z-block is exact).
Step control: ds grows when the corrector needs few iterations, shrinks when
it needs many, and halves on failure down to ``ds_min`` (then the failure is
recorded with its speed and residual). Folds (turning points) are where the
tangent's Ω component changes sign; they are located by a quadratic fit
through the three neighbouring points.

Contact onsets are events: a fault with a contact law (rub, partial rub) gives a
signed margin (> 0 in contact, ``Fault.contact_margin``), and its largest value over a
period changes sign where the orbit grazes the stator. Such a point is non-smooth (the
branch's slope jumps; at grazing on the falling flank the branch turns back in speed
there, a fold with a corner), so a step must not pass over it: when the margin changes
sign between two points, the point where it is zero is located on the branch (secant
in speed on the smooth branch on the side out of contact), inserted, and a turn of the
speed direction across it is reported as a fold *at* that point, never fitted through
the corner.
"""

from __future__ import annotations

import itertools
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rotor_twin.errors import HarmonicBalanceConvergenceError
from rotor_twin.model.bearings import SpeedOutOfRangeError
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
    events: bool = True  # locate contact onsets exactly (never step over them)
    event_tol: float = 1e-9  # |margin| at a located onset, relative to the amplitude scale
    samples_per_period: int = 1024  # time samples for the margins over a period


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
    events: list[dict] = []
    z, w = sol.z.copy(), float(speed_from)
    track = opt.events and any(callable(getattr(f, "contact_margin", None))
                               for f in problem.layout.faults)
    g = _margins(problem, sol, opt.samples_per_period) if track else None
    after_event = None  # y of the last located onset: orient the next tangent away from it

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
            step = ds
            if (w + step * t[-1] * w_s - speed_to) * sign > 0 and t[-1] * sign > 0:
                # the predictor would pass the end: aim at it (speed-dependent bearings
                # may have no coefficients beyond)
                step = max(min(ds, (speed_to - w) / (t[-1] * w_s)), opt.ds_min)
            yp = y + step * t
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
                if track:
                    g = _margins(problem, restart, opt.samples_per_period)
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
        if track:
            g_new = _margins(problem, sol_c, opt.samples_per_period)
            crossed = np.nonzero((np.sign(g) != np.sign(g_new)) & np.isfinite(g)
                                 & np.isfinite(g_new))[0]
            ev = (_locate_onset(problem, y, yc, g, g_new, crossed, z_s, w_s, opt, nopt)
                  if crossed.size else None)
            if ev is not None:
                y_ev, sol_ev, k_ev = ev
                if opt.stability:
                    from rotor_twin.solvers.harmonic_balance.stability import floquet_stability

                    sol_ev.stability = floquet_stability(problem, sol_ev)
                pt = _point(sol_ev, output)
                name = str(getattr(problem.layout.faults[k_ev], "name", k_ev))
                pt.event = f"contact_onset:{name}"
                points.append(pt)
                tangents.append(t)  # the incoming direction (the branch has a corner here)
                events.append({"index": len(points) - 1, "speed": float(sol_ev.speed),
                               "amplitude": pt.amplitude, "kind": "contact_onset",
                               "fault": name, "contact": "begins" if g[k_ev] < 0 else "ends"})
                after_event = y_ev
            g = g_new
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
        if after_event is not None:
            # past a corner the previous tangent may point back into it: orient the new
            # one away from the located onset instead
            t = _tangent(Js, rws, None)
            if t @ (np.r_[z / z_s, w / w_s] - after_event) < 0:
                t = -t
            after_event = None
        else:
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
                  bifurcations=_bifurcations(points), time_s=time.perf_counter() - t_start,
                  events=events)


def _margins(problem, sol: PeriodicSolution, n_per_period: int) -> np.ndarray:
    """Largest contact margin over the period per fault (nan: no contact law)."""
    E = np.exp(1j * np.outer(sol.sample_times(n_per_period), sol.frequencies))
    return _margins_of(problem, E, sol.Q_nl)


def _margins_of(problem, E: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Largest contact margin per fault of the fault-DOF harmonics ``Q`` sampled by ``E``
    (time samples × harmonics)."""
    faults = problem.layout.faults
    out = np.full(len(faults), np.nan)
    q = (E @ Q).real
    for k, f in enumerate(faults):
        fun = getattr(f, "contact_margin", None)
        if callable(fun) and getattr(f, "active", True):
            out[k] = float(np.max(fun(q[:, problem.layout.local[k]])))
    return out


def _locate_onset(problem, y, yc, g0, g1, crossed, z_s, w_s, opt, nopt):
    """The contact onset of a fault whose margin changed sign between branch points ``y``
    and ``yc``. On the side out of contact the fault's force vanishes identically, so
    the branch there is the smooth branch of the problem without it (the linear response
    when it is the only fault): the onset is where that branch's largest margin is zero,
    found by the secant method in speed (Illinois once bracketed) on fixed-speed
    solutions with the fault switched off. This is exact on both sides of the corner a
    grazing point makes; a search along the step would approach it from one side only.
    Returns (y_event, solution, fault index) of the first onset along the step, or
    None."""
    best = None
    for k in crossed:
        fault = problem.layout.faults[int(k)]
        out_y = y if g0[k] < 0 else yc
        w_in = float((yc if g0[k] < 0 else y)[-1] * w_s)
        z_out, w_out = out_y[:-1] * z_s, float(out_y[-1] * w_s)
        others = any(getattr(f, "active", True) for f in problem.layout.faults
                     if f is not fault)
        warm = {"z": z_out}

        def G(w, fault=fault, k=k, others=others, warm=warm):
            fault.active = False
            try:
                if others:
                    sol = problem.solve(w, z0=warm["z"], options=nopt, stability=False,
                                        robust=False)
                else:  # nothing else acts: the linear response on the fault DOFs
                    lin = problem.cache.get(w)
                    sol = problem.make_solution(problem.pack(lin.Q_lin_nl), w, lin,
                                                np.zeros_like(lin.Q_lin_nl), 0, 0.0, 0.0)
            finally:
                fault.active = True
            warm["z"] = sol.z
            return float(_margins(problem, sol, opt.samples_per_period)[k]), sol

        span = max(abs(w_in - w_out), 1e-6 * w_s)
        tol = opt.event_tol * z_s
        try:
            a, (fa, _) = w_out, G(w_out)
            b = w_in if abs(w_in - w_out) > 1e-12 * w_s else w_out + span
            fb, sol_b = G(b)
            bracket = np.sign(fa) != np.sign(fb)
            side = 0
            for _ in range(60):
                if abs(fb) <= tol:
                    break
                if bracket:  # Illinois
                    c = b - fb * (b - a) / (fb - fa)
                    fc, sol_c = G(c)
                    if np.sign(fc) == np.sign(fb):
                        b, fb, sol_b = c, fc, sol_c
                        if side == 1:
                            fa *= 0.5
                        side = 1
                    else:
                        a, fa = b, fb
                        b, fb, sol_b = c, fc, sol_c
                        side = -1 if side == 1 else side
                    continue
                c = b - fb * (b - a) / (fb - fa) if fb != fa else b + span
                c = float(np.clip(c, b - 4 * span, b + 4 * span))  # no wild secant steps
                if c <= 0:
                    break
                fc, sol_c = G(c)
                if np.sign(fc) != np.sign(fb):
                    a, fa, bracket = b, fb, True
                else:
                    a, fa = b, fb
                b, fb, sol_b = c, fc, sol_c
        except HarmonicBalanceConvergenceError:
            continue
        if abs(fb) > max(tol, 1e-6 * z_s) or abs(b - w_out) > 10 * span + 1e-9 * w_s:
            continue
        try:  # a solution of the whole problem (the fault is on, its force is zero here)
            sol = problem.solve(b, z0=sol_b.z, options=nopt, stability=False, robust=False)
        except HarmonicBalanceConvergenceError:
            continue
        y_ev = np.r_[sol.z / z_s, sol.speed / w_s]
        dist = float(np.linalg.norm(y_ev - y))
        if best is None or dist < best[0]:
            best = (dist, y_ev, sol, int(k))
    return None if best is None else best[1:]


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
        try:
            lin = problem.cache.get(w)
        except SpeedOutOfRangeError as exc:  # a bearing table ends here: step back
            raise HarmonicBalanceConvergenceError(w, res, it, str(exc)) from None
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
    """Turning points: at a located contact onset whose neighbours both lie on one side
    of it in speed (a corner), and elsewhere where the tangent's speed component
    changes sign (smooth folds, fitted); sign changes next to an onset belong to its
    corner (the tangents there are one-sided)."""
    out = []
    ev = [e for e in range(1, len(points) - 1) if points[e].event]
    for e in ev:
        a, b = points[e - 1].speed - points[e].speed, points[e + 1].speed - points[e].speed
        if a * b > 0:
            out.append(_corner_fold(points, e, is_max=a < 0))
    for i in range(1, len(points) - 1):
        a, b = tangents[i - 1][-1], tangents[i][-1]
        c = tangents[i + 1][-1]
        if np.sign(b) != np.sign(c) and b != 0:
            j = i + 1
        elif np.sign(a) != np.sign(b):
            j = i
        else:
            continue
        if any(abs(f["index"] - j) <= 1 for f in out) or any(abs(e - j) <= 2 for e in ev):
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
    return sorted(out, key=lambda f: f["index"])


def _corner_fold(points: list[BranchPoint], e: int, is_max: bool) -> dict:
    """A turning point at a located contact onset (non-smooth: the branch has a corner
    there): the speed and amplitude of the onset point itself."""
    before, after = points[e - 1], points[e + 1]
    stable_side, other = (before, after) if is_max else (after, before)
    if stable_side.stable is False and other.stable:
        stable_side, other = other, stable_side
    kind = "jump_down" if other.amplitude < stable_side.amplitude else "jump_up"
    p = points[e]
    return {"index": e, "speed": float(p.speed), "amplitude": float(p.amplitude), "kind": kind,
            "turn": "max_speed" if is_max else "min_speed", "non_smooth": True,
            "at": p.event}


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
