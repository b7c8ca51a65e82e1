"""Running a study: serially in this process, on a local Dask cluster, or on any Dask scheduler.

Cases go out in chunks (a harmonic-balance case takes milliseconds: one task per case would
spend more on scheduling than on solving). Each finished chunk is written as a Parquet part
at once (:class:`~rotor_twin.studies.store.StudyStore`), so a killed study loses at most the
chunks in flight and resumes where it stopped. The local cluster listens on 127.0.0.1 only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rotor_twin.errors import UserError
from rotor_twin.studies.cases import output_columns, run_case, text_columns
from rotor_twin.studies.spec import Study, StudyError
from rotor_twin.studies.store import StudyStore


@dataclass
class StudyRun:
    """What a run did: cases run now, skipped (already done), failed, wall time (s)."""

    out: Path
    n_cases: int
    ran: int
    skipped: int
    failed: int
    wall_s: float
    where: str


def run_chunk(settings: dict[str, Any], ids: list[int], values: np.ndarray
              ) -> list[dict[str, Any]]:
    """The rows of a chunk of cases (the task a worker runs)."""
    return [run_case(settings, i, v) for i, v in zip(ids, values, strict=True)]


def columns(study: Study) -> list[str]:
    return ["case"] + [p.column for p in study.parameters] + output_columns(study.settings())


def _chunks(todo: list[int], size: int) -> list[list[int]]:
    return [todo[a:a + size] for a in range(0, len(todo), size)]


def _bar(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="case", desc="study", dynamic_ncols=True)


def local_cluster(workers: int):
    """A local cluster of worker processes (one thread each) on 127.0.0.1, no dashboard."""
    from distributed import LocalCluster

    # the scheduler's HTTP endpoint (health, metrics) on a free loopback port, not 8787
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                        host="127.0.0.1", dashboard_address=None, silence_logs=50,
                        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})


def run_study(study: Study, out: str | Path, *, scheduler: str | None = None,
              workers: int | None = 2, chunk: int | None = None, progress: bool = True,
              fresh: bool = False, max_cases: int | None = None) -> StudyRun:
    """Run the cases of ``study`` not yet in ``out``: ``workers`` 0 or None with no
    ``scheduler`` = serially in this process; else on a local cluster of ``workers``
    processes, or on the Dask scheduler at ``scheduler`` (``tcp://HOST:8786``).
    ``max_cases``: stop after that many new cases (a partial run; resume later)."""
    settings = study.settings()
    store = StudyStore(out, study.fingerprint(), study.n_cases, columns(study), fresh=fresh,
                       text_columns=text_columns(settings))
    done = store.done_cases()
    todo = [i for i in range(study.n_cases) if i not in done]
    if max_cases is not None:
        todo = todo[:max_cases]
    bar = _bar(study.n_cases, len(done), progress)
    failed = 0
    t0 = time.perf_counter()

    def finished(rows: list[dict[str, Any]]) -> None:
        nonlocal failed
        store.append(rows)
        nf = sum(1 for r in rows if not r["converged"])
        failed += nf
        if bar is not None:
            bar.update(len(rows))
            bar.set_postfix(failed=failed, refresh=False)

    if scheduler is None and not workers:
        where = "serial"
        size = chunk or 10
        for ids in _chunks(todo, size):
            finished(run_chunk(settings, ids, study.cases[ids]))
    else:
        where, size = _run_dask(study, settings, todo, scheduler, workers, chunk, finished)
    if bar is not None:
        bar.close()
    return StudyRun(out=Path(out), n_cases=study.n_cases, ran=len(todo), skipped=len(done),
                    failed=failed, wall_s=time.perf_counter() - t0, where=where)


def _run_dask(study: Study, settings: dict[str, Any], todo: list[int], scheduler: str | None,
              workers: int | None, chunk: int | None, finished) -> tuple[str, int]:
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - pinned in requirements.lock
        raise UserError(f"Dask is not installed ({exc}); run ./twin setup") from None
    cluster = None
    try:
        if scheduler is not None:
            try:
                client = Client(scheduler, timeout="20s")
            except OSError as exc:
                raise UserError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
            where = f"dask scheduler {scheduler}"
        else:
            cluster = local_cluster(int(workers))
            client = Client(cluster)
            where = f"local dask cluster ({workers} workers)"
        with client:
            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or 1)
            # chunks: about 8 per worker in flight over the study, 1..50 cases each
            size = chunk or int(np.clip(len(todo) // (8 * n_workers) or 1, 1, 50))
            ref = client.scatter(settings, broadcast=True)
            futures = [client.submit(run_chunk, ref, ids, study.cases[ids], pure=False)
                       for ids in _chunks(todo, size)]
            lost = 0
            for fut in as_completed(futures):
                try:
                    rows = fut.result()
                except Exception:  # noqa: BLE001 - a worker died: its cases stay to do
                    lost += 1
                else:
                    finished(rows)
                fut.release()
            if lost:
                raise StudyError(f"{lost} of {len(futures)} tasks were lost (a worker died); "
                                 f"the finished cases are saved: run the study again to "
                                 f"resume")
    finally:
        if cluster is not None:
            cluster.close()
    return where, size
