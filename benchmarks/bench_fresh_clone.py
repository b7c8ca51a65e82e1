"""The README's main job from nothing, repeated: clone this checkout's HEAD into a temporary
folder and, as a new user would there (no venv, no kernel cache, none of the project's
environment), time ``./twin setup`` and then ``./twin run``; print per run: completed or
not, the wall times of set-up and of the run, the node set's start-up time, the fault
reports. ``--warm N`` then runs ``./twin run`` N more times in the last clone (venv and
kernel cache warm). At the end: whether every run, fresh and warm, gave the same fault
reports. ``--load N`` keeps N extra CPU-bound processes (``while 1: pass``) running during
each fresh clone's set-up and run, for a busy machine. Loopback DDS, a domain id of its own.

Usage: .venv/bin/python benchmarks/bench_fresh_clone.py [--runs 5] [--warm 20] [--load 1]
       [--warm-dir CHECKOUT] [--keep]"""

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


def timed(cmd: list[str], cwd: Path, env: dict[str, str], log: Path) -> tuple[int, float, str]:
    """Run ``cmd``; (exit status, wall time s, output), the output also written to ``log``."""
    t0 = time.monotonic()
    run = subprocess.run(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    wall = time.monotonic() - t0
    log.write_text(run.stdout)
    return run.returncode, wall, run.stdout


def parse_run(rc: int, wall: float, out: str) -> dict:
    up = re.search(r"node set up in (.+?);", out)
    return {"rc": rc, "run_s": wall, "startup": up[1] if up else "-",
            # whole lines: time, kind, plane, raised/cleared, onset, confidence
            "reports": [ln.strip() for ln in out.splitlines() if REPORT.match(ln)],
            "completed": rc == 0 and "twin run: " in out}


def fresh_run(i: int, base: Path, env: dict[str, str], load: int) -> dict:
    """Clone, ``./twin setup``, ``./twin run``; with ``load`` CPU hogs beside both."""
    clone = base / f"clone_{i}"
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
    hogs = [subprocess.Popen([sys.executable, "-c", "while 1: pass"]) for _ in range(load)]
    try:
        rc_setup, setup_s, _ = timed(["./twin", "setup"], clone, env, base / f"setup_{i}.log")
        res = parse_run(*timed(["./twin", "run"], clone, env, base / f"run_{i}.log"))
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    res.update(setup_s=setup_s, clone=clone)
    if rc_setup:
        res.update(completed=False, rc=rc_setup)
    return res


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5, help="fresh clones")
    ap.add_argument("--warm", type=int, default=0, help="warm runs in the last clone")
    ap.add_argument("--warm-dir", type=Path,
                    help="run the warm runs in this set-up checkout instead of the last clone")
    ap.add_argument("--load", type=int, default=0, help="extra CPU-bound processes")
    ap.add_argument("--keep", action="store_true", help="keep the clones")
    a = ap.parse_args()
    sys.path.insert(0, str(ROOT / "src" / "rotor_twin"))
    from rotor_twin.nodes.domain import claim_free_domain

    claim = claim_free_domain()
    env = new_user_env(claim.domain_id)
    base = Path(tempfile.mkdtemp(prefix="bench_fresh_clone_"))
    print(f"{a.runs} fresh clones of {ROOT} (HEAD), ./twin setup then ./twin run in each, "
          f"{a.load} extra CPU-bound process(es), then {a.warm} warm ./twin run "
          f"in {a.warm_dir or 'the last clone'}; "
          f"{os.cpu_count()} cores; logs in {base}", flush=True)
    results, clones = [], []
    try:
        for i in range(a.runs):
            r = fresh_run(i, base, env, a.load)
            results.append(r)
            clones.append(r["clone"])
            if not a.keep and len(clones) > 1:  # a venv is large: keep only the last
                shutil.rmtree(clones[-2], ignore_errors=True)
            state = "completed" if r["completed"] else f"FAILED (rc {r['rc']})"
            print(f"fresh {i + 1}: {state}, ./twin setup {r['setup_s']:.0f} s, ./twin run "
                  f"{r['run_s']:.0f} s (node set up in {r['startup']}), "
                  f"{len(r['reports'])} fault reports", flush=True)
        warm_dir = a.warm_dir.resolve() if a.warm_dir else (clones[-1] if clones else None)
        for j in range(a.warm if warm_dir else 0):
            r = parse_run(*timed(["./twin", "run"], warm_dir, env, base / f"warm_{j}.log"))
            results.append(r)
            state = "completed" if r["completed"] else f"FAILED (rc {r['rc']})"
            print(f"warm {j + 1}: {state}, ./twin run {r['run_s']:.0f} s (node set up in "
                  f"{r['startup']}), {len(r['reports'])} fault reports", flush=True)
    finally:
        claim.release()
        if not a.keep:
            for c in clones:
                shutil.rmtree(c, ignore_errors=True)
    for line in results[0]["reports"] if results else []:
        print(f"  {line}")
    same = sum(r["reports"] == results[0]["reports"] for r in results) if results else 0
    done = sum(r["completed"] for r in results)
    for label, rs in (("fresh", results[:a.runs]), ("warm", results[a.runs:])):
        if rs:
            walls = sorted(r["run_s"] for r in rs)
            print(f"{label}: {len(rs)} runs, ./twin run wall min {walls[0]:.0f} s, median "
                  f"{walls[len(walls) // 2]:.0f} s, max {walls[-1]:.0f} s")
    print(f"completed: {done} of {len(results)}; fault reports identical to run 1: {same} of "
          f"{len(results)}")
    return 0 if results and same == done == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
