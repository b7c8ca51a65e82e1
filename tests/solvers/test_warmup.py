"""Kernel warm-up of one model: every fault kind a rotor file names is compiled and run
before a node reports ready."""

from rotor_twin.solvers.warmup import warm_up_model


def test_warm_up_model_runs_the_healthy_model_and_every_named_fault(two_span):
    said = []
    steps = warm_up_model(two_span, 5, progress=said.append)
    names = ["healthy"] + [f.name for f in two_span.fault_specs]
    assert [s.label for s in steps] == names
    assert said == [f"compiling kernels: {n}" for n in names]
    assert all(s.seconds >= 0 and s.note == "" for s in steps), steps
