"""Benchmark of the node set: integrator real-time factor at 10 kHz, command-to-prediction
latency, recorder CPU share. Loopback DDS, own domain. Usage: .venv/bin/python
benchmarks/bench_twin.py [--seconds 10] [--mode realtime|fast]"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 50 + 40))


def cpu_s(pid: int) -> float:
    f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def bench_stepper() -> None:
    """The integrator's core without ROS: µs per 10 kHz step, healthy and with each fault
    (Craig–Bampton 20 modes + the active faults' DOFs, compiled Newmark)."""
    import numpy as np
    from rotor_twin.io.rotor_file import load_model
    from rotor_twin.solvers.twin_simulation import TwinSimulation

    model = load_model(ROOT / "config" / "two_span.yaml")
    for speed, fault in ((450.0, None), (450.0, "rub"), (215.0, "crack")):
        sim = TwinSimulation(model, n_modes=20, sample_rate_hz=10_000.0,
                             initial_speed_rad_s=speed)
        for _ in range(20):
            sim.step_block(100)
        if fault:
            sim.command_fault(fault, "", "inject", {})
        for _ in range(20):  # contact transient
            sim.step_block(100)
        t = time.perf_counter()
        for _ in range(100):
            b = sim.step_block(100)
        us = (time.perf_counter() - t) / 1e4 * 1e6
        t = time.perf_counter()
        for _ in range(10):  # the fast mode's calls: 10 blocks of 100 per stepper call
            sim.step_blocks(100, 10)
        us10 = (time.perf_counter() - t) / 1e4 * 1e6
        r = float(np.hypot(b.probes[0], b.probes[1]).max())
        print(f"stepper {speed:.0f} rad/s {fault or 'healthy':8s}: {us:5.2f} us/step "
              f"= {1e6 / us / 1e4:5.1f}x real time at 10 kHz; 10 blocks per call {us10:5.2f} "
              f"us/step = {1e6 / us10 / 1e4:5.1f}x (orbit node 24 {r * 1e6:.1f} um; "
              f"{sim.stepper.note})")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--mode", default="realtime", choices=("realtime", "fast"))
    ap.add_argument("--blocks-per-call", type=int, default=10, help="fast mode")
    a = ap.parse_args()
    bench_stepper()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rotor_twin.nodes import common
    from rotor_twin.nodes.launch import NODES, NodeProcess, child_env, node_command

    from rotor_twin_msgs.msg import SteadyStatePrediction
    from rotor_twin_msgs.srv import SetSpeed

    out = Path(tempfile.mkdtemp(prefix="bench_twin_"))
    procs = {}
    for name, script, module in NODES:
        cmd = node_command(script, module) + ["--ros-args", "--params-file",
                                              str(ROOT / "config" / "twin.yaml")]
        if name == "integrator":
            cmd += ["-p", f"mode:={a.mode}", "-p", "wait_for_subscribers:=2",
                    "-p", f"blocks_per_call:={a.blocks_per_call}"]
        if name == "recorder":
            cmd += ["-p", f"bag_dir:={out / 'bag'}"]
        procs[name] = NodeProcess(name, cmd, out / f"{name}.log", child_env())
    rclpy.init()
    node = rclpy.create_node("bench_twin")
    rtf, preds = [], []
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: [
        rtf.append(float(dict((k.key, k.value) for k in s.values)["real_time_factor"]))
        for s in m.status if s.name == "integrator: pacing"], 10)
    node.create_subscription(SteadyStatePrediction, common.PREDICTION_TOPIC,
                             lambda m: preds.append((time.monotonic(), m.speeds_rad_s[0])),
                             common.LATCHED_SUB_QOS)
    cli = node.create_client(SetSpeed, common.SET_SPEED_SERVICE)
    spin = threading.Thread(target=rclpy.spin, args=(node,), daemon=True)
    spin.start()
    try:
        cli.wait_for_service(timeout_sec=60)
        while not rtf or rtf[-1] == 0.0:
            time.sleep(0.1)
        t0, c0 = time.monotonic(), cpu_s(procs["recorder"].proc.pid)
        lat = []
        for w in (420.0, 380.0, 400.0):
            t_call = time.monotonic()
            cli.call_async(SetSpeed.Request(target_rad_s=w, ramp_rad_s2=200.0))
            while not any(p[1] == w for p in preds):
                time.sleep(0.002)
            lat.append(next(p[0] for p in preds if p[1] == w) - t_call)
            time.sleep(a.seconds / 3)
        wall = time.monotonic() - t0
        rec_cpu = (cpu_s(procs["recorder"].proc.pid) - c0) / wall
        n = max(len(rtf) - 2, 1)
        print(f"mode {a.mode}, 10 kHz, blocks of 100 ({a.blocks_per_call} per call in fast "
              f"mode), {wall:.1f} s wall on "
              f"{os.cpu_count()} cores")
        print(f"integrator real-time factor: mean {sum(rtf[-n:]) / n:.2f} "
              f"(min {min(rtf[-n:]):.2f}, max {max(rtf[-n:]):.2f})")
        print("command-to-prediction latency [ms]: "
              + ", ".join(f"{1e3 * x:.0f}" for x in lat))
        print(f"recorder CPU share: {100 * rec_cpu:.1f} % of one core")
    finally:
        for name in ("integrator", "steady_state", "comparator"):
            procs[name].stop(10.0)
        procs["recorder"].stop(20.0)
        node.destroy_node()
        rclpy.try_shutdown()
        spin.join(timeout=5)
    return 0


if __name__ == "__main__":
    sys.exit(main())
