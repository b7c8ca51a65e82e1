#!/usr/bin/env python3
"""The large fuzz run of issue 17: hostile variants of the paper's rotor files fed to
``rotor-twin modes FILE --json``, each judged (clean error, valid answer, nonsense,
traceback, hang) within a wall-time bound.

    .venv/bin/python scripts/fuzz_rotor_files.py --cases 5000 [--start 0] [--timeout 20]

Prints the counts by verdict and by mutation family, the slowest cases, and every case
that is not a clean error or a valid answer (with its seed: ``--only SEED`` reruns one
and ``--write SEED FILE`` writes its file). The variants and the judge are those of the
suite's fuzz test (tests/fuzz/rotor_variants.py); the suite runs a few hundred, this runs
thousands. Runs in this process (one interpreter), sequentially: about 0.1 to 1 s a case on
a busy 2-core machine.
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "fuzz"))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

from cli_runner import run_cli  # noqa: E402
from rotor_variants import judge, variant  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=5000)
    ap.add_argument("--start", type=int, default=0, help="first seed")
    ap.add_argument("--timeout", type=float, default=20.0,
                    help="wall seconds after which a case counts as a hang (default 20)")
    ap.add_argument("--only", type=int, default=None, metavar="SEED", help="run one case")
    ap.add_argument("--write", nargs=2, metavar=("SEED", "FILE"), help="write a case's file")
    ap.add_argument("--quiet", action="store_true", help="no per-problem lines")
    args = ap.parse_args()

    if args.write:
        family, data = variant(int(args.write[0]))
        Path(args.write[1]).write_bytes(data)
        print(f"seed {args.write[0]}: {family} -> {args.write[1]} ({len(data)} bytes)")
        return 0
    seeds = [args.only] if args.only is not None else range(args.start,
                                                             args.start + args.cases)
    verdicts: collections.Counter[str] = collections.Counter()
    by_family: dict[str, collections.Counter[str]] = collections.defaultdict(
        collections.Counter)
    problems: list[tuple[int, str, str, str]] = []
    slowest: list[tuple[float, int, str, str]] = []
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "variant.yaml"
        for n, seed in enumerate(seeds, 1):
            family, data = variant(seed)
            path.write_bytes(data)
            run = run_cli(["modes", str(path), "--json"], args.timeout)
            if run.hung or run.seconds > args.timeout:
                verdict, detail = "hang", f"{run.seconds:.1f} s"
            else:
                verdict, detail = judge(run.rc, run.stdout, run.stderr)
            verdicts[verdict] += 1
            for fam in family.split("+"):
                by_family[fam][verdict] += 1
            slowest = sorted(slowest + [(run.seconds, seed, family, verdict)],
                             reverse=True)[:8]
            if verdict not in ("error", "accepted"):
                problems.append((seed, family, verdict, detail))
                if not args.quiet:
                    print(f"  seed {seed} [{family}] {verdict}: {detail[-300:]}", flush=True)
            if args.only is not None:
                print(f"seed {seed} [{family}] {verdict} in {run.seconds:.2f} s: {detail}")
                print(run.stderr[-2000:])
            if n % 250 == 0:
                el = time.perf_counter() - t_start
                print(f"{n} cases in {el:.0f} s: {dict(verdicts)}", flush=True)
    elapsed = time.perf_counter() - t_start
    total = sum(verdicts.values())
    print(f"\nfuzz: {total} variants of the paper's rotor files, seeds {seeds[0]}.."
          f"{seeds[-1]}, `rotor-twin modes FILE --json`, bound {args.timeout:g} s, "
          f"{elapsed:.0f} s wall")
    for v in ("error", "accepted", "nonsense", "traceback", "hang"):
        print(f"  {v:<10} {verdicts.get(v, 0):6d}")
    print("by mutation family (error / accepted / other):")
    for fam in sorted(by_family):
        c = by_family[fam]
        other = sum(c.values()) - c["error"] - c["accepted"]
        print(f"  {fam:<18} {c['error']:6d} {c['accepted']:6d} {other:6d}")
    print("slowest cases:")
    for s, seed, fam, v in slowest:
        print(f"  {s:7.2f} s  seed {seed} [{fam}] {v}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
