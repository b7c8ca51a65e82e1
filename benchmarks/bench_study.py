"""Benchmark: one harmonic-balance (+ stability) study run serially and on a local Dask
cluster of 2 workers, in the same run (not a test).

The rub map of the two-span rotor (speed x clearance grid, full annular rub at node 24):
both runs write Parquet; the tables must be identical (bit for bit, the per-case wall time
aside). Prints the wall times side by side, their ratio and the case rate.

    PYTHONPATH=$PWD/src/rotor_twin python benchmarks/bench_study.py [N_SPEEDS N_CLEARANCES]
        [--no-stability] [--plot PREFIX]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rotor_twin.studies import parse_study, read_table, run_study
from rotor_twin.studies.store import table_differences


def study(n_speeds: int, n_clear: int, stability: bool):
    return parse_study({
        "name": "two_span_rub_map",
        "rotor": "two_span.yaml",
        "solver": "harmonic_balance",
        "faults": ["rub"],
        "harmonics": 3,
        "stability": stability,
        "nodes": [24, 8],
        "parameters": [
            {"path": "speed", "from": 300.0, "to": 700.0, "n": n_speeds},
            {"path": "faults.rub.clearance_m", "from": 4.0e-5, "to": 1.6e-4, "n": n_clear},
        ],
    }, "<bench>")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("n_speeds", type=int, nargs="?", default=40)
    ap.add_argument("n_clearances", type=int, nargs="?", default=25)
    ap.add_argument("--no-stability", action="store_true")
    ap.add_argument("--plot", metavar="PREFIX")
    a = ap.parse_args()
    s = study(a.n_speeds, a.n_clearances, not a.no_stability)
    print(f"study: {s.n_cases} HB cases (two_span rub map, H=3, stability "
          f"{'on' if s.stability else 'off'})")
    with tempfile.TemporaryDirectory() as tmp:
        # warm this process's caches (compiled kernels) with one case, outside the timing
        run_study(s, Path(tmp) / "warm", workers=0, progress=False, max_cases=1)
        t = time.perf_counter()
        serial = run_study(s, Path(tmp) / "serial", workers=0, progress=False)
        t_serial = time.perf_counter() - t
        t = time.perf_counter()
        dask = run_study(s, Path(tmp) / "dask", workers=2, progress=False)
        t_dask = time.perf_counter() - t
        # the same on a cluster that is already up with its workers warm (--scheduler)
        from rotor_twin.studies.runner import local_cluster

        with local_cluster(2) as cluster:
            addr = cluster.scheduler_address
            run_study(s, Path(tmp) / "warm2", scheduler=addr, progress=False, max_cases=8,
                      chunk=1)
            t = time.perf_counter()
            run_study(s, Path(tmp) / "dask_up", scheduler=addr, progress=False)
            t_up = time.perf_counter() - t
        A, B = read_table(Path(tmp) / "serial"), read_table(Path(tmp) / "dask")
        diff = table_differences(A, B) + table_differences(A, read_table(Path(tmp) / "dask_up"))
        failed = serial.failed
        if a.plot:
            import matplotlib

            matplotlib.use("Agg")
            from rotor_twin.plots.studies import plot_rub_map, plot_scatter_matrix

            data = {c: A.column(c).to_numpy(zero_copy_only=False) for c in A.column_names}
            plot_rub_map(data, "p_speed", "p_faults_rub_clearance_m", f"{a.plot}_rubmap.png",
                         title="two-span rotor: rub map (HB, node 24)")
            plot_scatter_matrix(data, ["p_speed", "p_faults_rub_clearance_m", "max_radius_n24",
                                       "amp_1x_n8"], color="contact_fraction",
                                path=f"{a.plot}_scatter.png")
            print(f"wrote {a.plot}_rubmap.png, {a.plot}_scatter.png")
    print(f"{'run':<28}{'wall (s)':>10}{'cases/s':>10}")
    print(f"{'serial (this process)':<28}{t_serial:10.1f}{s.n_cases / t_serial:10.1f}")
    print(f"{'dask local, 2 workers':<28}{t_dask:10.1f}{s.n_cases / t_dask:10.1f}")
    print(f"{'dask, cluster up and warm':<28}{t_up:10.1f}{s.n_cases / t_up:10.1f}")
    print(f"ratio serial / dask: {t_serial / t_dask:.2f} (cold: the wall includes starting the "
          f"cluster and loading the kernels in the workers), {t_serial / t_up:.2f} (warm)")
    print(f"cases not converged: {failed} (serial), {dask.failed} (dask) of {s.n_cases}")
    print("tables identical (cost_s aside): " + ("yes" if not diff else f"NO: {diff}"))


if __name__ == "__main__":
    main()
