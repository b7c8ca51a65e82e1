"""A detection case of a study: the twin's chain on one fault, scored against the truth.

``solver: diagnosis``: the integrator's Craig–Bampton stepper
(:class:`~rotor_twin.solvers.twin_simulation.TwinSimulation`) runs healthy at the case's speed for
``settle_s``, the study's fault (``faults: [name]``, with the case's values) is injected and
the machine runs ``fault_s`` more; probe noise (``noise_m`` rms per sample) goes on every
block, and the blocks go through the order tracker and the model-based comparator — the
same classes the comparator node runs. The row says whether the injected kind was flagged
after the injection (``detected``), how late (``delay_s``: injection to the end of the
window that raised it) and where (``location``, against ``true_location``), which other
kinds were flagged, any flag before the injection, and the severity measures of the case:
for a rub the healthy orbit radius at the rub node over the clearance (``interference``:
> 1 means the healthy orbit reaches the seal), for a crack its depth (a parameter of the
case). The comparator is built from the case's rotor file, so it knows the seal's clearance
(a design value) but not that the fault is there.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rotor_twin.model.assembly import RotorModel

DEFAULTS = {"settle_s": 1.5, "fault_s": 2.5, "noise_m": 0.5e-6, "sample_rate_hz": 10_000.0,
            "n_modes": 20, "n_revs": 32, "step_revs": 16, "block": 100, "seed": 0}

COLUMNS = ["converged", "error", "speed_rad_s", "fault_kind", "detected", "delay_s",
           "confidence_max", "location", "true_location", "kinds_flagged", "flags_before",
           "interference",
           "healthy_radius_m", "windows", "cost_s"]
TEXT_COLUMNS = ("fault_kind", "location", "true_location", "kinds_flagged")


def healthy_radius(model: RotorModel, node: int, speed: float) -> float:
    """Healthy 1× orbit semi-major axis (m) at model node index ``node`` (full linear
    model, the rotor file's unbalance)."""
    U = model.unbalance_vectors()[0]
    D = model.K - speed**2 * model.M + 1j * speed * model.damping_with_gyroscopic(speed)
    X = np.linalg.solve(D, speed**2 * U)
    x, y = X[4 * node], X[4 * node + 1]
    return float(0.5 * (abs(x + 1j * y) + abs(x - 1j * y)))


def _location(spec) -> str:
    """The fault's place as the comparator names it (``node 24``, ``element 21-22``)."""
    p = spec.params
    if "node" in p:
        return f"node {p['node']}"
    if "nodes" in p:
        a, b = p["nodes"]
        return f"element {a}-{b}"
    return ""


def run_detection(model: RotorModel, speed: float, settings: dict[str, Any], case_id: int
                  ) -> dict[str, Any]:
    """Simulate, track, compare and score one case (see the module docstring)."""
    from rotor_twin.diagnosis.candidates import measurement_planes
    from rotor_twin.diagnosis.comparator import Comparator
    from rotor_twin.diagnosis.tracker import OrderTracker
    from rotor_twin.solvers.twin_simulation import TwinSimulation

    cfg = {**DEFAULTS, **(settings.get("diagnosis") or {})}
    (name,) = settings["faults"]
    spec = next(s for s in model.fault_specs if s.name == name)
    kind = "rub" if spec.kind in ("rub", "partial_rub") else spec.kind
    out: dict[str, Any] = {"speed_rad_s": speed, "fault_kind": kind,
                           "true_location": _location(spec)}
    if kind == "rub":
        node = model.node_index(spec.params["node"])
        r = healthy_radius(model, node, speed)
        out.update(healthy_radius_m=r, interference=r / float(spec.params["clearance_m"]))
    sim = TwinSimulation(model, n_modes=int(cfg["n_modes"]),
                         sample_rate_hz=float(cfg["sample_rate_hz"]), initial_speed_rad_s=speed)
    planes = measurement_planes(model)
    tracker = OrderTracker(planes, n_revs=int(cfg["n_revs"]), step_revs=int(cfg["step_revs"]))
    comp = Comparator(model, planes)
    rng = np.random.default_rng([int(cfg["seed"]), int(case_id)])
    block = int(cfg["block"])
    t_inject = float(cfg["settle_s"])
    n_blocks = int(round((t_inject + float(cfg["fault_s"])) * sim.sample_rate_hz / block))
    injected = False
    first: float | None = None
    where = ""
    before = 0
    kinds: set[str] = set()
    conf = 0.0
    windows = 0
    active: set[str] = set()
    for _ in range(n_blocks):
        if not injected and sim.time_s >= t_inject - 1e-9:
            res = sim.command_fault(name, "", "inject", {})
            if not res.accepted:
                raise ValueError(f"fault {name}: {res.reason}")
            injected = True
        b = sim.step_block(block)
        if b is None:
            raise ValueError(f"the twin's solver failed: {sim.last_failure}")
        noisy = b.probes + rng.normal(0.0, float(cfg["noise_m"]), b.probes.shape)
        t = b.t0_s + np.arange(noisy.shape[1]) / b.sample_rate_hz
        for f in tracker.push(t, noisy, shaft_angle_rad=b.shaft_angle_rad):
            comp.update(f)
            if f.plane != planes[-1].name:  # the window is complete with its last plane
                continue
            windows += 1
            if comp.last is not None and f.t_start_s >= t_inject:
                conf = max(conf, float(comp.last.scores.get(kind, 0.0)))
            now = {fl.kind for fl in comp.flags}
            for k in sorted(now - active):  # raised by this window
                if f.t_end_s <= t_inject:
                    before += 1
                    continue
                kinds.add(k)
                if k == kind and first is None:
                    first = f.t_end_s
                    where = next(fl.plane for fl in comp.flags if fl.kind == k)
            active = now
    out.update(converged=True, detected=first is not None,
               delay_s=(first - t_inject) if first is not None else math.nan,
               confidence_max=conf, location=where, kinds_flagged=",".join(sorted(kinds)),
               flags_before=before, windows=windows)
    return out
