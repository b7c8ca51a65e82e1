"""rocket-fft (numpy's FFT inside numba) against the own radix-2 FFT of the harmonic balance.

Run:  PYTHONPATH=src/rotor_twin python benchmarks/bench_fft.py [--quick]

The compiled HB Newton (``solvers/harmonic_balance/newton_compiled.py``) transforms
the fault fields of the AFT grid, 256 samples a column, one column per fault
coordinate (m + 1 of them), forward every residual and Jacobian and inverse for the
synthesis. Both ways run here on the same arrays, in one process, interleaved
(rounds alternate which goes first), each timed inside a compiled loop so that no
Python call is counted: the own FFT two real columns per complex transform
(:func:`fft_compiled.rfft_two` / :func:`irfft_two`), rocket-fft
``np.fft.rfft(fields, axis=0)`` / ``np.fft.irfft(spec, n, axis=0)`` on the whole
block (what would replace it in the HB Newton); and the synthesis, one unnormalised inverse
complex transform per fault DOF (``fft_inplace`` a row; ``np.fft.ifft(S, axis=1,
norm="forward")``), rows = fault DOFs. Columns 2 and 8 are the dual rotor's partial rub
(m = 2 fault DOFs: 2 force columns, 2 m² = 8 Jacobian columns). Prints µs per block
and the ratio rocket / own (< 1: rocket-fft faster). Results agree to 1e-12 first (else it stops).
The decision and its figures are in docs/architecture.md: the own FFT stays (faster
on the HB's few-DOF synthesis; benchmarks/ab_compare.py's ``HB Newton`` was 5-7 %
slower with rocket-fft in its place).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import rocket_fft  # noqa: F401  (registers numpy.fft for numba; pinned in requirements.lock)
from numba import njit
from rotor_twin.solvers.harmonic_balance.fft_compiled import (
    fft_inplace,
    fft_tables,
    irfft_two,
    rfft_two,
)


@njit(cache=True)
def own_forward(fields, spec, tables, work, reps):
    c = fields.shape[1]
    for _ in range(reps):
        for i in range(0, c - 1, 2):
            rfft_two(fields[:, i], fields[:, i + 1], tables, spec[:, i], spec[:, i + 1], work)
        if c % 2:
            rfft_two(fields[:, c - 2], fields[:, c - 1], tables, spec[:, c - 2],
                     spec[:, c - 1], work)
    return spec


@njit(cache=True)
def own_inverse(spec, x, tables, work, reps):
    c = spec.shape[1]
    for _ in range(reps):
        for i in range(0, c - 1, 2):
            irfft_two(spec[:, i], spec[:, i + 1], tables, x[:, i], x[:, i + 1], work)
        if c % 2:
            irfft_two(spec[:, c - 2], spec[:, c - 1], tables, x[:, c - 2], x[:, c - 1], work)
    return x


@njit(cache=True)
def own_synthesis(S, xr, xi, tables, reps):
    for _ in range(reps):
        for i in range(S.shape[0]):
            for t in range(S.shape[1]):
                xr[i, t] = S[i, t].real
                xi[i, t] = S[i, t].imag
            fft_inplace(xr[i], xi[i], tables, 1.0)
    return xr


@njit(cache=True)
def rocket_synthesis(S, reps):
    out = np.fft.ifft(S, axis=1, norm="forward")
    for _ in range(reps - 1):
        out = np.fft.ifft(S, axis=1, norm="forward")
    return out


@njit(cache=True)
def rocket_forward(fields, reps):
    out = np.fft.rfft(fields, axis=0)
    for _ in range(reps - 1):
        out = np.fft.rfft(fields, axis=0)
    return out


@njit(cache=True)
def rocket_inverse(spec, n, reps):
    out = np.fft.irfft(spec, n, axis=0)
    for _ in range(reps - 1):
        out = np.fft.irfft(spec, n, axis=0)
    return out


def timed(fn, reps: int) -> float:
    """µs per block of one call of ``fn(reps)``."""
    t0 = time.perf_counter()
    fn(reps)
    return 1e6 * (time.perf_counter() - t0) / reps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer rounds")
    ap.add_argument("--samples", type=int, default=256)
    args = ap.parse_args()
    n = args.samples
    rounds, reps = (5, 2000) if args.quick else (15, 5000)
    tables = fft_tables(n)
    work = np.empty((2, n))
    rng = np.random.default_rng(1)
    print(f"FFT of {n}-point real columns, {rounds} interleaved rounds of {reps} blocks; "
          "median µs per block")
    print(f"{'columns':>8}{'':>11}{'own':>10}{'rocket':>10}{'rocket/own':>12}")
    for c in (2, 3, 8, 9):
        fields = rng.standard_normal((n, c))
        spec = np.empty((n // 2 + 1, c), dtype=np.complex128)
        x = np.empty((n, c))
        ref = np.fft.rfft(fields, axis=0)
        own_forward(fields, spec, tables, work, 1)
        got = rocket_forward(fields, 1)
        if not (np.allclose(spec, ref, atol=1e-12 * n) and np.allclose(got, ref, atol=1e-12 * n)):
            raise SystemExit("bench_fft: the forward transforms disagree with numpy")
        own_inverse(ref, x, tables, work, 1)
        back = rocket_inverse(ref, n, 1)
        if not (np.allclose(x, fields, atol=1e-12) and np.allclose(back, fields, atol=1e-12)):
            raise SystemExit("bench_fft: the inverse transforms disagree with numpy")
        S = rng.standard_normal((c, n)) + 1j * rng.standard_normal((c, n))
        xr, xi = np.empty((c, n)), np.empty((c, n))
        own_synthesis(S, xr, xi, tables, 1)
        if not np.allclose(xr + 1j * xi, rocket_synthesis(S, 1), atol=1e-12 * n):
            raise SystemExit("bench_fft: the synthesis transforms disagree")
        res = {k: [] for k in ("own_f", "rocket_f", "own_i", "rocket_i", "own_s", "rocket_s")}
        runs = {"own_f": lambda r, f=fields, s=spec: own_forward(f, s, tables, work, r),
                "rocket_f": lambda r, f=fields: rocket_forward(f, r),
                "own_i": lambda r, s=ref, o=x: own_inverse(s, o, tables, work, r),
                "rocket_i": lambda r, s=ref: rocket_inverse(s, n, r),
                "own_s": lambda r, s=S, a=xr, b=xi: own_synthesis(s, a, b, tables, r),
                "rocket_s": lambda r, s=S: rocket_synthesis(s, r)}
        for k in range(rounds):
            order = list(runs) if k % 2 == 0 else list(runs)[::-1]
            for key in order:
                res[key].append(timed(runs[key], reps))
        med = {k: float(np.median(v)) for k, v in res.items()}
        for what, o, r in (("forward", med["own_f"], med["rocket_f"]),
                           ("inverse", med["own_i"], med["rocket_i"]),
                           ("synthesis", med["own_s"], med["rocket_s"])):
            print(f"{c:>8}{what:>11}{o:>10.2f}{r:>10.2f}{r / o:>12.2f}")


if __name__ == "__main__":
    main()
