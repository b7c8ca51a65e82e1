"""``python -m rotor_twin.cli.warmup`` (run by ``./twin setup``): after it, the nodes' and
the CLI's calls compile nothing (they load every kernel from the cache, one signature
each)."""

import json
import os
import subprocess
import sys

import pytest
from rotor_twin.cli.warmup import GROUPS, main


def test_warm_up_cli_lists_groups_and_refuses_unknown_ones(capsys):
    assert main(["--list"]) == 0
    listed = capsys.readouterr().out
    assert all(f"{g}: " in listed for g in GROUPS), listed
    with pytest.raises(SystemExit):
        main(["--groups", "no such group"])


# What the integrator node (TwinSimulation), the steady-state node (SteadyStatePredictor
# with a model fault: harmonic balance + Floquet) and the CLI (simulate, steady --torus,
# sweep) run; prints the kernels compiled (cache misses) and the signatures per kernel.
_WORKLOAD = r"""
import json, sys, warnings
warnings.simplefilter("ignore")
from numba.core.registry import CPUDispatcher
from rotor_twin.io.rotor_file import load_model
from rotor_twin.paths import default_case
from rotor_twin.solvers.twin_simulation import TwinSimulation
from rotor_twin.nodes.prediction import SteadyStatePredictor
from rotor_twin.solvers.time_response import simulate
from rotor_twin.solvers.harmonic_balance.api import steady_state, sweep
from rotor_twin.solvers.harmonic_balance.continuation import ContinuationOptions
two, dual = load_model(default_case("two_span")), load_model(default_case("dual_rotor"))
for m in (two, dual):
    sim = TwinSimulation(m, n_modes=20)
    for spec in m.fault_specs:
        assert sim.command_fault(spec.name, "", "inject", {}).accepted
        sim.step_blocks(50, 2)
        sim.command_fault(spec.name, "", "clear", {})
simulate(two, 450.0, 0.01, faults=["rub"], n_modes=10, nodes=[24])
SteadyStatePredictor(two, faults=["rub"]).predict(450.0)
steady_state(dual, 100.0, faults=["partial_rub"], torus=True, n_modes=10, stability=False)
sweep(two, 445.0, 450.0, faults=["rub"], options=ContinuationOptions(max_points=3))
misses, sigs = {}, {}
for name, mod in list(sys.modules.items()):
    if not name.startswith("rotor_twin"):
        continue
    for attr, d in vars(mod).items():
        if isinstance(d, CPUDispatcher) and d.__module__ == name:
            key = name + "." + attr
            sigs[key] = len(d.signatures)
            if sum(d.stats.cache_misses.values()):
                misses[key] = sum(d.stats.cache_misses.values())
print("RESULT " + json.dumps({"misses": misses, "sigs": sigs}))
"""


@pytest.mark.slow
def test_after_the_warm_up_the_nodes_and_the_cli_compile_nothing():
    """Fast when the cache is warm (``./twin setup`` ran the warm-up); compiles once
    otherwise. Runs in the cache every process of this venv uses."""
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    subprocess.run([sys.executable, "-m", "rotor_twin.cli.warmup"], env=env, check=True,
                   capture_output=True, timeout=3000)
    p = subprocess.run([sys.executable, "-c", _WORKLOAD], env=env, capture_output=True,
                       text=True, timeout=3000)
    assert p.returncode == 0, p.stderr[-3000:]
    res = json.loads(p.stdout.split("RESULT ")[-1])
    assert res["misses"] == {}, f"compiled on demand after the warm-up: {res['misses']}"
    assert res["sigs"] and max(res["sigs"].values()) == 1, {
        k: v for k, v in res["sigs"].items() if v > 1}
