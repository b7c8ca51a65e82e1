"""The README's main job from nothing, repeated: clone this checkout's HEAD into a temporary
folder, run ``./twin run`` there as a new user would (no venv, no kernel cache, none of the
project's environment), and print per run: completed or not, wall time of set-up and of the
run, the node set's start-up time, the fault reports; then whether all runs gave the same
fault reports. ``--load N`` keeps N extra CPU-bound processes (``while 1: pass``) running
during each run, for a busy machine. Loopback DDS, a domain id of its own.

Usage: .venv/bin/python benchmarks/bench_fresh_clone.py [--runs 5] [--load 1] [--keep]"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROJECT_ENV = ("VIRTUAL_ENV", "NUMBA_CACHE_DIR", "AMENT_PREFIX_PATH", "LD_LIBRARY_PATH",
               "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "PYTHONPATH", "PYTHONHOME", "MPLBACKEND",
               "TWIN_CALLER_CWD", "CMAKE_PREFIX_PATH", "PYTHONUNBUFFERED")
PROJECT_PREFIXES = ("ROS_", "FASTDDS_", "RMW_", "PYTEST_", "ROTOR_TWIN_")
REPORT = re.compile(r"^\s+t =\s*([0-9.]+) s\s+(\S+)\s+at (.+?)\s+(RAISED|cleared)\s+onset")


def new_user_env(domain_id: int) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in PROJECT_ENV and not k.startswith(PROJECT_PREFIXES)}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if p and "/.venv/" not in p + "/")
    env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


def one_run(i: int, base: Path, domain_id: int, load: int, keep: bool) -> dict:
    clone = base / f"clone_{i}"
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
    hogs = [subprocess.Popen([sys.executable, "-c", "while 1: pass"]) for _ in range(load)]
    t0 = time.monotonic()
    try:
        run = subprocess.run(["./twin", "run"], cwd=clone, env=new_user_env(domain_id),
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    wall = time.monotonic() - t0
    out = run.stdout
    (base / f"run_{i}.log").write_text(out)
    m = re.search(r"setup complete in (\d+) s", out)
    up = re.search(r"node set up in (.+?);", out)
    res = {"rc": run.returncode, "wall_s": wall, "setup_s": float(m[1]) if m else float("nan"),
           "startup": up[1] if up else "-",
           "reports": [(float(r[1]), r[2], r[3], r[4])
                       for r in map(REPORT.match, out.splitlines()) if r],
           "completed": run.returncode == 0 and "twin run: " in out}
    if not keep:
        shutil.rmtree(clone, ignore_errors=True)
    return res


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--load", type=int, default=0, help="extra CPU-bound processes")
    ap.add_argument("--keep", action="store_true", help="keep the clones")
    a = ap.parse_args()
    sys.path.insert(0, str(ROOT / "src" / "rotor_twin"))
    from rotor_twin.nodes.domain import claim_free_domain

    claim = claim_free_domain()
    base = Path(tempfile.mkdtemp(prefix="bench_fresh_clone_"))
    print(f"{a.runs} fresh clones of {ROOT} (HEAD), ./twin run in each, "
          f"{a.load} extra CPU-bound process(es), {os.cpu_count()} cores; logs in {base}")
    results = []
    try:
        for i in range(a.runs):
            r = one_run(i, base, claim.domain_id, a.load, a.keep)
            results.append(r)
            state = "completed" if r["completed"] else f"FAILED (rc {r['rc']})"
            print(f"run {i + 1}: {state}"
                  f", {r['wall_s']:.0f} s wall (set-up {r['setup_s']:.0f} s, node set up in "
                  f"{r['startup']}), {len(r['reports'])} fault reports", flush=True)
    finally:
        claim.release()
    for t, kind, plane, what in results[0]["reports"] if results else []:
        print(f"  t = {t:7.3f} s  {kind:11s} at {plane:8s} {what}")
    same = all(r["reports"] == results[0]["reports"] for r in results)
    print(f"all completed: {all(r['completed'] for r in results)}; identical fault reports: "
          f"{same}")
    return 0 if same and all(r["completed"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
