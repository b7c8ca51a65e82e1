#!/usr/bin/env python3
"""Fast-mode soak of the node set (issue 17.4): hours of simulated time with speed
changes and fault injections throughout; does the bag hold every block the integrator
published, without gaps, and does every node's memory stay flat?

    .venv/bin/python scripts/soak.py --hours 2 [--output runs/soak] [--seed 1]
        [--sample-rate 10000] [--step-every 60]

Writes a scenario (a speed change or a fault injection / change / clear every
``--step-every`` simulated seconds, chosen by the seed among 200-460 rad/s and the rotor
file's rub, crack and oil film), runs it with the launcher (``rotor-twin launch``'s
function) and samples the resident memory (VmRSS) of each node process every 10 s.
Prints: blocks published (the integrator's count) and recorded, sequence gaps, stamp gaps,
and the RSS of each node at start, end, and its least-squares slope (MB per hour of
simulated time, over the second half of the run: the start-up transient excluded).
A lower ``--sample-rate`` (the integrator's time step) makes a long soak affordable on a
busy machine; the pipeline (blocks, topics, bag) is the same.
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import threading
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

FAULT_NAMES = ("rub", "crack", "oil_whirl")


def scenario_text(hours: float, step_every_s: float, seed: int) -> tuple[str, dict]:
    """A long scenario: a step every ``step_every_s`` s, speed changes and faults."""
    rng = random.Random(seed)
    end = hours * 3600.0
    steps, counts = [], {"set_speed": 0, "inject": 0, "change": 0, "clear": 0}
    active: set[str] = set()
    t = 5.0
    steps.append({"at_s": 1.0, "set_speed": {"target_rad_s": 300.0, "ramp_rad_s2": 100.0}})
    counts["set_speed"] += 1
    while t < end - 1.0:
        r = rng.random()
        if r < 0.45:
            steps.append({"at_s": round(t, 3), "set_speed": {
                "target_rad_s": float(rng.choice([200, 215, 250, 300, 350, 400, 420, 450])),
                "ramp_rad_s2": float(rng.choice([20, 50, 100]))}})
            counts["set_speed"] += 1
        else:
            name = rng.choice(FAULT_NAMES)
            if name in active and rng.random() < 0.6:
                action = "clear"
                active.discard(name)
            elif name in active:
                action = "change"
            else:
                action = "inject"
                active.add(name)
            fault: dict = {"name": name, "action": action}
            if action == "change" and name == "rub":
                fault["parameters"] = {"clearance_m": rng.choice(["8e-5", "1.0e-4", "9e-5"])}
            elif action == "change" and name == "crack":
                fault["parameters"] = {"depth_ratio": rng.choice(["0.3", "0.4", "0.45"])}
            elif action == "change":
                fault["action"] = action = "clear"
                active.discard(name)
            steps.append({"at_s": round(t, 3), "fault": fault})
            counts[action] += 1
        t += step_every_s
    steps.append({"at_s": round(end, 3), "stop": True})
    doc = {"name": f"soak_{hours:g}h", "mode": "fast", "max_real_time_factor": 0.0,
           "initial_speed_rad_s": 100.0, "steps": steps}
    return yaml.safe_dump(doc, sort_keys=False), counts


def params_file(out: Path, sample_rate_hz: float) -> Path:
    """config/twin.yaml with the integrator's sample rate set (absolute rotor file)."""
    cfg = yaml.safe_load((ROOT / "config" / "twin.yaml").read_text())
    for node in cfg.values():
        p = node["ros__parameters"]
        if "rotor_file" in p:
            p["rotor_file"] = str(ROOT / "config" / p["rotor_file"])
    cfg["/**/integrator"]["ros__parameters"]["sample_rate_hz"] = float(sample_rate_hz)
    path = out / "twin_soak.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


# --------------------------------------------------------------------- memory sampling
def _children(pid: int) -> list[int]:
    kids = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid:
                kids.append(int(d))
        except (OSError, IndexError, ValueError):
            continue
    return kids


def _node_name(pid: int) -> str | None:
    try:
        cmd = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
    except OSError:
        return None
    text = " ".join(c.decode(errors="replace") for c in cmd)
    for name in ("integrator", "steady_state", "steady-state", "comparator", "recorder"):
        if f"rotor_twin.nodes.{name}" in text or f"rotor-twin-{name}" in text:
            return name.replace("-", "_")
    return None


def _rss_mb(pid: int) -> float | None:
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


class MemorySampler(threading.Thread):
    """VmRSS of each node process (children of this process) every ``period`` s, with
    the simulated time the launcher's monitor last saw (read from the progress lines)."""

    def __init__(self, period_s: float = 10.0):
        super().__init__(daemon=True, name="rss-sampler")
        self.period = period_s
        self.samples: dict[str, list[tuple[float, float, float]]] = {}  # (wall, sim, MB)
        self.sim_time_s = 0.0
        self.done = threading.Event()

    def run(self) -> None:
        t0 = time.monotonic()
        while not self.done.wait(self.period):
            for pid in _children(os.getpid()):
                name = _node_name(pid)
                rss = _rss_mb(pid) if name else None
                if rss is not None:
                    self.samples.setdefault(name, []).append(
                        (time.monotonic() - t0, self.sim_time_s, rss))


# --------------------------------------------------------------------------- the bag
def bag_figures(bag_dir: Path) -> dict:
    from rotor_twin.io.bag_reader import open_bag

    seqs, t0s, t1s = [], [], []
    with open_bag(bag_dir) as bag:
        truncated = bag.truncated
        for m in bag.messages(["/rotor/probes"]):
            b = bag.decode(m)
            seqs.append(int(b.sequence))
            t = b.header.stamp.sec + 1e-9 * b.header.stamp.nanosec
            t0s.append(t)
            t1s.append(t + b.samples_per_probe / b.sample_rate_hz)
    seqs_a = np.asarray(seqs)
    order = np.argsort(seqs_a, kind="stable")
    s, a, b = seqs_a[order], np.asarray(t0s)[order], np.asarray(t1s)[order]
    seq_gaps = int(np.sum(np.diff(s) > 1)) if s.size else 0
    dups = int(np.sum(np.diff(s) == 0)) if s.size else 0
    stamp_gaps = int(np.sum(np.abs(a[1:] - b[:-1]) > 1e-6)) if s.size else 0
    return {"recorded": len(seqs), "first_seq": int(s[0]) if s.size else -1,
            "last_seq": int(s[-1]) if s.size else -1, "seq_gaps": seq_gaps,
            "duplicates": dups, "stamp_gaps": stamp_gaps, "truncated": truncated,
            "sim_span_s": float(b[-1] - a[0]) if s.size else 0.0,
            "in_order": bool(np.all(np.diff(seqs_a) > 0)) if s.size else True}


def _slope_mb_per_h(samples: list[tuple[float, float, float]]) -> float:
    half = samples[len(samples) // 2:]
    if len(half) < 3:
        return float("nan")
    sim = np.array([x[1] for x in half]) / 3600.0
    rss = np.array([x[2] for x in half])
    if np.ptp(sim) <= 0:
        return float("nan")
    return float(np.polyfit(sim, rss, 1)[0])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hours", type=float, default=2.0, help="simulated hours (default 2)")
    ap.add_argument("--step-every", type=float, default=60.0, metavar="S",
                    help="simulated seconds between scenario steps (default 60)")
    ap.add_argument("--sample-rate", type=float, default=10000.0, metavar="HZ",
                    help="integrator sample rate (default 10000, the twin's)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--output", default=None, metavar="DIR")
    args = ap.parse_args()

    from rotor_twin.nodes import launch as launch_module
    from rotor_twin.nodes.launch import launch
    from rotor_twin.nodes.scenario import load_scenario

    # a busy machine: kernels load slowly and a step's stretch may take a while; the soak
    # judges the data, not the launcher's patience
    # (the launcher's deadlines measure progress: only the stall allowances are widened)
    for name, floor in (("STARTUP_STALL_S", 600.0), ("RUN_STALL_S", 900.0),
                        ("SERVICE_STALL_S", 300.0), ("PREDICTION_STALL_S", 300.0)):
        setattr(launch_module, name, max(getattr(launch_module, name), floor))

    from rotor_twin.nodes.domain import claim_free_domain

    claim = claim_free_domain()  # held for the whole run (released at exit)
    os.environ["ROS_DOMAIN_ID"] = str(claim.domain_id)
    out = Path(args.output or ROOT / "runs" / f"soak_{time.strftime('%Y%m%dT%H%M%S')}")
    out.mkdir(parents=True, exist_ok=True)
    text, counts = scenario_text(args.hours, args.step_every, args.seed)
    (out / "soak_scenario.yaml").write_text(text)
    scenario = load_scenario(out / "soak_scenario.yaml")
    config = params_file(out, args.sample_rate)
    print(f"soak: {args.hours:g} simulated h, {len(scenario.steps)} steps "
          f"({counts}), sample rate {args.sample_rate:g} Hz, output {out}", flush=True)

    sampler = MemorySampler()
    sampler.start()
    t_wall = time.monotonic()
    last_print = [0.0]

    def progress(line: str) -> None:
        if line.startswith("t = "):
            try:
                sampler.sim_time_s = float(line.split()[2])
            except (IndexError, ValueError):
                pass
        if time.monotonic() - last_print[0] > 60 or not line.startswith("t = "):
            last_print[0] = time.monotonic()
            print(f"[{time.monotonic() - t_wall:7.0f} s wall] {line}", flush=True)

    try:
        result = launch(config, output_dir=out / "run", scenario=scenario, progress=progress)
    finally:
        sampler.done.set()
        sampler.join(timeout=15)
    wall = time.monotonic() - t_wall
    refused = [s for s in result.steps if not s[2]]
    figs = bag_figures(result.bag_dir)
    print(f"\nsoak: {result.sim_time_s:.1f} s simulated ({result.sim_time_s / 3600:.2f} h) in "
          f"{wall:.0f} s wall; steps {len(result.steps)} ({len(refused)} refused)")
    for s in refused[:5]:
        print(f"  refused: {s}")
    print(f"blocks published (integrator): {result.integrator_blocks}")
    print(f"blocks recorded (bag):         {figs['recorded']}  (sequences {figs['first_seq']}"
          f"..{figs['last_seq']}, gaps {figs['seq_gaps']}, duplicates {figs['duplicates']}, "
          f"stamp gaps {figs['stamp_gaps']}, in order {figs['in_order']}, truncated "
          f"{figs['truncated']}, {figs['sim_span_s']:.1f} s of samples)")
    print("RSS per node (MB): start   end   slope over the second half (MB per simulated h)")
    for name in ("integrator", "steady_state", "comparator", "recorder"):
        s = sampler.samples.get(name, [])
        if not s:
            print(f"  {name:<13} no samples")
            continue
        print(f"  {name:<13} {s[0][2]:7.1f} {s[-1][2]:7.1f}   {_slope_mb_per_h(s):+.2f}"
              f"   ({len(s)} samples)")
    lost = result.integrator_blocks - figs["recorded"]
    ok = lost == 0 and figs["seq_gaps"] == 0 and figs["stamp_gaps"] == 0 and not refused
    print(f"lost blocks: {lost}; verdict: {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
