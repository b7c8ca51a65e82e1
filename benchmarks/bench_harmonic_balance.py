"""Harmonic balance against Newmark (the paper's Tables 2 and 5, in kind).

Run:  MPLBACKEND=Agg PYTHONPATH=src/rotor_twin python benchmarks/bench_harmonic_balance.py
Prints, side by side: HB steady state per speed point, Newmark (full and CMS
5/10/20 modes) to steady state, their accuracy against full Newmark, the time
per continuation point and full sweeps of the two-span rotor. Wall times on
this (shared, 2-core) machine; the ratios are what compare with the paper.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np
from rotor_twin.io.rotor_file import load_model
from rotor_twin.solvers.harmonic_balance.api import problem_for, resolve_faults, sweep
from rotor_twin.solvers.harmonic_balance.harmonics import (
    box,
    collapse_to_one_frequency,
    single_frequency,
)

ROOT = Path(__file__).resolve().parents[1]
warnings.filterwarnings("ignore", message="time step")


def best_of(fn, n=5):
    out, t = None, []
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        t.append(time.perf_counter() - t0)
    return out, min(t)


def hb_point_time(model, objs, hset, speed, n=15, generic_fft=False, n_modes=None):
    """Cold steady state at a new speed each time: condensation + Newton (+ stability).
    ``generic_fft``: a 1-D set through the n-D complex-FFT path and the complex
    block Jacobian (the code path before the real-FFT / compiled assembly).
    ``n_modes``: HB on the Craig–Bampton model (the one Newmark CMS-n integrates)."""
    if generic_fft:
        from rotor_twin.solvers.harmonic_balance.condensation import LinearStructure
        from rotor_twin.solvers.harmonic_balance.solve import HarmonicBalanceProblem

        prob = HarmonicBalanceProblem(LinearStructure.from_rotor_model(model), objs, hset)
        prob.aft.real_fft = False
    else:
        prob = problem_for(model, objs, hset, n_modes)
    from rotor_twin.solvers.harmonic_balance.stability import floquet_stability

    prob.solve(speed * 0.999)  # compile / warm caches of the problem (not of the speed)
    times, times_nostab, sol = [], [], None
    for k in range(n):  # back to back, as the Newmark runs are timed
        w = speed * (1 + 1e-7 * (k + 1))
        t0 = time.perf_counter()
        sol = prob.solve(w, stability=False)
        times_nostab.append(time.perf_counter() - t0)
    for k in range(max(3, n // 5)):
        w = speed * (1 + 1e-7 * (n + k + 1))
        t0 = time.perf_counter()
        sol = prob.solve(w, stability=False)
        sol.stability = floquet_stability(prob, sol)
        times.append(time.perf_counter() - t0)
    return sol, min(times_nostab), min(times)


def newmark_runs(model, objs, speed, duration, steps_per_rev, out_node, period):
    from rotor_twin.solvers.time_response import simulate

    rows = {}
    for n_modes in (None, 20, 10, 5):
        simulate(model, speed, 2 * period, faults=objs, nodes=[out_node], n_modes=n_modes,
                 steps_per_rev=steps_per_rev)  # compile
        r, t = best_of(lambda nm=n_modes: simulate(model, speed, duration, faults=objs,
                                                   nodes=[out_node], n_modes=nm,
                                                   steps_per_rev=steps_per_rev), n=2)
        sel = r.t > r.t[-1] - period + 1e-12
        rows[n_modes] = (t, r, sel)
    return rows


def lines(r, sel, col, freqs):
    tw, x = r.t[sel], r.outputs[sel, col]
    return np.array([(2 if f > 0 else 1) * np.mean(x * np.exp(-1j * f * tw)) for f in freqs])


def table_two_span():
    m = load_model(ROOT / "config" / "two_span.yaml")
    _, objs = resolve_faults(m, ["rub"])
    w, i24 = 450.0, m.node_index(24)
    print("\n=== Table 2 in kind: two-span rotor, full annular rub at node 24, 450 rad/s, "
          "kc = 1e9 N/m ===")
    T = 2 * np.pi / w
    nm = newmark_runs(m, objs, w, 0.4, 200, "24", 4 * T)
    _, r_full, s_full = nm[None]
    ref = np.hypot(r_full.outputs[s_full, 0], r_full.outputs[s_full, 1]).max()
    print(f"{'method':34s} {'time (s)':>10s} {'radius (µm)':>12s} {'err vs full NM':>15s}")
    for n_modes in (5, 10, 20, None):
        t, r, sel = nm[n_modes]
        rad = np.hypot(r.outputs[sel, 0], r.outputs[sel, 1]).max()
        name = "Newmark full (120 DOF)" if n_modes is None else f"Newmark CMS {n_modes} modes"
        print(f"{name + ', 0.4 s (29 rev)':34s} {t:10.3f} {rad * 1e6:12.3f} "
              f"{abs(rad / ref - 1) * 100:14.3f}%")
    hb = {}
    for H in (1, 3, 5):
        sol, tn, ts = hb_point_time(m, objs, single_frequency(H), w)
        rad = sol.max_radius(i24)
        hb[H] = ts
        print(f"{f'HB H={H} (no stability / with)':34s} {tn:10.4f} {rad * 1e6:12.3f} "
              f"{abs(rad / ref - 1) * 100:14.3f}%   with Floquet: {ts:.4f} s, "
              f"{sol.stability.kind}")
    print(f"paper: CMS 5/10/20 = 14.08/16.11/19.76 s, IHB 0.29 s (ratio CMS-10/IHB = "
          f"{16.11 / 0.29:.0f}); here CMS-10/HB(H=3, with stability) = "
          f"{nm[10][0] / hb[3]:.0f}")


def table_dual_rotor():
    m = load_model(ROOT / "config" / "dual_rotor.yaml")
    over = {"partial_rub": {"contact_stiffness_n_per_m": 1e6}}
    _, objs = resolve_faults(m, ["partial_rub"], over)
    w = 100.0
    print("\n=== Table 5 in kind: dual rotor, partial rub at node 12 (0–90°), ω1 = 100 rad/s, "
          "ω2 = 1.4 ω1 ===")
    print("(kc = 1e6 N/m: with the case file's assumed 1e9 N/m there is no bounded periodic "
          "response at this speed; Newmark diverges as well)")
    T = 2 * np.pi * 5 / w
    nm = newmark_runs(m, objs, w, 2.0, 200, "4", 2 * T)
    _, r_full, s_full = nm[None]
    h25 = box((3, 3), (1.0, 1.4))
    f = h25.frequencies(w)
    ref = lines(r_full, s_full, 0, f)
    lead = np.argsort(-np.abs(ref))[:2]
    print(f"{'method':40s} {'time (s)':>10s} {'lines ω2, ω1 at node 4 (µm)':>34s} "
          f"{'max err':>8s}")
    for n_modes in (5, 10, 20, None):
        t, r, sel = nm[n_modes]
        L = lines(r, sel, 0, f)
        err = np.max(np.abs(np.abs(L[lead]) / np.abs(ref[lead]) - 1))
        name = "Newmark full (56 DOF)" if n_modes is None else f"Newmark CMS {n_modes} modes"
        print(f"{name + ', 2 s (6 common periods)':40s} {t:10.3f} "
              f"{' '.join(f'{abs(v) * 1e6:9.3f}' for v in L[lead]):>34s} {err * 100:7.2f}%")
    i4 = m.node_index(4)
    out, out_nostab = {}, {}
    h1 = collapse_to_one_frequency(h25)
    for name, hs, generic, k in (
            ("HB 2-D torus, 25 terms (R=3)", h25, False, None),
            ("HB 1-D ω1/5, 25 terms, generic FFT", h1, True, None),
            ("HB 1-D base ω1/5, 25 terms", h1, False, None),
            ("HB 1-D base ω1/5, 25 terms, on CMS-10", h1, False, 10),
            ("HB 1-D base ω1/5, 25 terms, on CMS-20", h1, False, 20),
            ("HB 2-D torus, 61 terms (R=5)", box((5, 5), (1.0, 1.4)), False, None)):
        sol, tn, ts = hb_point_time(m, objs, hs, w, generic_fft=generic, n_modes=k)
        X = sol.harmonics([4 * i4])[:, 0]
        if hs.n_base == 1:
            idx = [hs.position([int(k)]) for k in h25.indices[lead] @ np.array([5, 7])]
        else:
            idx = [hs.position(h25.indices[k]) for k in lead]
        err = np.max(np.abs(np.abs(X[idx]) / np.abs(ref[lead]) - 1))
        out[name] = ts
        out_nostab[name] = tn
        print(f"{name:42s} {ts:8.4f} {' '.join(f'{abs(v) * 1e6:9.3f}' for v in X[idx]):>34s} "
              f"{err * 100:7.2f}%   (no stability {tn:.4f} s, {sol.stability.kind})")
    t10 = nm[10][0]
    print(f"paper: CMS 5/10/20 = 6.49/8.85/10.48 s, IHB(25) 34.7 s (HB 3.9x SLOWER than "
          f"CMS-10); here CMS-10 (2 s) / HB(25 terms) = "
          f"{t10 / out['HB 2-D torus, 25 terms (R=3)']:.1f}x (torus), "
          f"{t10 / out['HB 1-D base ω1/5, 25 terms']:.1f}x (1-D)")
    t2, t1 = "HB 2-D torus, 25 terms (R=3)", "HB 1-D base ω1/5, 25 terms"
    condensation_times(m, objs, h1, w)
    steady_state_ratio(m, objs, w, {"torus": out_nostab[t2], "1-D": out_nostab[t1],
                                    "1-D + Floquet": out[t1],
                                    "1-D on CMS-10": out_nostab[t1 + ", on CMS-10"],
                                    "1-D on CMS-20": out_nostab[t1 + ", on CMS-20"]})


def condensation_times(m, objs, hset, w, n=200):
    """Condensation of the linear part at one new speed (all harmonics): exact
    (banded LUs of the full model) against the Craig–Bampton models."""
    from rotor_twin.solvers.harmonic_balance.condensation import condense

    parts = []
    for k in (None, 10, 20):
        st = problem_for(m, objs, hset, k).structure
        nl = np.unique(np.concatenate([f.dofs for f in objs]))
        condense(st, nl, hset, w)
        t = []
        for j in range(n):
            t0 = time.perf_counter()
            condense(st, nl, hset, w * (1 + 1e-7 * (j + 1)))
            t.append(time.perf_counter() - t0)
        name = f"exact ({st.n_dof} DOF)" if k is None else f"CMS-{k} ({st.n_dof} coordinates)"
        parts.append(f"{name} {min(t) * 1e6:.0f} µs")
    print(f"condensation per speed ({hset.n_harmonics} harmonics, best of {n}): "
          + "; ".join(parts))


def settling_time(r, period, tol=0.01):
    """Time after which every common-period maximum of the node-4 orbit radius
    stays within ``tol`` of the final one (the envelope, measured)."""
    rad = np.hypot(r.outputs[:, 0], r.outputs[:, 1])
    n = int(round(r.t[-1] / period))
    env = np.array([rad[(r.t >= k * period) & (r.t < (k + 1) * period)].max()
                    for k in range(n)])
    bad = np.flatnonzero(np.abs(env / env[-1] - 1) > tol)
    return (bad[-1] + 2 if len(bad) else 1) * period


def steady_state_ratio(m, objs, w, t_hb):
    """'To steady state' for Newmark = from rest until the node-4 envelope stays
    within 1 % of its final value (measured on a 40-period run), then the wall
    time of a run of exactly that length (the call: reduction, factorisation and
    stepping; and the stepping alone, ``TimeResponse.stepping_time_s``), against
    the HB steady states ``t_hb`` {name: wall time of a cold solve at a new
    speed: condensation + Newton; the problem's speed-independent setup, like
    the compiled kernels, is reused by both}."""
    from rotor_twin.solvers.time_response import simulate

    T = 2 * np.pi * 5 / w
    print("\nto steady state (envelope within 1 % of the final amplitude, measured):")
    like = {}
    for n_modes in (10, 20, None):
        long = simulate(m, w, 40 * T, faults=objs, nodes=["4"], n_modes=n_modes,
                        steps_per_rev=200)
        ts = settling_time(long, T)
        runs = [simulate(m, w, ts, faults=objs, nodes=["4"], n_modes=n_modes,
                         steps_per_rev=200) for _ in range(7)]
        t = min(r.wall_time_s for r in runs)
        t_step = min(r.stepping_time_s for r in runs)
        name = "full" if n_modes is None else f"CMS-{n_modes}"
        vs = "; ".join(f"/ HB {k} {v * 1e3:.2f} ms = {t / v:.2f}x" for k, v in t_hb.items())
        print(f"  Newmark {name:7s}: settles after {ts:.2f} s simulated; wall {t * 1e3:7.2f} ms "
              f"(stepping alone {t_step * 1e3:.2f} ms); {vs}")
        if f"1-D on {name}" in t_hb:
            like[name] = (t / t_hb[f"1-D on {name}"], t_step / t_hb[f"1-D on {name}"])
    print("  like for like (the same reduced model): "
          + "; ".join(f"Newmark {k} to steady state / HB 1-D on {k} = {a:.1f}x "
                      f"(stepping alone: {b:.1f}x)" for k, (a, b) in like.items()))


def dual_run_up():
    m = load_model(ROOT / "config" / "dual_rotor.yaml")
    from rotor_twin.solvers.harmonic_balance.api import run_up

    print("\n=== Fig. 4(b) in kind: dual rotor run-up ω1 = 50–350 rad/s, node 4, 25 terms ===")
    for torus, name in ((False, "1-D base ω1/5 (default)"), (True, "2-D torus 64²")):
        run_up(m, np.linspace(99.0, 101.0, 3), ["partial_rub"], node=4, torus=torus)  # warm
        for n in (101, 201):
            t0 = time.perf_counter()
            br = run_up(m, np.linspace(50.0, 350.0, n), ["partial_rub"], node=4, torus=torus)
            t = time.perf_counter() - t0
            miss = [round(f["speed"], 1) for f in br.failures]
            print(f"{name}, {n} fixed speeds: {len(br.points)} converged in {t:.2f} s "
                  f"({t / n * 1e3:.1f} ms/speed); unconverged ({len(miss)}): {miss}")


def sweeps():
    m = load_model(ROOT / "config" / "two_span.yaml")
    print("\n=== Sweeps of the two-span rotor (rub at node 24, kc = 1e9 N/m, H = 3) ===")
    sweep(m, 400.0, 450.0, ["rub"], node=24, harmonics=3)  # warm
    for a, b in ((10.0, 1000.0), (300.0, 800.0)):
        t0 = time.perf_counter()
        br = sweep(m, a, b, ["rub"], node=24, harmonics=3)
        t = time.perf_counter() - t0
        n = len(br.points)
        folds = ", ".join(f"{f['kind']} {f['speed']:.1f}" for f in br.folds)
        print(f"arc-length {a:g}–{b:g} rad/s: {n} points in {t:.2f} s "
              f"({t / n * 1e3:.1f} ms/point incl. Floquet); folds: {folds}; "
              f"unconverged: {len(br.failures)}")
    # 200 fixed speeds with warm starts (an up-sweep; it jumps at the fold)
    _, objs = resolve_faults(m, ["rub"])
    prob = problem_for(m, objs, single_frequency(3))
    speeds = np.linspace(5.0, 1000.0, 200)
    t0 = time.perf_counter()
    z = None
    from rotor_twin.errors import HarmonicBalanceConvergenceError

    for w in speeds:
        try:
            s = prob.solve(w, z0=z)
        except HarmonicBalanceConvergenceError:  # the jump at the fold: from the linear guess
            s = prob.solve(w)
        z = s.z
    t = time.perf_counter() - t0
    print(f"200-point up-sweep 5–1000 rad/s (fixed speeds, warm start, with Floquet): "
          f"{t:.2f} s ({t / 200 * 1e3:.1f} ms/point); goal < 2 s")


if __name__ == "__main__":
    import sys

    parts = sys.argv[1:] or ["two_span", "dual", "sweeps", "dual_run_up"]
    for name, fn in (("two_span", table_two_span), ("dual", table_dual_rotor),
                     ("sweeps", sweeps), ("dual_run_up", dual_run_up)):
        if name in parts:
            fn()
