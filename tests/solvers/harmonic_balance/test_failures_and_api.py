"""Failure reporting, sub-harmonic sets, the high-level API and the CLI."""

import json
from pathlib import Path

import numpy as np
import pytest
from nonlinearities import BreakingCubicSpring
from rotor_twin.errors import HarmonicBalanceConvergenceError
from rotor_twin.solvers.harmonic_balance.api import resolve_faults, steady_state
from rotor_twin.solvers.harmonic_balance.condensation import Excitation, LinearStructure
from rotor_twin.solvers.harmonic_balance.continuation import ContinuationOptions, continue_branch
from rotor_twin.solvers.harmonic_balance.harmonics import single_frequency
from rotor_twin.solvers.harmonic_balance.solve import (
    HarmonicBalanceProblem,
    NewtonOptions,
)

ROOT = Path(__file__).resolve().parents[3]


def test_convergence_error_carries_speed_and_residual(two_span):
    from rotor_twin.solvers.harmonic_balance.api import problem_for

    _, objs = resolve_faults(two_span, ["rub"])
    p = problem_for(two_span, objs, single_frequency(3))
    with pytest.raises(HarmonicBalanceConvergenceError) as e:
        p.solve(450.0, z0=p.pack(p.cache.get(450.0).Q_lin_nl),
                options=NewtonOptions(max_iter=1))
    assert e.value.speed == 450.0 and e.value.residual > 1e-6
    assert "450" in str(e.value)


@pytest.mark.parametrize("compiled", [True, False])
def test_non_finite_start_is_an_error_not_a_solution(dual_rotor, compiled):
    """A NaN start must not pass the convergence test (both Newton loops)."""
    from rotor_twin.solvers.harmonic_balance.api import problem_for

    _, objs = resolve_faults(dual_rotor, ["partial_rub"],
                             {"partial_rub": {"contact_stiffness_n_per_m": 1e6}})
    p = problem_for(dual_rotor, objs, __import__(
        "rotor_twin.solvers.harmonic_balance.harmonics", fromlist=["for_model"]
    ).for_model(dual_rotor.speed_ratios, 3), 10)
    p.compiled_newton = compiled
    z = np.full(p.n_unknowns, np.nan)
    with pytest.raises(HarmonicBalanceConvergenceError, match="not finite|non-finite"):
        p.solve(100.0, z0=z, stability=False)


def test_continuation_reduces_step_then_reports_failure():
    st = LinearStructure(np.eye(1), np.eye(1), 0.05 * np.eye(1), np.zeros((1, 1, 1)),
                         np.array([1.0]), [Excitation(0, np.array([0.18 + 0j]), 0.0)])
    p = HarmonicBalanceProblem(st, [BreakingCubicSpring(0, 0.1, limit=2.0)],
                               single_frequency(3))
    br = continue_branch(p, 0.5, 1.6, lambda s: abs(s.Q_nl[1, 0]),
                         options=ContinuationOptions(ds=0.05, amplitude_scale=1.0,
                                                     stability=False))
    assert len(br.failures) == 1
    f = br.failures[0]
    assert 0.5 < f["speed"] < 1.6 and "not finite" in f["message"]
    assert isinstance(f["residual"], float)
    assert all(pt.converged and pt.residual < 1e-7 for pt in br.points)
    # steps shrank toward the failure: the last point is close to the limit
    peak_q = max(np.abs(pt.solution.time_response(pt.solution.sample_times(), [0])[0]).max()
                 for pt in br.points)
    assert 1.9 < peak_q < 2.05  # (the limit applies at the AFT samples)
    assert br.to_dict()["unconverged"][0]["speed"] == f["speed"]


def test_subharmonic_base_reproduces_synchronous_solution(two_span):
    s1 = steady_state(two_span, 450.0, ["rub"], harmonics=3)
    s2 = steady_state(two_span, 450.0, ["rub"], harmonics=6, subharmonic=2)
    i24 = two_span.node_index(24)
    X1, _ = s1.node_harmonics(i24)
    X2, _ = s2.node_harmonics(i24)
    assert abs(X2[2] - X1[1]) < 1e-9 * abs(X1[1])  # index 2 of Ω/2 is 1×
    assert np.abs(X2[1::2]).max() < 1e-12  # no Ω/2 content on this branch
    assert s2.period() == pytest.approx(2 * s1.period())
    assert s2.stable  # a period-2 monodromy of a stable solution is stable


def test_steady_state_cache(two_span):
    a = steady_state(two_span, 470.0, ["rub"], harmonics=3)
    b = steady_state(two_span, 470.0, ["rub"], harmonics=3)
    assert a is b


def _cli(argv):
    from rotor_twin.cli.main import main

    return main(argv)


def test_cli_steady_json(tmp_path, capsys):

    out = tmp_path / "s.json"
    rc = _cli(["steady", str(ROOT / "config" / "two_span.yaml"), "--speed", "450",
               "--nodes", "24", "--fault", "rub", "--json", str(out)])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["speed"] == 450.0 and d["stable"] is True and d["iterations"] >= 1
    assert [h["index"] for h in d["harmonics"]][:2] == [[0], [1]]
    n = d["nodes"]["24"]
    assert len(n["x"]) == len(d["harmonics"]) and n["max_radius"] > 8e-5
    assert d["solve_time_s"] > 0


def test_cli_user_errors(capsys):

    case = str(ROOT / "config" / "two_span.yaml")
    assert _cli(["steady", case, "--speed", "450", "--fault", "nope"]) == 2
    assert "no fault named 'nope'" in capsys.readouterr().err
    assert _cli(["sweep", case, "--from", "400", "--to", "500",
                 "--contact-stiffness", "abc"]) == 2
    assert "not a number" in capsys.readouterr().err


def test_cli_sweep_json_and_plots(tmp_path):

    out, png, wf = tmp_path / "b.json", tmp_path / "b.png", tmp_path / "w.png"
    rc = _cli(["sweep", str(ROOT / "config" / "two_span.yaml"), "--from", "520", "--to",
               "680", "--nodes", "24", "--json", str(out), "--plot", str(png),
               "--waterfall", str(wf), "--no-progress"])
    assert rc == 0 and png.stat().st_size > 1000 and wf.stat().st_size > 1000
    d = json.loads(out.read_text())
    br = d["branches"][0]
    assert {f["kind"] for f in br["folds"]} == {"jump_down", "jump_up"}
    assert all(p["converged"] for p in br["points"])
    assert any(p["stable"] is False for p in br["points"])
    assert br["points"][-1]["speed"] == pytest.approx(680.0)
