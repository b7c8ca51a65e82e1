"""A long fast-mode run of the node set: ``rotor-twin launch config/twin.yaml --mode fast
--duration S`` (default 1800 s), as the launcher runs it. Prints whether it completed, the
wall time, the real-time factor, start-up time, probe blocks published vs recorded (and the
sequence gaps in the bag). Loopback DDS, a domain id of its own.

Usage: .venv/bin/python benchmarks/bench_long_run.py [--duration 1800] [--output DIR]"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".venv" / "numba_cache"))  # as ./twin


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=1800.0, help="simulated s")
    ap.add_argument("--output", type=Path, help="run folder (default: a temporary one)")
    a = ap.parse_args()
    from rotor_twin.io.bag_reader import open_bag
    from rotor_twin.nodes.domain import claim_free_domain
    from rotor_twin.nodes.launch import LaunchError, launch
    from rotor_twin.nodes.loopback import apply_loopback_profile

    apply_loopback_profile()  # this process's DDS (the launcher's monitor) on loopback too
    claim = claim_free_domain()
    os.environ["ROS_DOMAIN_ID"] = str(claim.domain_id)
    out = a.output or Path(tempfile.mkdtemp(prefix="bench_long_run_"))
    t0 = time.monotonic()
    try:
        res = launch(ROOT / "config" / "twin.yaml", output_dir=out, duration_s=a.duration,
                     mode="fast", progress=lambda s: print(f"  {s}", flush=True))
    except LaunchError as exc:
        print(f"FAILED after {time.monotonic() - t0:.0f} s: {exc}")
        return 1
    finally:
        claim.release()
    run_s = res.wall_time_s - res.startup_s
    with open_bag(res.bag_dir) as bag:
        seqs = [int(bag.decode(m).sequence) for m in bag.messages(["/rotor/probes"])]
    gaps = sum(1 for x, y in zip(seqs, seqs[1:], strict=False) if y != x + 1)
    print(f"fast mode --duration {a.duration:g}: "
          f"{'completed' if res.sim_time_s >= a.duration - 1e-6 else 'INCOMPLETE'}, "
          f"{res.sim_time_s:.2f} s simulated in {run_s:.0f} s wall after a "
          f"{res.startup_s:.0f} s start-up ({res.sim_time_s / run_s:.2f}x real time)")
    print(f"probe blocks: published {res.integrator_blocks}, recorded {len(seqs)}, "
          f"sequence gaps {gaps}; bag {res.bag_dir}")
    return 0 if res.sim_time_s >= a.duration - 1e-6 and gaps == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
