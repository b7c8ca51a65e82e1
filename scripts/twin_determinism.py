"""Run a twin scenario N times in fast mode and check that every run gives the same result.

Each run is ``rotor-twin launch`` (the launcher, four node processes, loopback DDS, its
own ROS domain); its bag is read back and compared with the first run's: the probe
data (hash of every block), the predictions, the speed commands and the fault reports
(kinds, planes, times, confidences, evidence), and the fault reports the launcher saw
live. It also prints, per topic of the first run's bag, max |log time - header stamp|.
``--burn K`` keeps K busy-looping processes running meanwhile (a loaded machine).

    .venv/bin/python scripts/twin_determinism.py --runs 20            # the default scenario
    .venv/bin/python scripts/twin_determinism.py --runs 5 --burn 2 --keep runs/det

Exit status 0 when all runs are identical.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def _burn() -> None:  # pragma: no cover - load generator
    x = 0
    while True:
        x = (x * 1103515245 + 12345) % 2**31


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--config", default=str(ROOT / "config" / "twin.yaml"))
    ap.add_argument("--scenario", default=str(ROOT / "config" / "scenario_default.yaml"))
    ap.add_argument("--burn", type=int, default=0, help="CPU-burning processes meanwhile")
    ap.add_argument("--keep", metavar="DIR", help="keep the run directories here")
    args = ap.parse_args(argv)

    from rotor_twin.analysis.run_digest import log_time_offsets, run_digest
    from rotor_twin.nodes.domain import claim_free_domain
    from rotor_twin.nodes.launch import launch
    from rotor_twin.nodes.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    base = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="twin_det_"))
    base.mkdir(parents=True, exist_ok=True)
    burners = [multiprocessing.Process(target=_burn, daemon=True) for _ in range(args.burn)]
    for b in burners:
        b.start()
    claim = claim_free_domain(os.getpid() % 101 + 1)
    os.environ["ROS_DOMAIN_ID"] = str(claim.domain_id)
    first = None
    same = 0
    try:
        for i in range(args.runs):
            out = base / f"run_{i:02d}"
            shutil.rmtree(out, ignore_errors=True)
            t = time.monotonic()
            res = launch(Path(args.config), output_dir=out, scenario=scenario,
                         progress=lambda s: None)
            wall = time.monotonic() - t
            digest = run_digest(res.bag_dir)
            live = [(round(f.stamp_s, 9), f.kind, f.plane, f.active, f.confidence,
                     round(f.onset_s, 9)) for f in res.fault_flags]
            recorded = [k[:6] for k in digest.fault_reports]
            problems = [] if live == recorded else [f"live reports {live} != bag {recorded}"]
            if first is None:
                first = digest
                print(f"run {i:2d}: {wall:6.1f} s wall, {digest.probe_blocks} blocks "
                      f"(sha256 {digest.probe_sha256[:16]}), {len(digest.predictions)} "
                      f"predictions, {len(digest.fault_reports)} fault reports:")
                for k in digest.fault_reports:
                    print(f"    t = {k[0]:7.3f} s  {k[1]:11s} at {k[2]:8s} "
                          f"{'RAISED ' if k[3] else 'cleared'}  onset {k[5]:.3f} s, "
                          f"confidence {k[4]:.6f}, {len(k[6])} evidence items")
                print("  max |log time - header stamp| per topic (first run's bag):")
                for topic, o in sorted(log_time_offsets(res.bag_dir).items()):
                    print(f"    {topic:24s} {o.messages:6d} messages  max {o.max_abs_s * 1e3:7.3f}"
                          f" ms  mean {o.mean_s * 1e3:+7.3f} ms")
            else:
                problems += digest.differences(first)
            if problems:
                print(f"run {i:2d}: {wall:6.1f} s wall, DIFFERENT:")
                for p in problems:
                    print(f"    {p}")
            else:
                same += 1
                if i:
                    print(f"run {i:2d}: {wall:6.1f} s wall, identical "
                          f"({len(digest.fault_reports)} fault reports)")
            sys.stdout.flush()
    finally:
        for b in burners:
            b.terminate()
        claim.release()
        if not args.keep:
            shutil.rmtree(base, ignore_errors=True)
    print(f"{same} of {args.runs} runs identical to the first"
          + (f" (with {args.burn} CPU burners)" if args.burn else ""))
    return 0 if same == args.runs else 1


if __name__ == "__main__":
    raise SystemExit(main())
