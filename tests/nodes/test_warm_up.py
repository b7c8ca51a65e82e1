"""The integrator's start-up compiles every kernel variant the rotor file's faults need:
after it, injecting any declared fault compiles nothing (no service call waits for numba),
and the warm-up leaves no trace in the simulation (it starts from rest, healthy)."""

from __future__ import annotations

import sys

import numpy as np
from rotor_twin.solvers.twin_simulation import CraigBamptonStepper, TwinSimulation


def _compiled_signatures() -> dict[str, int]:
    """Every numba dispatcher of the loaded rotor_twin modules: how many signatures it
    has compiled (or loaded from the cache)."""
    from numba.core.registry import CPUDispatcher

    out = {}
    for name, mod in list(sys.modules.items()):
        if not name.startswith("rotor_twin") or mod is None:
            continue
        for attr, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher):
                out[f"{name}.{attr}"] = len(obj.signatures)
    return out


def test_every_declared_fault_is_compiled_before_ready(two_span):
    phases: list[str] = []
    sim = TwinSimulation(two_span, n_modes=20, initial_speed_rad_s=450.0,
                         progress=phases.append)
    names = [f.name for f in two_span.fault_specs]
    assert names, "the default rotor has faults to compile"
    for spec in two_span.fault_specs:
        assert f"compiling kernels: time stepping with {spec.kind} ({spec.name})" in phases
    assert not [p for p in phases if p.startswith("warning")], phases
    before = _compiled_signatures()
    assert before
    for name in names:  # each declared fault, then all at once, then healthy again
        assert sim.command_fault(name, "", "inject", {}).accepted
        sim.step_blocks(100, 2)
        assert sim.command_fault(name, "", "clear", {}).accepted
        sim.step_blocks(100, 1)
    for name in names:
        assert sim.command_fault(name, "", "inject", {}).accepted
    sim.step_blocks(100, 2)
    grown = {k: (n, before.get(k, 0)) for k, n in _compiled_signatures().items()
             if n > before.get(k, 0)}
    assert not grown, f"compiled on demand after start-up: {grown}"


def test_warm_up_leaves_the_simulation_at_rest_and_healthy(two_span):
    sim = TwinSimulation(two_span, n_modes=20, initial_speed_rad_s=300.0)
    assert sim.stepper.faults == [] and sim.stepper.interface.size == 0
    assert sim.time_s == 0.0 and sim.active_faults == set()
    # the same blocks as a stepper that never saw a fault
    ref = TwinSimulation(two_span, n_modes=20, initial_speed_rad_s=300.0)
    ref.stepper = CraigBamptonStepper(two_span, 20, ref.dt, 300.0)
    a = sim.step_blocks(100, 5)
    b = ref.step_blocks(100, 5)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(x.probes, y.probes, rtol=1e-12, atol=1e-18)
        np.testing.assert_array_equal(x.keyphasor_times, y.keyphasor_times)
