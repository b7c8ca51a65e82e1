"""Diagnosis study: a generated fault set and an hour of healthy running through the twin's
own chain — the integrator's Craig–Bampton stepper (:class:`TwinSimulation`), probe noise,
the order tracker and the model-based comparator — with the results table written into
docs/diagnosis.md (between the ``study`` markers).

The cases are generated from physics, not from the comparator's thresholds:

- rub at two planes (node 24, node 8) × 4 speeds × 3 severities: the seal clearance is
  the healthy orbit radius at that plane and speed times (1 − interference), interference
  5 % (light), 15 % (medium), 30 % (heavy); contact stiffness 1e9 N/m (node 24, the paper's)
  and 5e8 N/m (node 8), friction 0.15. The comparator knows both seals' clearances;
- breathing crack × 4 depths (a/D 0.2..0.5) × 5 speeds (below, at and above half the
  first critical, at and above the first critical), at five different elements, with a
  random crack angle on the shaft;
- oil whirl: the rotor on the oil-film bearing of the rotor file (the film is part of the
  healthy machine: the comparator's healthy model includes it) run up across the
  linearised whirl threshold to 1.05× and 1.1× of it (the onset is the threshold
  crossing) and below it to 0.8× and 0.85× (nothing should be flagged);
- faults injected during run-ups and coast-downs (slow and fast ramps);
- every fault is cleared 2.5 s after its injection: flags must clear, and nothing may be
  flagged before the injection.

Healthy running: ``--healthy-s`` seconds (default one hour) of a speed profile that goes up
and down through both critical speeds, with slow (10 rad/s²) and fast (100 rad/s²) ramps
and dwells at the first critical, at half of it and at the second critical.

Usage: .venv/bin/python scripts/diagnosis_study.py [--jobs 2] [--healthy-s 3600]
       [--quick] [--no-write] [--json results.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "two_span.yaml"
DOC = ROOT / "docs" / "diagnosis.md"
BEGIN, END = "<!-- study:begin -->", "<!-- study:end -->"

NOISE_M = 0.5e-6  # probe noise, rms per sample at 10 kHz
SAMPLE_RATE = 10_000.0
N_MODES = 20  # the integrator's default
BLOCK = 100  # samples per block: the integrator's (fault cases: injections on 10 ms)
HEALTHY_BLOCK = 1000  # the healthy hour (same samples: the stepping is batch-independent)
# (node 8 at 800 rad/s: the seal rub turns into dry-friction backward whip that diverges in
# the model; 700 rad/s is the highest speed of the four there)
RUB_PLANES = {24: (1.0e9, [300.0, 430.0, 550.0, 800.0]), 8: (5.0e8, [300.0, 500.0, 600.0, 700.0])}
SEVERITIES = {"light": 0.05, "medium": 0.15, "heavy": 0.30}
CRACK_DEPTHS = [0.2, 0.3, 0.4, 0.5]
CRACK_SPEEDS = [150.0, 214.5, 300.0, 450.0, 600.0]
CRACK_ELEMENTS = [(21, 22), (23, 24), (10, 11), (19, 20), (25, 26)]
T_INJECT, T_HOLD, T_AFTER = 1.5, 2.5, 2.5
TRACE = bool(os.environ.get("STUDY_TRACE"))  # one line per scored window on stderr


@dataclass
class Case:
    name: str
    klass: str  # rub | crack | oil_whirl | oil_film_stable | ramp_*
    severity: str
    truth_kind: str  # expected flag kind ("" = nothing may be flagged)
    truth_location: str
    speed0: float
    events: list  # (t, "speed", (target, ramp)) | (t, "inject"/"clear", name, kind, params)
    t_inject: float
    t_clear: float
    duration: float
    clearances: dict = field(default_factory=dict)  # user node -> (clearance m, kc N/m)
    faults: dict = field(default_factory=dict)  # fault name -> rotor-file spec (inactive)
    film: bool = False
    seed: int = 0


def _load():
    from rotor_twin.io.rotor_file import load_model

    return load_model(CONFIG)


def healthy_radius(model, node: int, speed: float) -> float:
    """Healthy 1× orbit radius (semi-major axis, m) at a user node (full linear model)."""
    U = model.unbalance_vectors()[0]
    D = model.K - speed**2 * model.M + 1j * speed * model.damping_with_gyroscopic(speed)
    X = np.linalg.solve(D, speed**2 * U)
    x, y = X[model.dof_index(node, "x")], X[model.dof_index(node, "y")]
    f, b = 0.5 * (x + 1j * y), 0.5 * (x - 1j * y)
    return float(abs(f) + abs(b))


def generate_cases(quick: bool = False) -> list[Case]:
    model = _load()
    rng = np.random.default_rng(20261217)
    cases: list[Case] = []
    t_end = T_INJECT + T_HOLD + T_AFTER
    # --- rubs at two planes
    for node, (kc, speeds) in RUB_PLANES.items():
        for speed in speeds:
            for sev, g in SEVERITIES.items():
                r = healthy_radius(model, node, speed)
                clear = r * (1.0 - g)
                other = 8 if node == 24 else 24
                # the other plane's seal: clear of the healthy orbit there (no contact)
                c_other = max(1.5 * healthy_radius(model, other, speed), 60e-6)
                spec = {"kind": "rub", "node": node, "clearance_m": clear,
                        "contact_stiffness_n_per_m": kc, "friction": 0.15, "active": False}
                cases.append(Case(
                    f"rub n{node} {speed:.0f} {sev}", "rub", sev, "rub", f"node {node}", speed,
                    [(T_INJECT, "inject", "study_rub"), (T_INJECT + T_HOLD, "clear", "study_rub")],
                    T_INJECT, T_INJECT + T_HOLD, t_end,
                    clearances={node: (clear, kc), other: (c_other, kc)},
                    faults={"study_rub": spec}, seed=int(rng.integers(1 << 30))))
    # --- cracks
    for i, depth in enumerate(CRACK_DEPTHS):
        for j, speed in enumerate(CRACK_SPEEDS):
            a, b = CRACK_ELEMENTS[(i + j) % len(CRACK_ELEMENTS)]
            spec = {"kind": "crack", "nodes": [a, b], "depth_ratio": depth,
                    "angle_offset_deg": float(rng.uniform(0, 360)), "active": False}
            t_inj = T_INJECT + (1.0 if speed < 200 else 0.0)  # long windows at low speed
            cases.append(Case(
                f"crack {a}-{b} a/D {depth} {speed:.0f}", "crack", f"a/D {depth}", "crack",
                f"element {a}-{b}", speed,
                [(t_inj, "inject", "study_crack"), (t_inj + T_HOLD + 0.5, "clear", "study_crack")],
                t_inj, t_inj + T_HOLD + 0.5, t_inj + T_HOLD + 0.5 + T_AFTER + 0.5,
                faults={"study_crack": spec}, seed=int(rng.integers(1 << 30))))
    # --- oil whirl across / below the linearised threshold (film in the healthy model)
    from rotor_twin.diagnosis.candidates import candidates_from_model

    th = candidates_from_model(model).films[0].threshold_rad_s
    ramp = 20.0
    for frac in (1.05, 1.10):
        start, top = 0.92 * th, frac * th
        t_cross = 1.0 + (th - start) / ramp
        cases.append(Case(
            f"oil whirl to {frac:.2f}x threshold", "oil_whirl", f"{frac:.2f}x threshold",
            "oil_whirl", "bearing right_outboard", start, [(1.0, "speed", (top, ramp))],
            t_cross, math.inf, 1.0 + (top - start) / ramp + 4.0, film=True,
            seed=int(rng.integers(1 << 30))))
    for frac in (0.80, 0.85):
        start, top = 0.72 * th, frac * th
        cases.append(Case(
            f"oil film to {frac:.2f}x threshold", "oil_film_stable", f"{frac:.2f}x threshold",
            "", "", start, [(1.0, "speed", (top, ramp))], 1.0 + (top - start) / ramp,
            math.inf, 1.0 + (top - start) / ramp + 4.0, film=True,
            seed=int(rng.integers(1 << 30))))
    # --- faults injected during ramps (the injection at a known time mid-ramp)
    def ramp_case(name, kind, loc, speed0, target, rate, t_inj, fault, params, clearances=None):
        t_ramp = 1.0
        dur = t_ramp + abs(target - speed0) / rate
        fname = "study_" + kind
        cases.append(Case(
            name, "ramp_" + kind, f"{rate:g} rad/s2", kind, loc, speed0,
            [(t_ramp, "speed", (target, rate)), (t_inj, "inject", fname),
             (t_inj + T_HOLD, "clear", fname)],
            t_inj, t_inj + T_HOLD, max(dur, t_inj + T_HOLD) + T_AFTER,
            clearances=clearances or {}, faults={fname: {"kind": fault, **params,
                                                         "active": False}},
            seed=int(rng.integers(1 << 30))))

    ramp_case("crack 21-22 a/D 0.3 run-up 50", "crack", "element 21-22", 150.0, 650.0, 50.0,
              4.0, "crack", {"nodes": [21, 22], "depth_ratio": 0.3, "angle_offset_deg": 30.0})
    ramp_case("crack 23-24 a/D 0.4 coast-down 50", "crack", "element 23-24", 650.0, 150.0,
              50.0, 5.0, "crack", {"nodes": [23, 24], "depth_ratio": 0.4,
                                   "angle_offset_deg": 200.0})
    ramp_case("crack 10-11 a/D 0.5 run-up 100", "crack", "element 10-11", 150.0, 800.0,
              100.0, 3.0, "crack", {"nodes": [10, 11], "depth_ratio": 0.5,
                                    "angle_offset_deg": 120.0})
    ramp_case("crack 21-22 a/D 0.3 run-up 10", "crack", "element 21-22", 250.0, 400.0, 10.0,
              6.0, "crack", {"nodes": [21, 22], "depth_ratio": 0.3, "angle_offset_deg": 300.0})
    c24 = 0.85 * healthy_radius(model, 24, 450.0)
    ramp_case("rub n24 run-up 50", "rub", "node 24", 300.0, 650.0, 50.0, 3.6, "rub",
              {"node": 24, "clearance_m": c24, "contact_stiffness_n_per_m": 1e9,
               "friction": 0.15}, {24: (c24, 1e9), 8: (1.5 * 93e-6, 5e8)})
    ramp_case("rub n24 run-up 100", "rub", "node 24", 300.0, 700.0, 100.0, 2.3, "rub",
              {"node": 24, "clearance_m": c24, "contact_stiffness_n_per_m": 1e9,
               "friction": 0.15}, {24: (c24, 1e9), 8: (1.5 * 93e-6, 5e8)})
    c8 = 0.8 * healthy_radius(model, 8, 550.0)
    ramp_case("rub n8 coast-down 50", "rub", "node 8", 700.0, 350.0, 50.0, 3.8, "rub",
              {"node": 8, "clearance_m": c8, "contact_stiffness_n_per_m": 5e8,
               "friction": 0.15}, {8: (c8, 5e8), 24: (2.0 * 116e-6, 1e9)})
    ramp_case("rub n8 run-up 20", "rub", "node 8", 450.0, 650.0, 20.0, 4.5, "rub",
              {"node": 8, "clearance_m": c8, "contact_stiffness_n_per_m": 5e8,
               "friction": 0.15}, {8: (c8, 5e8), 24: (2.0 * 116e-6, 1e9)})
    if quick:
        keep = {"rub n24 430 medium", "rub n8 600 heavy", "crack 19-20 a/D 0.3 300",
                "crack 10-11 a/D 0.4 450", "oil whirl to 1.10x threshold",
                "oil film to 0.80x threshold", "crack 21-22 a/D 0.3 run-up 50",
                "rub n24 run-up 50"}
        cases = [c for c in cases if c.name in keep]
    return cases


def machine(case: Case):
    """The rotor model of a case: the rotor file with the case's seal clearances."""
    from rotor_twin.io.rotor_file import parse_rotor_dict, yaml_load
    from rotor_twin.model.assembly import build_model

    data = yaml_load(CONFIG.read_text())
    data.setdefault("diagnosis", {})
    if case.clearances:
        # the seals this machine has (they replace the rotor file's rub at node 24)
        data["faults"] = {k: v for k, v in data["faults"].items() if v["kind"] != "rub"}
        data["diagnosis"]["clearances"] = [
            {"name": f"seal_{n}", "node": int(n), "clearance_m": float(c),
             "contact_stiffness_n_per_m": float(kc)} for n, (c, kc) in case.clearances.items()]
    data["faults"].update(case.faults)
    return build_model(parse_rotor_dict(data, f"{CONFIG} ({case.name})"))


@dataclass
class FlagEvent:
    t_s: float
    kind: str
    location: str
    confidence: float
    active: bool


@dataclass
class CaseResult:
    case: str
    klass: str
    severity: str
    truth_kind: str
    truth_location: str
    t_inject: float
    t_clear: float
    events: list
    cpu_s: float
    data_s: float
    windows: int
    calibration: dict = field(default_factory=dict)


def planes_of(model):
    from rotor_twin.diagnosis.candidates import measurement_planes

    return measurement_planes(model)


def simulate(model, speed0: float, events: list, duration: float, seed: int, *,
             film: bool = False, progress: bool = False, label: str = "",
             keep: list | None = None, block: int = BLOCK,
             noise_m: float = NOISE_M) -> CaseResult:
    """Run one scenario through stepper + noise + tracker + comparator; the flag events
    (``keep``: a list that receives the comparator and every flag it returned; ``noise_m``
    probe noise rms, 0 for the node set's noise-free probes)."""
    from rotor_twin.diagnosis.comparator import Comparator
    from rotor_twin.diagnosis.tracker import OrderTracker
    from rotor_twin.solvers.twin_simulation import TwinSimulation

    active = ["oil_whirl"] if film else []
    sim = TwinSimulation(model, n_modes=N_MODES, sample_rate_hz=SAMPLE_RATE,
                         initial_speed_rad_s=speed0, faults_active=active)
    planes = planes_of(model)
    tracker = OrderTracker(planes, n_revs=32, step_revs=16)
    comp = Comparator(model, planes, model_faults=active or None)
    rng = np.random.default_rng(seed)
    evs = sorted(events, key=lambda e: e[0])
    k = 0
    out: list[FlagEvent] = []
    cpu = 0.0
    windows = 0
    n_blocks = int(round(duration * SAMPLE_RATE / block))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_blocks, desc=label, unit="block", mininterval=5.0, file=sys.stderr)
    for _ in range(n_blocks):
        while k < len(evs) and evs[k][0] <= sim.time_s + 1e-9:
            e = evs[k]
            if e[1] == "speed":
                r = sim.command_speed(*e[2])
            else:
                r = sim.command_fault(e[2], "", e[1], {})
            if not r.accepted:
                raise RuntimeError(f"{label}: command refused: {r.reason}")
            k += 1
        b = sim.step_block(block)
        if bar is not None:
            bar.update(1)
        if b is None:
            raise RuntimeError(f"{label}: solver failure: {sim.last_failure}")
        noisy = b.probes + rng.normal(0.0, noise_m, b.probes.shape) if noise_m else b.probes
        t = b.t0_s + np.arange(noisy.shape[1]) / b.sample_rate_hz
        c0 = time.perf_counter()
        for f in tracker.push(t, noisy, shaft_angle_rad=b.shaft_angle_rad):
            flags = comp.update(f)
            if TRACE and comp.last is not None and f.plane == planes[-1].name:
                _trace(comp.last)
            if keep is not None:
                keep.extend(flags)
            for fl in flags:
                if fl.active and not any(e.kind == fl.kind and e.active and
                                         not _cleared_after(out, e) for e in out):
                    out.append(FlagEvent(f.t_end_s, fl.kind, fl.plane, fl.confidence, True))
                elif not fl.active:
                    out.append(FlagEvent(f.t_end_s, fl.kind, fl.plane, fl.confidence, False))
            windows += f.plane == planes[-1].name
        cpu += time.perf_counter() - c0
    if bar is not None:
        bar.close()
    if keep is not None:
        keep.insert(0, comp)
    return CaseResult(label, "", "", "", "", math.nan, math.nan, [asdict(e) for e in out],
                      cpu, sim.time_s, windows, comp.calibration())


def _trace(a) -> None:
    """One line per scored window (STUDY_TRACE=1): scores and the residual groups."""
    sc = {k: round(v, 2) for k, v in a.scores.items() if v > 0.01}
    rub = a.evidence.get("rub", {})
    print(f"{a.t_start_s:7.2f}-{a.t_end_s:7.2f} {a.speed_rad_s:7.1f} rad/s {sc} "
          f"[{rub.get('residual_sigma', '')}] unexplained "
          f"{a.evidence.get('unexplained', {}).get('posterior', '-')} orbit "
          f"{rub.get('orbit_radius_max_min', '')} {rub.get('contact', '')}", file=sys.stderr)


def _cleared_after(events: list[FlagEvent], e: FlagEvent) -> bool:
    return any(x.kind == e.kind and not x.active and x.t_s >= e.t_s for x in events)


def run_case(case: Case) -> CaseResult:
    model = machine(case)
    try:
        res = simulate(model, case.speed0, case.events, case.duration, case.seed,
                       film=case.film, label=case.name)
    except RuntimeError as exc:  # a solver failure of the twin: reported, not scored
        res = CaseResult(case.name, "", "", "", "", math.nan, math.nan, [], 0.0, 0.0, 0,
                         {"error": str(exc)})
    res.case, res.klass, res.severity = case.name, case.klass, case.severity
    res.truth_kind, res.truth_location = case.truth_kind, case.truth_location
    res.t_inject, res.t_clear = case.t_inject, case.t_clear
    return res


# --------------------------------------------------------------------------- healthy hour
def healthy_profile(seconds: float) -> list[tuple[float, float, float]]:
    """(time, target, ramp) commands: up and down through both criticals, slow and fast
    ramps, dwells at the first critical, half of it and the second critical."""
    cycle = [(430.0, 10.0, 60.0), (700.0, 100.0, 30.0), (300.0, 20.0, 30.0),
             (545.0, 50.0, 60.0), (1000.0, 30.0, 20.0), (214.5, 100.0, 40.0),
             (600.0, 10.0, 10.0), (150.0, 100.0, 20.0)]
    t, speed, out = 2.0, 150.0, []
    while t < seconds:
        for target, ramp, dwell in cycle:
            out.append((t, target, ramp))
            t += abs(target - speed) / ramp + dwell
            speed = target
            if t >= seconds:
                break
    return out


def run_healthy(args: tuple[float, float, int]) -> CaseResult:
    t0, seconds, seed = args
    prof = [(t - t0, s, r) for t, s, r in healthy_profile(t0 + seconds) if t >= t0]
    speed0 = 150.0
    for t, s, _r in healthy_profile(t0 + seconds):
        if t < t0:
            speed0 = s
    events = [(t, "speed", (s, r)) for t, s, r in prof]
    model = machine(Case("healthy", "", "", "", "", 0, [], 0, 0, 0,
                         clearances={24: (80e-6, 1e9), 8: (60e-6, 5e8)}))
    res = simulate(model, speed0, events, seconds, seed, progress=True,
                   label=f"healthy {t0:.0f}-{t0 + seconds:.0f} s", block=HEALTHY_BLOCK)
    res.klass = "healthy"
    return res


# --------------------------------------------------------------------------- scoring
def score(res: CaseResult) -> dict:
    if "error" in res.calibration:
        return {"case": res.case, "klass": res.klass, "severity": res.severity,
                "error": res.calibration["error"], "detected": False, "delay_s": math.nan,
                "location_ok": False, "location_near": False, "confidence": math.nan,
                "wrong_kinds": [], "false_before": 0, "flags_after_clear": 0,
                "still_active": [], "first_kind_location": None, "all_flags": []}
    ev = [FlagEvent(**e) for e in res.events]
    raised = [e for e in ev if e.active]
    before = [e for e in raised if e.t_s < res.t_inject]
    window = [e for e in raised if res.t_inject <= e.t_s < res.t_clear + 1.0]
    right = [e for e in window if e.kind == res.truth_kind or
             (res.truth_kind == "oil_whirl" and e.kind == "oil_whip")]
    first = right[0] if right else None
    still = {e.kind for e in ev} - {e.kind for e in ev if not e.active}
    # flags raised after the clear (beyond one window's lag) that never cleared
    after = [e for e in raised if e.t_s >= res.t_clear + 1.0]
    return {
        "case": res.case, "klass": res.klass, "severity": res.severity,
        "detected": first is not None,
        "delay_s": (first.t_s - res.t_inject) if first else math.nan,
        "location_ok": bool(first and first.location == res.truth_location),
        "location_near": bool(first and _near(first.location, res.truth_location)),
        "confidence": first.confidence if first else math.nan,
        "wrong_kinds": sorted({e.kind for e in window} - {res.truth_kind, "sync_change"}
                              - ({"oil_whip"} if res.truth_kind == "oil_whirl" else set())),
        "false_before": len(before), "flags_after_clear": len(after),
        "still_active": sorted(still) if math.isfinite(res.t_clear) else [],
        "first_kind_location": (first.kind, first.location) if first else None,
        "all_flags": [(round(e.t_s, 2), e.kind, e.location, round(e.confidence, 2))
                      for e in raised],
    }


def _near(loc: str, truth: str) -> bool:
    """Same element or an adjacent one (cracks), or the same node."""
    if loc == truth:
        return True
    if loc.startswith("element") and truth.startswith("element"):
        a = [int(x) for x in loc.split()[1].split("-")]
        b = [int(x) for x in truth.split()[1].split("-")]
        return abs(a[0] - b[0]) <= 1
    return False


def table(scores: list[dict]) -> str:
    rows = []
    groups: dict[tuple[str, str], list[dict]] = {}
    for s in scores:
        if s["klass"] in ("healthy",) or "error" in s:
            continue
        groups.setdefault((s["klass"], s["severity"]), []).append(s)
    rows.append("| class | severity | cases | right kind | median delay (s) | worst delay "
                "(s) | right location | location ±1 element | other kinds flagged |")
    rows.append("|---|---|---|---|---|---|---|---|---|")
    for (klass, sev), ss in sorted(groups.items()):
        n = len(ss)
        if klass == "oil_film_stable":
            ok = sum(1 for s in ss if not s["all_flags"])
            rows.append(f"| {klass} | {sev} | {n} | {ok}/{n} nothing flagged | – | – | – | – "
                        f"| {_kinds(ss)} |")
            continue
        det = [s for s in ss if s["detected"]]
        d = np.array([s["delay_s"] for s in det]) if det else np.array([math.nan])
        loc = sum(s["location_ok"] for s in det)
        near = sum(s["location_near"] for s in det)
        rows.append(f"| {klass} | {sev} | {n} | {len(det)}/{n} | {np.nanmedian(d):.2f} | "
                    f"{np.nanmax(d):.2f} | {loc}/{len(det)} | {near}/{len(det)} | "
                    f"{_kinds(ss)} |")
    fault = [s for s in scores if s["klass"] not in ("healthy", "oil_film_stable")
             and "error" not in s]
    det = [s for s in fault if s["detected"]]
    rows.append(f"| **all faults** | | {len(fault)} | **{len(det)}/{len(fault)} = "
                f"{100 * len(det) / max(len(fault), 1):.0f} %** | "
                f"{np.nanmedian([s['delay_s'] for s in det]):.2f} | "
                f"{np.nanmax([s['delay_s'] for s in det]):.2f} | "
                f"{sum(s['location_ok'] for s in det)}/{len(det)} | "
                f"{sum(s['location_near'] for s in det)}/{len(det)} | |")
    return "\n".join(rows)


def _kinds(ss: list[dict]) -> str:
    k: dict[str, int] = {}
    for s in ss:
        for w in s["wrong_kinds"]:
            k[w] = k.get(w, 0) + 1
    return ", ".join(f"{a} ×{b}" for a, b in sorted(k.items())) or "–"


def reliability(scores: list[dict]) -> str:
    """Of the flags raised after an injection, the fraction of right kind per confidence
    bin (is a 0.9 flag right 9 times in 10?)."""
    pairs = []
    for s in scores:
        if s["klass"] in ("healthy", "oil_film_stable"):
            continue
        truth = s["klass"].replace("ramp_", "")
        for _t, kind, _loc, conf in s["all_flags"]:
            if kind == "sync_change":
                continue
            pairs.append((conf, kind == truth or (truth == "oil_whirl" and kind == "oil_whip")))
    rows = ["| confidence at raise | flags | right kind |", "|---|---|---|"]
    for lo, hi in ((0.5, 0.7), (0.7, 0.9), (0.9, 0.99), (0.99, 1.01)):
        sel = [ok for c, ok in pairs if lo <= c < hi]
        if sel:
            rows.append(f"| {lo:.2f}–{min(hi, 1.0):.2f} | {len(sel)} | "
                        f"{100 * sum(sel) / len(sel):.0f} % |")
    return "\n".join(rows)


def write_doc(text: str) -> None:
    doc = DOC.read_text()
    if BEGIN in doc and END in doc:
        head, rest = doc.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        doc = head + BEGIN + "\n" + text + "\n" + END + tail
    else:
        doc = doc.rstrip() + "\n\n" + BEGIN + "\n" + text + "\n" + END + "\n"
    DOC.write_text(doc)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--healthy-s", type=float, default=3600.0)
    ap.add_argument("--quick", action="store_true", help="a few cases, 5 min healthy")
    ap.add_argument("--no-write", action="store_true", help="do not touch docs/diagnosis.md")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--results", type=Path, default=None,
                    help="JSON-lines checkpoint: finished runs are appended and, when the "
                         "file exists, not run again")
    ap.add_argument("--only", choices=("cases", "healthy"), default=None,
                    help="run only the fault cases or only the healthy hour (with --results, "
                         "a later full run takes the finished ones from the checkpoint)")
    a = ap.parse_args()
    if a.quick:
        a.healthy_s = min(a.healthy_s, 300.0)
    cases = [] if a.only == "healthy" else generate_cases(a.quick)
    if a.only == "cases":
        a.healthy_s = 0.0
    t0 = time.time()
    from concurrent.futures import ProcessPoolExecutor

    n_h = int(math.ceil(a.healthy_s / 600.0))  # 10-minute pieces (checkpointed)
    chunk = a.healthy_s / max(n_h, 1)
    healthy_jobs = [(i * chunk, chunk, 1000 + i) for i in range(n_h)]
    done: dict[str, CaseResult] = {}
    if a.results and a.results.exists():
        for line in a.results.read_text().splitlines():
            r = CaseResult(**json.loads(line))
            done[r.case] = r

    def keep(r: CaseResult) -> CaseResult:
        if a.results:
            with a.results.open("a") as fh:
                fh.write(json.dumps(asdict(r), default=str) + "\n")
        return r

    def h_name(j):
        return f"healthy {j[0]:.0f}-{j[0] + j[1]:.0f} s"

    with ProcessPoolExecutor(max_workers=a.jobs) as pool:
        futs = [None if c.name in done else pool.submit(run_case, c) for c in cases]
        fut_h = [None if h_name(j) in done else pool.submit(run_healthy, j)
                 for j in healthy_jobs]
        results = []
        for i, (c, f) in enumerate(zip(cases, futs, strict=True)):
            results.append(done[c.name] if f is None else keep(f.result()))
            s = score(results[-1])
            print(f"[{i + 1}/{len(cases)}] {s['case']}: "
                  f"{'OK' if s['detected'] else 'MISSED'} "
                  f"delay {s['delay_s']:.2f} s {s['first_kind_location']} "
                  f"flags {s['all_flags']}", file=sys.stderr, flush=True)
        healthy = [done[h_name(j)] if f is None else keep(f.result())
                   for j, f in zip(healthy_jobs, fut_h, strict=True)]
    wall = time.time() - t0
    if a.only:  # a part: its runs are in the checkpoint; the table needs the whole set
        h_flags = [e for r in healthy for e in r.events if e["active"]]
        print(f"{len(results)} cases, {sum(r.data_s for r in healthy):.0f} s healthy "
              f"({len(h_flags)} false flags) in {wall / 60:.1f} min")
        return 0
    scores = [score(r) for r in results]
    h_flags = [e for r in healthy for e in r.events if e["active"]]
    h_seconds = sum(r.data_s for r in healthy)
    cpu = sum(r.cpu_s for r in results + healthy)
    data = sum(r.data_s for r in results + healthy)
    windows = sum(r.windows for r in results + healthy)
    misses = [s["case"] for s in scores if s["klass"] != "oil_film_stable" and
              not s["detected"] and "error" not in s]
    errors = [f"{s['case']} ({s['error'][:80]})" for s in scores if "error" in s]
    before = sum(s["false_before"] for s in scores)
    h_win = sum(r.calibration.get("windows", 0) for r in healthy)
    h_exc = sum(r.calibration.get("windows", 0) * r.calibration.get(
        "monitor_exceedance_fraction", 0) for r in healthy)
    expected = healthy[0].calibration.get("monitor_expected_fraction", math.nan)
    after = [s["case"] for s in scores if s["still_active"] or s["flags_after_clear"]]
    lines = [
        f"Generated by `scripts/diagnosis_study.py{' --quick' if a.quick else ''}` "
        f"({len(cases)} fault cases, {h_seconds / 3600:.2f} h healthy; probe noise "
        f"{NOISE_M * 1e6:.1f} µm rms at {SAMPLE_RATE / 1e3:.0f} kHz; integrator stepper "
        f"Craig–Bampton {N_MODES} modes; windows 32 revolutions, step 16). Delay: from the "
        "injection (oil whirl: the threshold crossing) to the end of the window that "
        "raised the flag. Right location: the flagged plane / element / bearing is the "
        "injected one.",
        "",
        table(scores),
        "",
        f"- Healthy running: **{len(h_flags)} false flags in {h_seconds / 3600:.2f} h** "
        f"({', '.join(sorted({e['kind'] for e in h_flags})) or 'none'}); the comparator's "
        "design rate is 0.01 per hour (per-window test level from it). Its own noise-model "
        f"check on those windows: {h_exc / max(h_win, 1):.4f} of {h_win:.0f} windows passed "
        f"the loose monitor level (expected {expected:.4f} if the uncertainties were "
        "exact).",
        f"- Flags before an injection: {before}. Flags still active or raised after the "
        f"clear: {len(after)}{' (' + '; '.join(after) + ')' if after else ''}.",
        f"- Missed: {', '.join(misses) or 'none'}.",
        f"- Not scored (the twin's solver failed): {'; '.join(errors) or 'none'}.",
        f"- Cost: comparator (tracker + comparator) {cpu / max(data, 1e-9) * 1e3:.1f} ms "
        f"(single-thread wall time on the shared machine) per second of probe data over "
        f"{data:.0f} s of data ({windows} windows); study wall "
        f"time {wall / 60:.1f} min with {a.jobs} processes.",
        "",
        "Confidence at raise against the fraction of those flags that were the injected "
        "kind (all fault cases, sync_change left out):",
        "",
        reliability(scores),
    ]
    text = "\n".join(lines)
    print(text)
    if a.json:
        a.json.write_text(json.dumps({"scores": scores, "healthy_flags": h_flags,
                                      "healthy_s": h_seconds}, indent=1, default=str))
    if not a.no_write:
        write_doc(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
