"""Cost of the Foxglove bridge: the integrator's real-time factor (fast mode, uncapped) with
and without the bridge (with a WebSocket client subscribed to every channel), and the
bridge process's CPU share, side by side in one run. Loopback DDS, own domain.

Usage: .venv/bin/python benchmarks/bench_foxglove_bridge.py [--seconds 20] [--rounds 2]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "ros"))  # the tests' WebSocket client
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 50 + 40))


def cpu_s(pid: int) -> float:
    f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def sim_time(status: dict) -> float:
    return float(status.get("sim_time_s", "nan"))


def run(bridge: bool, seconds: float, out: Path, status: dict) -> tuple[float, float, int]:
    """(integrator real-time factor, bridge CPU share of one core, messages to the client)"""
    from rotor_twin.nodes.launch import NodeProcess, child_env, node_command
    from ws_client import WebSocket

    config = str(ROOT / "config" / "twin.yaml")
    procs = {"integrator": NodeProcess(
        "integrator", node_command("rotor-twin-integrator", "rotor_twin.nodes.integrator")
        + ["--ros-args", "--params-file", config, "-p", "mode:=fast",
           "-p", "initial_speed_rad_s:=450.0"], out / f"integrator_{bridge}.log", child_env())}
    received = [0]
    stop = threading.Event()
    try:
        if bridge:
            procs["bridge"] = NodeProcess(
                "bridge", node_command("rotor-twin-foxglove-bridge",
                                       "rotor_twin.nodes.foxglove_bridge")
                + ["--ros-args", "--params-file", config, "-p", "port:=0",
                   "-p", "use_sim_time:=false"], out / "bridge.log", child_env())
            while "port" not in status:
                time.sleep(0.1)
            ws = WebSocket("127.0.0.1", int(status["port"]), "foxglove.sdk.v1")
            channels = {}
            while len(channels) < 9:
                op, data = ws.recv()
                if op == 1 and json.loads(data).get("op") == "advertise":
                    channels.update({c["id"]: c for c in json.loads(data)["channels"]})
            ws.send_json({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": c} for i, c in enumerate(channels)]})

            def drain() -> None:
                while not stop.is_set():
                    op, _ = ws.recv()
                    received[0] += op == 2

            threading.Thread(target=drain, daemon=True).start()
        while sim_time(status) != sim_time(status) or sim_time(status) < 1.0:  # warmed up
            time.sleep(0.1)
        w0, s0 = time.monotonic(), sim_time(status)
        c0 = cpu_s(procs["bridge"].proc.pid) if bridge else 0.0
        time.sleep(seconds)
        wall = time.monotonic() - w0
        rtf = (sim_time(status) - s0) / wall
        share = (cpu_s(procs["bridge"].proc.pid) - c0) / wall if bridge else 0.0
        return rtf, share, received[0]
    finally:
        stop.set()
        for p in procs.values():
            p.stop(10.0)
        status.clear()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=2)
    a = ap.parse_args()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rotor_twin.nodes.loopback import apply_loopback_profile

    apply_loopback_profile()
    rclpy.init()
    node = rclpy.create_node("bench_bridge")
    status: dict = {}

    def on_diag(m) -> None:
        for s in m.status:
            kv = {k.key: k.value for k in s.values}
            if s.name == "integrator: pacing":
                status["sim_time_s"] = kv["sim_time_s"]
            elif s.name == "foxglove_bridge: server":
                status["port"] = kv["port"]

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
    spin = threading.Thread(target=rclpy.spin, args=(node,), daemon=True)
    spin.start()
    out = Path(tempfile.mkdtemp(prefix="bench_bridge_"))
    rows = []
    try:
        for _ in range(a.rounds):
            for bridge in (False, True):
                rows.append((bridge, *run(bridge, a.seconds, out, status)))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"integrator fast mode (uncapped), 10 kHz, {a.seconds:g} s wall per run, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    for bridge, rtf, share, n in rows:
        print(f"  {'with bridge + client' if bridge else 'without bridge      '}: real-time "
              f"factor {rtf:6.2f}" + (f", bridge CPU {100 * share:5.1f} % of one core, "
                                      f"{n} messages to the client" if bridge else ""))
    without = [r[1] for r in rows if not r[0]]
    with_ = [r[1] for r in rows if r[0]]
    print(f"ratio (with / without): {sum(with_) / sum(without):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
