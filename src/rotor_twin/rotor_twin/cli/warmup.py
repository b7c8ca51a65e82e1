"""Precompile every numba kernel into the shared cache: ``python -m rotor_twin.cli.warmup``.

``./twin setup`` runs it when a compiled source changed or the cache is empty, so the
nodes and the CLI load machine code instead of compiling it. One group per code path
(time stepping: :mod:`rotor_twin.solvers.warmup`; harmonic balance:
:mod:`rotor_twin.solvers.harmonic_balance.warmup`); a line on stderr when a group
starts and one with its wall and CPU time when it ends:

    python -m rotor_twin.cli.warmup [--groups a,b] [--list]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

from rotor_twin.numba_cache import shared_cache_dir
from rotor_twin.solvers import warmup as time_domain
from rotor_twin.solvers.harmonic_balance import warmup as harmonic_balance

GROUPS: dict[str, Callable[[], str]] = {
    "time stepping": time_domain.time_stepping,
    "harmonic balance 1-D": harmonic_balance.one_frequency,
    "harmonic balance torus": harmonic_balance.torus,
    "Floquet": harmonic_balance.floquet,
    "continuation": harmonic_balance.continuation,
}


def warm_up(groups: list[str] | None = None, out=sys.stderr) -> float:
    """Run the warm-up groups (default: all), one line per group on ``out``;
    returns the total time (s)."""
    names = list(GROUPS) if groups is None else groups
    unknown = [g for g in names if g not in GROUPS]
    if unknown:
        raise ValueError(f"unknown warm-up group(s) {unknown} (groups: {', '.join(GROUPS)})")
    cache = shared_cache_dir()
    print(f"warm-up: numba kernels, cache {cache or 'numba default (__pycache__)'}",
          file=out, flush=True)
    total = 0.0
    for i, name in enumerate(names, 1):
        step = f"[{i}/{len(names)}] {name:<24s}"
        print(f"  {step} ...", file=out, flush=True)
        t0, c0 = time.perf_counter(), time.process_time()
        what = GROUPS[name]()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        total += wall
        print(f"  {step} {wall:6.1f} s ({cpu:5.1f} s CPU)  {what}", file=out, flush=True)
    return total


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rotor_twin.cli.warmup",
                                 description="Compile the numba kernels into the cache.")
    ap.add_argument("--groups", help="comma-separated groups (default: all)")
    ap.add_argument("--list", action="store_true", help="list the groups and exit")
    args = ap.parse_args(argv)
    if args.list:
        for name, fn in GROUPS.items():
            print(f"{name}: {' '.join((fn.__doc__ or '').split())}")
        return 0
    try:
        total = warm_up(args.groups.split(",") if args.groups else None)
    except ValueError as exc:
        ap.error(str(exc))
    print(f"warm-up done in {total:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
