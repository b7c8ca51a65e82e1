"""Recordings of the time-domain twin for estimation studies: the integrator's own stepper
(:class:`~rotor_twin.solvers.twin_simulation.TwinSimulation`, Craig–Bampton + Newmark with the
fault forces) held at a few steady speeds, with white probe noise added.

The fault is injected with the *machine's* parameters through the twin's fault command, so a
model built from the rotor file (the estimator's) never sees them. The record starts after
``settle_s`` at the first speed (the stepper starts from rest), then holds each speed
``hold_s`` and ramps to the next at ``ramp_rad_s2``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from rotor_twin.model.assembly import RotorModel


@dataclass
class TwinRecording:
    """Probe series of a twin run (SI units): ``data[p, n]`` of probe ``probes[p]``."""

    t: np.ndarray
    shaft_angle_rad: np.ndarray
    speed_rad_s: np.ndarray
    data: np.ndarray
    probes: list[str]


def twin_recording(model: RotorModel, speeds_rad_s: Sequence[float], *,
                   fault: str | None = None, values: Mapping[str, float] | None = None,
                   hold_s: float = 2.0, settle_s: float = 2.0, ramp_rad_s2: float = 100.0,
                   noise_m: float = 0.5e-6, seed: int = 0, n_modes: int = 20,
                   sample_rate_hz: float = 10_000.0, block: int = 1000) -> TwinRecording:
    """Run the twin on ``model`` with the rotor file's fault ``fault`` injected with
    ``values`` (the rest of its parameters from the file), hold ``speeds_rad_s`` in turn and
    return the probe series with ``noise_m`` rms noise per sample."""
    from rotor_twin.solvers.twin_simulation import TwinSimulation

    speeds = [float(w) for w in speeds_rad_s]
    sim = TwinSimulation(model, n_modes=n_modes, sample_rate_hz=sample_rate_hz,
                         initial_speed_rad_s=speeds[0])
    if fault is not None:
        res = sim.command_fault(fault, "", "inject",
                                {k: repr(float(v)) for k, v in (values or {}).items()})
        if not res.accepted:
            raise ValueError(f"fault {fault}: {res.reason}")
    rng = np.random.default_rng(seed)
    T, TH, W, D = [], [], [], []

    def run(seconds: float, keep: bool) -> None:
        n = int(round(seconds * sample_rate_hz))
        while n > 0:
            m = min(block, n)
            b = sim.step_block(m)
            if b is None:
                raise RuntimeError(f"the twin's solver failed: {sim.last_failure}")
            if keep:
                T.append(b.t0_s + np.arange(m) / b.sample_rate_hz)
                TH.append(b.shaft_angle_rad)
                W.append(b.speed_rad_s)
                D.append(b.probes + rng.normal(0.0, noise_m, b.probes.shape))
            n -= m

    run(settle_s, keep=False)
    for k, w in enumerate(speeds):
        if k:
            res = sim.command_speed(w, ramp_rad_s2)
            if not res.accepted:
                raise ValueError(f"speed {w:g} rad/s: {res.reason}")
            run(abs(w - speeds[k - 1]) / ramp_rad_s2, keep=True)
        run(hold_s, keep=True)
    return TwinRecording(np.concatenate(T), np.concatenate(TH), np.concatenate(W),
                         np.hstack(D), list(sim.probe_names))
