"""Parameter studies: the study file, sampling, one case against a direct solve, the Parquet
store, serial against a 2-worker Dask cluster (identical tables), resume after a kill."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from rotor_twin.errors import UserError
from rotor_twin.io.rotor_file import load_model
from rotor_twin.paths import default_case
from rotor_twin.studies import StudyError, parse_study, read_table, run_study
from rotor_twin.studies.spec import set_value
from rotor_twin.studies.store import table_differences

HB_STUDY = {
    "name": "rub_small",
    "rotor": "two_span.yaml",
    "solver": "harmonic_balance",
    "faults": ["rub"],
    "harmonics": 3,
    "stability": False,
    "nodes": [24],
    "parameters": [
        {"path": "speed", "from": 380.0, "to": 520.0, "n": 4},
        {"path": "faults.rub.clearance_m", "from": 6.0e-5, "to": 1.2e-4, "n": 3},
    ],
}


def _study(**kw):
    return parse_study({**HB_STUDY, **kw}, "<test>")


def _rows(table, drop=("cost_s",)):
    """The table as comparable rows (the wall time per case differs from run to run)."""
    cols = [c for c in table.column_names if c not in drop]
    return table.select(cols).to_pylist()


def test_grid_and_random_sampling():
    s = _study()
    assert s.n_cases == 12
    assert sorted(set(s.cases[:, 0])) == pytest.approx(np.linspace(380, 520, 4))
    for method in ("lhs", "sobol"):
        a = _study(sampling={"method": method, "n": 16, "seed": 3},
                   parameters=[{"path": "speed", "from": 300, "to": 600},
                               {"path": "faults.rub.contact_stiffness_n_per_m",
                                "from": 1e8, "to": 1e10, "log": True}])
        b = _study(sampling={"method": method, "n": 16, "seed": 3},
                   parameters=a_params(a))
        assert a.cases.shape == (16, 2) and np.array_equal(a.cases, b.cases)
        assert a.cases[:, 0].min() >= 300 and a.cases[:, 0].max() <= 600
        assert a.cases[:, 1].min() >= 1e8 and a.cases[:, 1].max() <= 1e10
        # LHS: one sample in each of the 16 strata of every parameter
        if method == "lhs":
            strata = np.floor((a.cases[:, 0] - 300) / 300 * 16).astype(int)
            assert sorted(strata) == list(range(16))


def a_params(study):
    return [{"path": p.path, "from": p.low, "to": p.high, "log": p.log}
            for p in study.parameters]


def test_set_value_by_index_and_name():
    raw = {"bearings": [{"name": "a", "kxx": 1.0}, {"name": "b", "kxx": 2.0}],
           "faults": {"rub": {"clearance_m": 1.0}}}
    set_value(raw, "bearings.b.kxx", 5.0)
    set_value(raw, "bearings.0.kxx", 3.0)
    set_value(raw, "faults.rub.clearance_m", 7.0)
    assert raw["bearings"][1]["kxx"] == 5.0 and raw["bearings"][0]["kxx"] == 3.0
    assert raw["faults"]["rub"]["clearance_m"] == 7.0
    with pytest.raises(StudyError, match="no list item 'c'"):
        set_value(raw, "bearings.c.kxx", 1.0)
    with pytest.raises(StudyError, match="not in the rotor file"):
        set_value(raw, "shafts_x.kxx", 1.0)


@pytest.mark.parametrize(("change", "message"), [
    ({"faults": ["nope"]}, "'nope' is not a fault"),
    ({"solver": "magic"}, "solver: must be one of"),
    ({"parameters": [{"path": "speed", "from": 5, "to": 1, "n": 2}]}, "must be above"),
    ({"parameters": [{"path": "speed", "from": 1, "to": 5}]}, "a grid needs n"),
    ({"parameters": [{"path": "faults.rub.clearance_m", "from": -1, "to": 1, "n": 2}]},
     "clearance"),
    ({"rotor": "no_such_rotor.yaml"}, "neither a file"),
    ({"sampling": {"method": "lhs"}}, "needs n:"),
    ({"extra": 1}, "unknown keys"),
])
def test_bad_study_files_are_named(change, message):
    with pytest.raises(UserError, match=message):
        _study(**change)


def test_a_case_is_the_direct_solve(tmp_path):
    """A study row holds what steady_state gives for the same rotor file values."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    s = _study()
    out = tmp_path / "out"
    run_study(s, out, workers=0, progress=False, fresh=True, max_cases=12)
    row = _rows(read_table(out))[7]
    speed, clearance = s.cases[7]
    model = load_model(default_case("two_span.yaml"))
    from rotor_twin.faults.resolve import resolve_faults

    _, objs = resolve_faults(model, ["rub"], {"rub": {"clearance_m": clearance}})
    sol = steady_state(model, speed, objs, harmonics=3, stability=False, use_cache=False)
    i = model.node_index("24")
    assert row["max_radius_n24"] == pytest.approx(sol.max_radius(i), rel=1e-9)
    assert (row["contact_fraction"] > 0) == (sol.max_radius(i) > clearance)


def test_serial_and_dask_give_identical_tables(tmp_path):
    s = _study()
    serial = run_study(s, tmp_path / "serial", workers=0, progress=False)
    dask = run_study(s, tmp_path / "dask", workers=2, chunk=2, progress=False)
    assert serial.ran == dask.ran == 12 and dask.where.startswith("local dask")
    a, b = read_table(tmp_path / "serial"), read_table(tmp_path / "dask")
    assert a.num_rows == b.num_rows == 12
    assert table_differences(a, b) == []
    rows = _rows(a)
    # near the contact onset (grazing fold) a case may not converge: it is a row saying why
    assert sum(r["converged"] for r in rows) >= 9
    for r in rows:
        assert r["converged"] == (r["error"] == ""), r
        assert r["converged"] or "HarmonicBalanceConvergenceError" in r["error"], r
    # a second run finds everything done
    again = run_study(s, tmp_path / "dask", workers=0, progress=False)
    assert again.ran == 0 and again.skipped == 12


def test_another_study_in_the_same_folder_is_refused(tmp_path):
    run_study(_study(), tmp_path / "r", workers=0, progress=False, max_cases=1)
    other = _study(parameters=[{"path": "speed", "from": 380.0, "to": 520.0, "n": 5}])
    with pytest.raises(UserError, match="holds another study"):
        run_study(other, tmp_path / "r", workers=0, progress=False)


def test_resume_after_kill(tmp_path):
    """Kill a running study (SIGKILL, mid-run), run it again: every case once."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    import yaml

    study = {**HB_STUDY, "parameters": [
        {"path": "speed", "from": 380.0, "to": 520.0, "n": 30},
        {"path": "faults.rub.clearance_m", "from": 6.0e-5, "to": 1.2e-4, "n": 4}]}
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(study))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "rotor_twin.cli.main", "study", str(f), "--out", str(out),
           "--workers", "0", "--chunk", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 600
        while len(list(out.glob("part-*.parquet"))) < 3:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    parts = list(out.glob("part-*.parquet"))
    assert 3 <= len(parts) < 120, "killed mid-run"
    done_before = sum(pq.read_table(p).num_rows for p in parts)
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    assert f"{done_before} done before" in res.stdout
    raw = pa.concat_tables([pq.read_table(p) for p in out.glob("part-*.parquet")])
    cases = sorted(raw.column("case").to_pylist())
    assert cases == list(range(120)), "a case lost or run twice"
    assert not list(out.glob("*.tmp"))


def test_newmark_cases_match_the_unbalance_response(tmp_path):
    """Newmark per case: with a clearance the orbit never reaches, the 1x at node 24 is the
    linear unbalance response (an independent frequency-domain solve)."""
    from rotor_twin.analysis.unbalance import unbalance_response

    s = _study(solver="newmark", newmark={"duration_s": 0.6, "steps_per_rev": 64,
                                          "n_modes": 12, "revolutions": 10},
               parameters=[{"path": "speed", "values": [300.0, 450.0]},
                           {"path": "faults.rub.clearance_m", "values": [5e-4]}])
    run_study(s, tmp_path / "nm", workers=0, progress=False)
    rows = _rows(read_table(tmp_path / "nm"))
    lin = unbalance_response(load_model(default_case("two_span.yaml")), [300.0, 450.0])
    ref = lin.amplitude("24", "major")
    for r, a in zip(rows, ref, strict=True):
        assert r["converged"] and r["contact_fraction"] == 0.0
        assert r["amp_1x_n24"] == pytest.approx(a, rel=0.03)
        assert r["amp_2x_n24"] < 0.01 * a


def test_runs_on_a_scheduler_by_address(tmp_path):
    """--scheduler: the same study on an existing scheduler (here a loopback cluster started
    by the test) gives the serial table."""
    from rotor_twin.studies.runner import local_cluster

    s = _study(parameters=[{"path": "speed", "values": [400.0, 450.0, 500.0]}])
    run_study(s, tmp_path / "serial", workers=0, progress=False)
    with local_cluster(1) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        res = run_study(s, tmp_path / "remote", scheduler=cluster.scheduler_address,
                        progress=False)
    assert res.where == f"dask scheduler {cluster.scheduler_address}"
    assert table_differences(read_table(tmp_path / "serial"),
                             read_table(tmp_path / "remote")) == []


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path):
    with pytest.raises(UserError, match="cannot connect"):
        run_study(_study(), tmp_path / "x", scheduler="tcp://127.0.0.1:1", progress=False)
