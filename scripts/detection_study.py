"""Detection against severity: the comparator over a 500-case study of fault severities.

Two study files of ``solver: diagnosis`` (``config/studies/detection_rub.yaml``: 300 Latin
hypercube cases over speed × rub clearance × contact stiffness; ``detection_crack.yaml``:
200 over speed × crack depth) run through the study machinery (a local Dask cluster by
default, Parquet parts, resumable). Each case is the twin's own chain: Craig–Bampton
Newmark stepper, probe noise, order tracker, model-based comparator
(:mod:`rotor_twin.studies.detection`). This script runs them, then tabulates the rate of
right-kind detection per severity bin, draws ``docs/figures/detection_severity.png`` and
writes the tables into docs/diagnosis.md (between the ``detection`` markers).

Usage: .venv/bin/python scripts/detection_study.py [--workers 2] [--out runs/detection]
       [--shallow] [--report-only] [--no-write]
(``--shallow``: the 80-case shallow-crack supplement, config/studies/
detection_crack_shallow.yaml, run after the 500 and tabulated with the cracks)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STUDIES = {"rub": ROOT / "config" / "studies" / "detection_rub.yaml",
           "crack": ROOT / "config" / "studies" / "detection_crack.yaml"}
#: run after the 500 cases (``--shallow``): cracks a/D 0.005-0.05, tabulated with the cracks
SHALLOW = ROOT / "config" / "studies" / "detection_crack_shallow.yaml"
DOC = ROOT / "docs" / "diagnosis.md"
FIGURE = ROOT / "docs" / "figures" / "detection_severity.png"
BEGIN, END = "<!-- detection:begin -->", "<!-- detection:end -->"

INTERFERENCE_BINS = [0.0, 0.9, 1.0, 1.02, 1.05, 1.1, 1.2, 1.4, 1.8, 4.0]
DEPTH_BINS = [0.005, 0.02, 0.035, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5]
CRACK_SPEED_BINS = [250.0, 350.0, 450.0, 550.0, 650.0]
STIFFNESS_BINS = [2e8, 4.3e8, 9.3e8, 2e9]


def run(out: Path, workers: int, studies: dict[str, Path]) -> dict[str, dict]:
    from rotor_twin.studies import run_study
    from rotor_twin.studies.spec import load_study

    runs = {}
    for kind, path in studies.items():
        study = load_study(path)
        r = run_study(study, out / kind, workers=workers, progress=True)
        runs[kind] = {"cases": r.n_cases, "ran": r.ran, "skipped": r.skipped,
                      "failed": r.failed, "wall_s": r.wall_s, "where": r.where}
        print(f"{kind}: {r.ran} cases in {r.wall_s:.0f} s ({r.where}); {r.failed} failed",
              flush=True)
    log = out / "runs.json"
    old = json.loads(log.read_text()) if log.is_file() else []
    old.append({"utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "runs": runs})
    log.write_text(json.dumps(old, indent=1) + "\n")
    return runs


def load(out: Path) -> dict[str, dict[str, np.ndarray]]:
    """The finished rows per study; the shallow cracks (when run) join the cracks."""
    from rotor_twin.studies import read_table

    tabs = {}
    for kind in [*STUDIES, "crack_shallow"]:
        if kind == "crack_shallow" and not (out / kind).is_dir():
            continue
        t = read_table(out / kind)
        tabs[kind] = {c: t.column(c).to_numpy(zero_copy_only=False) for c in t.column_names}
    return tabs


def _rate(sel: np.ndarray, hit: np.ndarray) -> str:
    n = int(sel.sum())
    k = int((hit & sel).sum())
    return f"{k}/{n} = {100.0 * k / n:.0f} %" if n else "–"


def _median(x: np.ndarray) -> str:
    x = x[np.isfinite(x)]
    return f"{np.median(x):.2f}" if x.size else "–"


def _others(t: dict, sel: np.ndarray, kind: str) -> str:
    counts: dict[str, int] = {}
    for s in t["kinds_flagged"][sel]:
        for k in filter(None, str(s).split(",")):
            if k != kind:
                counts[k] = counts.get(k, 0) + 1
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) or "–"


def _bin_label(lo: float, hi: float, fmt: str) -> str:
    return f"{lo:{fmt}}–{hi:{fmt}}"


def _walls(runs: list[dict]) -> dict[str, dict]:
    """The latest run record of each study that ran cases."""
    out: dict[str, dict] = {}
    for entry in runs:
        for kind, r in entry["runs"].items():
            if r["ran"]:
                out[kind] = r
    return out


def _join(a: dict, b: dict) -> dict:
    return {c: np.concatenate([a[c], b[c]]) for c in a}


def tables(tabs: dict, runs: list[dict]) -> tuple[str, dict]:
    lines = []
    figs: dict[str, list] = {"rub": [], "crack": {}}
    main = {k: tabs[k] for k in STUDIES}
    ok = {k: t["converged"].astype(bool) for k, t in main.items()}
    n_all = sum(len(t["case"]) for t in main.values())
    n_fail = sum(int((~o).sum()) for o in ok.values())
    cost = np.concatenate([t["cost_s"][ok[k]] for k, t in main.items()])
    before = int(sum(np.nansum(t["flags_before"]) for t in tabs.values()))
    n_before = sum(len(t["case"]) for t in tabs.values())
    walls = _walls(runs)
    wall = sum(walls[k]["wall_s"] for k in STUDIES if k in walls)
    where = ", ".join(sorted({walls[k]["where"] for k in STUDIES if k in walls})) or "?"
    shallow = tabs.get("crack_shallow")
    if shallow is not None:  # tabulated with the cracks
        tabs = {**tabs, "crack": _join(tabs["crack"], shallow)}
    ok = {k: t["converged"].astype(bool) for k, t in tabs.items()}
    det = {k: t["detected"] == 1.0 for k, t in tabs.items()}
    cfg = _settings()
    lines.append(
        f"Generated by `scripts/detection_study.py` ({n_all} cases: {len(tabs['rub']['case'])}"
        f" rub, {len(main['crack']['case'])} crack, Latin hypercube; study files "
        f"`config/studies/detection_rub.yaml`, `detection_crack.yaml`). Each case: the "
        f"integrator's Craig–Bampton stepper ({cfg['n_modes']:.0f} modes, "
        f"{cfg['sample_rate_hz'] / 1e3:.0f} kHz) starts from rest at the case's speed, runs "
        f"{cfg['settle_s']:g} s healthy, the fault is injected and it runs {cfg['fault_s']:g} "
        f"s more (window sized so 500 cases fit ~40 min on the shared machine); probe noise "
        f"{cfg['noise_m'] * 1e6:g} µm rms per sample; windows {cfg['n_revs']:.0f} "
        f"revolutions, step {cfg['step_revs']:.0f}. Detected = the injected kind flagged "
        f"after the injection; delay from the injection to the end of the window that "
        f"raised it.")
    lines.append("")
    # ---- rub by interference
    t = tabs["rub"]
    inter = t["interference"]
    lines.append("**Rub** (node 24, full ring, friction 0.15; speed 380–620 rad/s, clearance "
                 "40–130 µm, contact stiffness 2e8–2e9 N/m log-uniform). Severity = "
                 "interference: the healthy orbit radius at node 24 over the clearance "
                 "(below 1 the seal is never touched in steady running: nothing should be "
                 "flagged).")
    lines.append("")
    lines.append("| interference | cases | rub detected | median delay (s) | worst delay (s) "
                 "| at node 24 | other kinds flagged |")
    lines.append("|---|---|---|---|---|---|---|")
    for lo, hi in zip(INTERFERENCE_BINS[:-1], INTERFERENCE_BINS[1:], strict=True):
        sel = ok["rub"] & (inter >= lo) & (inter < hi)
        d = sel & det["rub"]
        worst = t["delay_s"][d]
        lines.append(
            f"| {_bin_label(lo, hi, '.2f')} | {int(sel.sum())} | {_rate(sel, det['rub'])} | "
            f"{_median(t['delay_s'][d])} | "
            f"{(f'{np.nanmax(worst):.2f}' if worst.size else '–')} | "
            f"{int((t['location'][d] == 'node 24').sum())}/{int(d.sum())} | "
            f"{_others(t, sel, 'rub')} |")
        figs["rub"].append((0.5 * (lo + min(hi, 2.5)), int(sel.sum()), int(d.sum())))
    lines.append("")
    contact = ok["rub"] & (inter >= 1.0) & (inter < 1.1)
    lines.append("Rub at the margin (interference 1.0–1.1), by contact stiffness and by "
                 "speed:")
    lines.append("")
    lines.append("| contact stiffness (N/m) | cases | rub detected |")
    lines.append("|---|---|---|")
    kc = t["p_faults_rub_contact_stiffness_n_per_m"]
    for lo, hi in zip(STIFFNESS_BINS[:-1], STIFFNESS_BINS[1:], strict=True):
        sel = contact & (kc >= lo) & (kc <= hi)
        lines.append(f"| {lo:.2g}–{hi:.2g} | {int(sel.sum())} | {_rate(sel, det['rub'])} |")
    lines.append("")
    lines.append("| speed (rad/s) | cases | rub detected |")
    lines.append("|---|---|---|")
    sp = t["p_speed"]
    for lo, hi in ((380, 460), (460, 540), (540, 620)):
        sel = contact & (sp >= lo) & (sp <= hi)
        lines.append(f"| {lo}–{hi} | {int(sel.sum())} | {_rate(sel, det['rub'])} |")
    lines.append("")
    # ---- crack by depth x speed
    t = tabs["crack"]
    depth, sp = t["p_faults_crack_depth_ratio"], t["p_speed"]
    extra = ("" if shallow is None else
             f" and the {len(shallow['case'])} shallow cracks of "
             f"`detection_crack_shallow.yaml` (a/D 0.005–0.05)")
    lines.append("**Crack** (breathing, element 21-22, switching model; speed 250–650 "
                 f"rad/s; the 200 cases a/D 0.05–0.5{extra}). Rate of crack detection per "
                 "depth and speed band:")
    lines.append("")
    bands = list(zip(CRACK_SPEED_BINS[:-1], CRACK_SPEED_BINS[1:], strict=True))
    lines.append("| a/D | cases | crack detected | "
                 + " | ".join(f"{lo:.0f}–{hi:.0f} rad/s" for lo, hi in bands)
                 + " | median delay (s) | at element 21-22 (±1) | other kinds flagged |")
    lines.append("|---|---|---|" + "---|" * len(bands) + "---|---|---|")
    for lo, hi in zip(DEPTH_BINS[:-1], DEPTH_BINS[1:], strict=True):
        sel = ok["crack"] & (depth >= lo) & (depth < hi + (1e-12 if hi == DEPTH_BINS[-1]
                                                              else 0))
        d = sel & det["crack"]
        per = []
        for a, b in bands:
            s2 = sel & (sp >= a) & (sp <= b)
            per.append(f"{int((s2 & det['crack']).sum())}/{int(s2.sum())}")
            figs["crack"].setdefault((a, b), []).append(
                (0.5 * (lo + hi), int(s2.sum()), int((s2 & det["crack"]).sum())))
        near = sum(1 for x in t["location"][d] if _near_crack(str(x)))
        lines.append(f"| {_bin_label(lo, hi, 'g')} | {int(sel.sum())} | "
                     f"{_rate(sel, det['crack'])} | " + " | ".join(per)
                     + f" | {_median(t['delay_s'][d])} | "
                     f"{int((t['location'][d] == 'element 21-22').sum())} ({near})/"
                     f"{int(d.sum())} | {_others(t, sel, 'crack')} |")
    lines.append("")
    nocontact = ok["rub"] & (tabs["rub"]["interference"] < 1.0)
    nc_flag = int(sum(1 for s in tabs["rub"]["kinds_flagged"][nocontact] if s))
    lines.append(
        f"- Flags raised before an injection (healthy running, all {n_before} cases): "
        f"{before}. Rub cases whose healthy orbit stays inside the clearance "
        f"(interference < 1): {nc_flag} of {int(nocontact.sum())} with anything flagged.")
    lines.append(f"- Cases the twin's solver could not run: {n_fail}.")
    lines.append(
        f"- Cost: {np.mean(cost):.2f} s wall per case (median {np.median(cost):.2f}, max "
        f"{np.max(cost):.2f}; {cfg['settle_s'] + cfg['fault_s']:g} s of probe data each, "
        f"simulation + tracking + comparator, on the shared 2-core machine with the other "
        f"helpers' jobs and a soak running); wall time of the {n_all} cases "
        f"{wall / 60:.1f} min ({where}).")
    if shallow is not None and "crack_shallow" in walls:
        w = walls["crack_shallow"]
        lines.append(f"- The {w['cases']} shallow-crack cases ran after: "
                     f"{w['wall_s'] / 60:.1f} min, "
                     f"{np.mean(shallow['cost_s']):.2f} s wall per case.")
    lines.append("")
    lines.append("![detection against severity](figures/detection_severity.png)")
    return "\n".join(lines), figs


def _near_crack(loc: str) -> bool:
    if not loc.startswith("element "):
        return False
    a = int(loc.split()[1].split("-")[0])
    return abs(a - 21) <= 1


def _settings() -> dict:
    from rotor_twin.studies.spec import load_study

    return load_study(STUDIES["rub"]).diagnosis


def plot(figs: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    x = [p[0] for p in figs["rub"] if p[1]]
    y = [100.0 * p[2] / p[1] for p in figs["rub"] if p[1]]
    a.plot(x, y, "o-", color="C3")
    for p in figs["rub"]:
        if p[1]:
            a.annotate(f"{p[2]}/{p[1]}", (p[0], 100.0 * p[2] / p[1]), fontsize=7,
                       textcoords="offset points", xytext=(0, 6), ha="center")
    a.axvline(1.0, color="0.5", lw=0.8, ls="--")
    a.set_xlabel("interference: healthy orbit radius / clearance (node 24)")
    a.set_ylabel("rub detected (%)")
    a.set_title("rub: 300 cases (speed, clearance, contact stiffness)")
    a.set_ylim(-5, 110)
    for (lo, hi), pts in figs["crack"].items():
        pts = [p for p in pts if p[1]]
        b.plot([p[0] for p in pts], [100.0 * p[2] / p[1] for p in pts], "o-",
               label=f"{lo:.0f}–{hi:.0f} rad/s")
    b.set_xlabel("crack depth a/D (element 21-22)")
    b.set_ylabel("crack detected (%)")
    n = sum(p[1] for pts in figs["crack"].values() for p in pts)
    b.set_title(f"crack: {n} cases (speed, depth)")
    b.set_ylim(-5, 110)
    b.legend(fontsize=8)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def write_doc(text: str) -> None:
    doc = DOC.read_text()
    block = f"{BEGIN}\n{text}\n{END}"
    if BEGIN in doc:
        a, rest = doc.split(BEGIN, 1)
        _, b = rest.split(END, 1)
        doc = a + block + b
    else:
        doc = doc.replace("\n## Limits", f"\n## Detection against severity\n\n{block}\n\n"
                          "## Limits", 1)
    DOC.write_text(doc)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "detection")
    ap.add_argument("--report-only", action="store_true", help="tabulate finished cases")
    ap.add_argument("--shallow", action="store_true",
                    help="run only the shallow-crack supplement (after the 500 cases)")
    ap.add_argument("--no-write", action="store_true", help="print, do not write the doc")
    args = ap.parse_args()
    if not args.report_only:
        run(args.out, args.workers, {"crack_shallow": SHALLOW} if args.shallow else STUDIES)
    log = args.out / "runs.json"
    runs = json.loads(log.read_text()) if log.is_file() else []
    text, figs = tables(load(args.out), runs)
    print(text)
    if not args.no_write:
        plot(figs, FIGURE)
        write_doc(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
