"""``rotor-twin study STUDY.yaml``: a parameter study, serially or on Dask, to Parquet.

Results land in ``--out`` (default ``STUDY.results/``) as Parquet parts written as cases
finish; run the same command again to resume an interrupted study. ``--plot`` draws the
response surface / scatter matrix / rub map of the finished cases (see docs/studies.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rotor_twin.cli.common import headless_plots, write_json
from rotor_twin.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("study", help="parameter study (grid/LHS/Sobol) on Dask, to Parquet",
                       description="Run the cases of a study file with harmonic balance or "
                       "Newmark: on a local Dask cluster (default, 127.0.0.1 only), on a "
                       "scheduler (--scheduler) or serially (--workers 0). Resumes an "
                       "interrupted study in the same --out.")
    p.add_argument("study", metavar="STUDY.yaml", help="study file")
    p.add_argument("--out", metavar="DIR", help="results folder (default: STUDY.results)")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="local cluster worker processes (default 2; 0 = serial, no Dask)")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="run on an existing Dask scheduler instead of a local cluster")
    p.add_argument("--chunk", type=int, metavar="K", help="cases per task (default: automatic)")
    p.add_argument("--max-cases", type=int, metavar="N",
                   help="run at most N new cases, then stop (resume later)")
    p.add_argument("--fresh", action="store_true", help="discard earlier results in --out")
    p.add_argument("--export", metavar="FILE.parquet",
                   help="also write all finished cases as one Parquet table")
    p.add_argument("--plot", metavar="PREFIX",
                   help="write PREFIX_surface.png, PREFIX_scatter.png (and PREFIX_rubmap.png "
                        "for a speed x clearance study)")
    p.add_argument("--z", default="max_radius", metavar="COLUMN",
                   help="result shown by the response surface (default max_radius)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def plot_study(table, study, prefix: str, z: str) -> list[str]:
    """The study's figures from its table; returns the files written."""
    headless_plots()
    from rotor_twin.plots.studies import (
        plot_response_surface,
        plot_rub_map,
        plot_scatter_matrix,
    )

    data = {c: table.column(c).to_numpy(zero_copy_only=False) for c in table.column_names}
    pcols = [p.column for p in study.parameters]
    if z not in data:
        raise UserError(f"--z {z}: not a column of the study (columns: {', '.join(data)})")
    written = []
    if len(pcols) >= 2:
        logs = {p.column: p.log for p in study.parameters}
        f = f"{prefix}_surface.png"
        plot_response_surface(data, pcols[0], pcols[1], z, f, logx=logs[pcols[0]],
                              logy=logs[pcols[1]], title=f"{study.name}: {z}")
        written.append(f)
    f = f"{prefix}_scatter.png"
    plot_scatter_matrix(data, pcols + [z], color="contact_fraction", path=f,
                        title=f"{study.name}: {len(data['case'])} cases")
    written.append(f)
    speed = next((c for c in pcols if c == "p_speed"), None)
    clear = next((c for c in pcols if c.endswith("clearance_m")), None)
    if speed and clear:
        f = f"{prefix}_rubmap.png"
        plot_rub_map(data, speed, clear, f, title=f"{study.name}: rub map")
        written.append(f)
    return written


def run(args: argparse.Namespace) -> int:
    from rotor_twin.studies import load_study, read_table, run_study

    study = load_study(args.study)
    if args.workers < 0:
        raise UserError(f"--workers must be >= 0, got {args.workers}")
    if args.chunk is not None and args.chunk < 1:
        raise UserError(f"--chunk must be >= 1, got {args.chunk}")
    out = Path(args.out) if args.out else Path(args.study).with_suffix(".results")
    res = run_study(study, out, scheduler=args.scheduler, workers=args.workers,
                    chunk=args.chunk, progress=not args.no_progress and not args.json,
                    fresh=args.fresh, max_cases=args.max_cases)
    table = read_table(out)
    conv = np.asarray(table.column("converged").to_numpy(zero_copy_only=False), dtype=bool)
    written = []
    if args.export:
        import pyarrow.parquet as pq

        pq.write_table(table, args.export)
        written.append(args.export)
    if args.plot:
        written += plot_study(table, study, args.plot, args.z)
    summary = {"study": study.name, "cases": study.n_cases, "finished": table.num_rows,
               "ran_now": res.ran, "skipped_done": res.skipped, "failed_now": res.failed,
               "not_converged_total": int((~conv).sum()), "wall_s": res.wall_s,
               "where": res.where, "out": str(out), "written": written}
    if args.json:
        write_json(summary, None)
    else:
        rate = res.ran / res.wall_s if res.wall_s > 0 else float("nan")
        print(f"study {study.name}: {table.num_rows}/{study.n_cases} cases finished "
              f"({res.ran} now, {res.skipped} done before; {res.failed} failed now) "
              f"in {res.wall_s:.1f} s ({rate:.1f} cases/s, {res.where}); results in {out}")
        for f in written:
            print(f"wrote {f}")
    return 0
