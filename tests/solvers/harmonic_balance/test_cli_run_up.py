"""``rotor-twin sweep`` on the dual rotor (Fig. 4(b)/(c) in kind): the CLI
chooses the fixed-speed run-up for two rotor speeds, reports unconverged
speeds apart from the curve, and its points are the steady states that
``steady_state`` finds on its own at the same speed."""

import json
from pathlib import Path

import numpy as np
import pytest
from rotor_twin.cli.main import main
from rotor_twin.solvers.harmonic_balance.api import resolve_faults, stability_steps, steady_state
from rotor_twin.solvers.harmonic_balance.harmonics import for_model

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("fig4")
    out, png, wf = d / "out.json", d / "fig4b.png", d / "fig4c.png"
    rc = main(["sweep", str(ROOT / "config" / "dual_rotor.yaml"), "--from", "100", "--to",
               "130", "--points", "13", "--fault", "partial_rub", "--nodes", "4",
               "--plot", str(png), "--waterfall", str(wf), "--json", str(out),
               "--no-progress"])
    return rc, json.loads(out.read_text()), png, wf


def test_cli_run_up_json_and_figures(run, capsys):
    rc, d, png, wf = run
    assert rc == 0
    assert d["method"] == "run-up" and d["stability_computed"] is True
    assert png.stat().st_size > 10_000 and wf.stat().st_size > 10_000
    br = d["branches"][0]
    pts, fails = br["points"], br["failures"]
    grid = np.linspace(100.0, 130.0, 13)
    got = sorted([p["speed"] for p in pts] + [f["speed"] for f in fails])
    assert np.allclose(got, grid)  # every grid speed is either a point or a failure
    w = np.array([p["speed"] for p in pts])
    assert np.all(np.diff(w) > 0)
    assert all(p["converged"] and p["residual"] < 1e-7 for p in pts)
    assert not {p["speed"] for p in pts} & {f["speed"] for f in fails}
    assert all(f["residual"] > 1e-7 for f in fails)
    # a band of failures is counted once, and the point after it starts a new piece
    assert sum(b["count"] for b in br["failure_bands"]) == len(fails)
    for b in br["failure_bands"]:
        after = [p for p in pts if p["speed"] > b["to"]]
        assert not after or after[0]["gap_before"]
    assert all(p["stable"] in (True, False) for p in pts)  # 7/5: periodic, Floquet known
    assert len(pts[0]["x"]) == len(d["harmonics"]) == 25


def test_cli_run_up_point_equals_steady_state(run, dual_rotor):
    _, d, _, _ = run
    pts = d["branches"][0]["points"]
    p = next(q for q in pts if q["speed"] == pytest.approx(110.0))  # reached warm-started
    sol = steady_state(dual_rotor, 110.0, ["partial_rub"], harmonics=3, stability=False,
                       use_cache=False)  # cold start from the linear response
    m2, _ = resolve_faults(dual_rotor, ["partial_rub"])
    i4 = m2.node_index(4)
    X, Y = sol.node_harmonics(i4)
    Xj = np.array([complex(*v) for v in p["x"]])
    Yj = np.array([complex(*v) for v in p["y"]])
    scale = np.abs(np.r_[X, Y]).max()
    assert np.abs(Xj - X).max() < 1e-6 * scale and np.abs(Yj - Y).max() < 1e-6 * scale
    assert p["amplitude_m"] == pytest.approx(sol.max_radius(i4), rel=1e-6)
    assert np.abs(sol.F_nl).max() > 1.0  # a rubbing (nonlinear) state, not the linear one


def test_run_up_floquet_steps_converged(dual_rotor):
    """The run-up's Floquet step count gives the multipliers of a 4x finer one
    (the monodromy default, 128 steps over 5 revolutions, reads 0.965 here
    against 0.953, and 6.4 against 0.949 at 230 rad/s on the run-up branch)."""
    from rotor_twin.solvers.harmonic_balance.api import problem_for
    from rotor_twin.solvers.harmonic_balance.stability import floquet_stability

    m2, objs = resolve_faults(dual_rotor, ["partial_rub"])
    hs = for_model(m2.speed_ratios, 3)
    n = stability_steps(hs)
    # 4 samples per AFT point over the 7 outer revolutions (4·7·64); the default 1-D set
    # takes the count of the torus it was collapsed from
    assert n == 2048
    prob = problem_for(m2, objs, hs)
    sol = prob.solve(250.0, stability=False)
    fine = floquet_stability(prob, sol, 4 * n).max_modulus
    assert floquet_stability(prob, sol, n).max_modulus == pytest.approx(fine, abs=2e-3)
