"""Time-domain benchmark: the paper's Table 2 and Table 5 in kind (prints figures).

Run:  PYTHONPATH=src/rotor_twin python benchmarks/bench_time_domain.py [--quick]

"To steady state" (the paper does not say how long it integrated): a fixed
number of revolutions from rest at 100 steps per revolution of the reference
rotor, long enough for the transient to decay — case A: 100 revolutions (the
linear transient is below 1e-4 of the orbit after ~20); case B: 150 inner
revolutions = 30 base periods of ω1/5 (transient ~1e-3 of the orbit).
Timings are of the stepping loop on one core (kernel compiled and loaded
first); the paper's are on a 2.83 GHz PC of 2014, so compare ratios.

Case B uses the rotor file's partial rub (node 12, 0–90°, edges smoothed over
``arc_edge_deg``) with Newmark γ = 0.6, β = 0.3025 for every method: the arc-edge
impacts make average acceleration (γ = 1/2) drift up (docs/faults.md).
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np
from rotor_twin.errors import TimeStepConvergenceError
from rotor_twin.io.rotor_file import load_model
from rotor_twin.solvers.time_response import simulate

ROOT = Path(__file__).resolve().parents[1]
PAPER = {"A": {5: 14.08, 10: 16.11, 20: 19.76, "IHB": 0.29},
         "B": {5: 6.49, 10: 8.85, 20: 10.48, "IHB": 34.7}}
ROSS_US_PER_STEP_24_MODES = 30.0  # docs/peer-figures.md (25-90 µs measured)


def steady_error(r, ref, node):
    a, b = r.steady_state(), ref.steady_state()
    return abs(a.max_radius(node) - b.max_radius(node)) / b.max_radius(node)


def trace_error(r, ref):
    return float(np.abs(r.outputs[:, :2] - ref.outputs[:, :2]).max()
                 / np.abs(ref.outputs[:, :2]).max())


def case(label, path, fault, node, speed, revs, quick, gamma=0.5):
    m = load_model(ROOT / "config" / path)
    T = revs * 2 * np.pi / speed
    print(f"\n== case {label}: {m.name}, {fault} at node {node}, {speed:g} rad/s, "
          f"{revs} reference revolutions ({T:.3f} s), 100 steps/rev, Newmark gamma "
          f"{gamma:g} ==")
    kw = {"faults": [fault], "nodes": [node], "steps_per_rev": 100, "gamma": gamma,
          "beta": 0.25 * (gamma + 0.5) ** 2}
    simulate(m, speed, 0.01, n_modes=5, **kw)  # load compiled kernel
    runs = {}
    todo = ([("reference", {"method": "reference"})] if not quick else []) + \
        [("full", {"n_modes": None})] + [(k, {"n_modes": k}) for k in (5, 10, 20)]
    for key, extra in todo:
        try:
            runs[key] = simulate(m, speed, T, **kw, **extra)
        except TimeStepConvergenceError as exc:
            print(f"  {key}: FAILED - {exc}")
    ref = runs["full"]
    print(f"{'method':<28}{'DOF':>5}{'steps':>8}{'wall s':>10}{'µs/step':>10}{'RTF':>9}"
          f"{'max r µm':>10}{'err vs full':>13}{'paper s':>9}{'Newton/step':>12}"
          f"{'retries':>8}")
    for key, r in runs.items():
        if r is None:
            continue
        name = {"reference": "Newmark full, NumPy ref.", "full": "Newmark full, kernel"}.get(
            key, f"Newmark CMS {key}, kernel")
        dof = m.n_dof if key in ("reference", "full") else key + 2
        paper = PAPER[label].get(key, float("nan"))
        print(f"{name:<28}{dof:>5}{r.n_steps:>8}{r.stepping_time_s:>10.3f}{r.us_per_step:>10.2f}"
              f"{r.real_time_factor:>9.1f}{1e6 * r.steady_state().max_radius(node):>10.2f}"
              f"{steady_error(r, ref, node):>13.2e}{paper:>9.2f}"
              f"{r.info.get('newton_iterations', 0) / r.n_steps:>12.2f}"
              f"{r.info.get('substep_retries', 0):>8}")
    # sensitivity to the initial state: the same full kernel from q0 = 1e-13 m at DOF 0
    q0 = np.zeros(m.n_dof)
    q0[0] = 1e-13
    b = simulate(m, speed, T, n_modes=None, initial_displacement=q0, **kw)
    print(f"full kernel started 1e-13 m off rest: trace difference {trace_error(b, ref):.1e}, "
          f"steady max-radius change {steady_error(b, ref, node):.1e} (periodic response: "
          f"round-off; impacting non-periodic response: O(1) trace, %-level max radius)")
    p = PAPER[label]
    if not all(k in runs for k in (5, 10, 20)):
        return m, runs
    ours = {k: runs[k].stepping_time_s for k in (5, 10, 20)}
    print(f"ratios CMS10/CMS5, CMS20/CMS5: paper {p[10] / p[5]:.2f}, {p[20] / p[5]:.2f}; "
          f"ours {ours[10] / ours[5]:.2f}, {ours[20] / ours[5]:.2f}")
    print(f"speed-up vs paper (same method, same steps): CMS5 {p[5] / ours[5]:.0f}x, "
          f"CMS10 {p[10] / ours[10]:.0f}x, CMS20 {p[20] / ours[20]:.0f}x; paper IHB {p['IHB']} s")
    if "reference" in runs:
        print(f"kernel (full) vs NumPy reference: trace difference "
              f"{trace_error(runs['full'], runs['reference']):.1e}, speed-up "
              f"{runs['reference'].stepping_time_s / runs['full'].stepping_time_s:.0f}x")
    return m, runs


def cms_table(m, runs, quick):
    """Error of CMS against the full model, two-span rotor with rub at 450 rad/s."""
    ref = runs["full"]
    T = ref.duration_s
    print("\n== Craig-Bampton convergence, two-span rotor, rub at 450 rad/s (vs full kernel) ==")
    print(f"{'k':>4}{'DOF':>5}{'trace err (whole run)':>24}{'steady max-radius err':>24}"
          f"{'µs/step':>9}")
    for k in (5, 10, 20, 40):
        r = runs.get(k) or simulate(m, 450.0, T, faults=["rub"], nodes=[24], n_modes=k)
        print(f"{k:>4}{k + 2:>5}{trace_error(r, ref):>24.2e}{steady_error(r, ref, 24):>24.2e}"
              f"{r.us_per_step:>9.2f}")


def real_time(m, quick):
    """CMS-20 with the rub at 450 rad/s, best of 3, and the same without the rub."""
    T = 2.0 if quick else 10.0
    b = min((simulate(m, 450.0, T, faults=["rub"], nodes=[24], n_modes=20, steps_per_rev=100)
             for _ in range(3)), key=lambda r: r.stepping_time_s)
    print(f"\n== real-time factor: CMS-20, rub at 450 rad/s, 100 steps/rev, {b.n_steps} steps "
          f"(best of 3) ==")
    print(f"{'kernel':<16}{b.us_per_step:>8.2f} µs/step  real-time factor "
          f"{b.real_time_factor:>6.0f}")
    print(f"goal RTF >= 100 (<= {1e6 * b.dt / 100:.2f} µs/step); "
          f"Newton iterations/step {b.info['newton_iterations'] / b.n_steps:.2f}, contact in "
          f"{100 * b.contact.mean():.0f} % of steps; ROSS ~{ROSS_US_PER_STEP_24_MODES:.0f} "
          f"µs/step with 24 pseudo-modes -> {ROSS_US_PER_STEP_24_MODES / b.us_per_step:.0f}x")
    lin = min((simulate(m, 450.0, T, nodes=[24], n_modes=20) for _ in range(3)),
              key=lambda r: r.stepping_time_s)
    print(f"same without the rub (linear CMS-20): {lin.us_per_step:.2f} µs/step -> the rub's "
          f"Newton costs {b.us_per_step - lin.us_per_step:.2f} µs/step")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="skip the NumPy reference, shorter runs")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    t0 = time.perf_counter()
    mA, runsA = case("A", "two_span.yaml", "rub", 24, 450.0, 100, args.quick)
    case("B", "dual_rotor.yaml", "partial_rub", 12, 100.0, 150, args.quick, gamma=0.6)
    cms_table(mA, runsA, args.quick)
    real_time(mA, args.quick)
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
