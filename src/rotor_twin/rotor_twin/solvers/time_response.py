"""High-level time response: model + faults + speed → :class:`TimeResponse`.

``simulate`` is what the CLI and the ROS integrator node call. Time step:
``dt = 2π / (steps_per_rev · Ω_max)`` with Ω_max the largest *reference*
speed of the run (the setpoint or the ramp target), i.e. ``steps_per_rev``
steps per revolution of the reference rotor (the inner rotor of a dual
rotor; with ω2 = 1.4 ω1 the base period of 5 reference revolutions then
holds 5·steps_per_rev steps).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Sequence

import numpy as np

from rotor_twin.errors import UserError
from rotor_twin.faults.resolve import resolve_faults
from rotor_twin.model.assembly import RotorModel
from rotor_twin.model.bearings import SpeedFollower
from rotor_twin.reduction.craig_bampton import reduce_model
from rotor_twin.solvers import speed_profile
from rotor_twin.solvers.newmark import newmark_full
from rotor_twin.solvers.results import TimeResponse
from rotor_twin.solvers.stepper import NewmarkIntegrator, check_time_step


def output_rows(model: RotorModel, nodes: Sequence[str | int],
                include_probes: bool = True) -> tuple[np.ndarray, list[str]]:
    """Rows mapping q to ``<node>:x``, ``<node>:y`` and the probe readings."""
    rows, names = [], []
    for nd in nodes:
        for d in ("x", "y"):
            r = np.zeros(model.n_dof)
            r[model.dof_index(nd, d)] = 1.0
            rows.append(r)
            names.append(f"{nd}:{d}")
    if include_probes and model.probes:
        P = model.probe_matrix()
        rows += list(P)
        names += [p.name for p in model.probes]
    return np.array(rows).reshape(-1, model.n_dof), names


def interface_deflection(model: RotorModel, dofs: Sequence[int],
                         values: Sequence[float]) -> np.ndarray:
    """Static deflection (m, all DOFs) with ``q[dofs] = values`` and no force on the
    other DOFs: ``q_i = −K_ii⁻¹ K_ib q_b`` (a Craig–Bampton constraint-mode shape,
    so it lies exactly in the reduced basis when ``dofs`` are interface DOFs). A
    start near a fault's equilibrium, e.g. a journal at its static position."""
    b = np.asarray(dofs, dtype=int)
    i = np.setdiff1d(np.arange(model.n_dof), b)
    q = np.zeros(model.n_dof)
    q[b] = values
    q[i] = -np.linalg.solve(model.K[np.ix_(i, i)], model.K[np.ix_(i, b)] @ q[b])
    return q


def time_step(speed: float, steps_per_rev: float, ramp_to: float | None = None) -> float:
    w = max(abs(speed), abs(ramp_to or 0.0))
    if w <= 0:
        raise ValueError("speed and ramp target are both zero: give a speed to set the "
                         "time step (steps per revolution)")
    if steps_per_rev <= 0:
        raise ValueError(f"steps per revolution must be positive, got {steps_per_rev}")
    return 2 * np.pi / (steps_per_rev * w)


def simulate(model: RotorModel, speed: float, duration: float, *,
             faults: Sequence | None = None, n_modes: int | None = None,
             steps_per_rev: float = 100, ramp_to: float | None = None,
             ramp_rate: float | None = None, nodes: Sequence[str | int] | None = None,
             method: str = "kernel", record_every: int = 1, progress: bool = False,
             block_steps: int = 20000, beta: float = 0.25, gamma: float = 0.5,
             initial_displacement: np.ndarray | None = None,
             initial_velocity: np.ndarray | None = None) -> TimeResponse:
    """Newmark time response from rest (or from ``initial_displacement`` (m) and
    ``initial_velocity`` (m/s) on all DOFs of the model the faults leave,
    projected on the reduced basis by least squares — see
    :func:`interface_deflection`).

    ``speed``: reference speed (rad/s) at t = 0; with ``ramp_to`` and
    ``ramp_rate`` (rad/s²) it then moves linearly to ``ramp_to`` and holds.
    ``faults``: rotor-file names (switched on) or fault objects, None for none (see
    :func:`rotor_twin.faults.resolve.resolve_faults`). ``n_modes``: Craig–Bampton with
    that many fixed-interface modes (fault DOFs as interface), None for the full model.
    ``method``: ``"kernel"`` (compiled, blocks) or ``"reference"`` (full-order NumPy
    Newton, ignores ``n_modes``). Warns (:class:`TimeStepWarning`) when dt is too coarse;
    raises :class:`~rotor_twin.errors.TimeStepConvergenceError` when a step fails even with
    substeps.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be positive, got {duration}")
    model.require_held("a time response")
    follow_tables = False
    if model.speed_dependent:
        # constant speed: the bearings at that speed, exact. A ramp: the compiled
        # integrator takes them anew whenever the speed leaves a 0.5 % band
        # (model.bearings.SpeedFollower); the reference method runs constant speeds only.
        if ramp_to is not None and ramp_to != speed:
            if method == "reference":
                raise UserError("the reference method runs speed-dependent bearings at "
                                "constant speed only; use the kernel method for a ramp")
            model.supports.check([speed, ramp_to])
            follow_tables = True
        else:
            model = model.at_speed(speed)
    if ramp_to is not None and not ramp_rate:
        raise ValueError("a ramp needs a ramp rate (rad/s^2) > 0")
    model, fobjs = resolve_faults(model, faults or [])
    nodes = [str(n) for n in (nodes or [])]
    dt = time_step(speed, steps_per_rev, ramp_to)
    n_steps = int(np.ceil(duration / dt - 1e-9))
    w_max = max(abs(speed), abs(ramp_to or 0.0))
    R, names = output_rows(model, nodes)

    t0 = time.perf_counter()
    start = {}
    for key, v in (("displacement", initial_displacement), ("velocity", initial_velocity)):
        if v is None:
            continue
        v = np.asarray(v, dtype=float)
        if v.shape != (model.n_dof,):
            raise ValueError(f"initial {key} must have {model.n_dof} entries (the "
                             f"model's DOFs), got shape {v.shape}")
        if method == "reference":
            raise ValueError("the reference method starts from rest only")
        start[key] = v
    if method == "reference":
        w, th, al = speed_profile.ramp(speed, 0.0, speed if ramp_to is None else ramp_to,
                                       ramp_rate or 0.0, dt, n_steps)
        check_time_step(dt, w_max * float(np.max(model.speed_ratios)))
        t_step = time.perf_counter()
        h = newmark_full(model, dt, w, th, al, faults=fobjs, omega0=speed, beta=beta,
                         gamma=gamma)
        sel = slice(record_every, None, record_every)
        out = h.q[sel] @ R.T
        t, spd, theta, contact = h.t[sel], h.speed[sel], h.theta[sel], h.contact[sel]
        theta = theta[:, None] * model.speed_ratios[None, :]
        stepping = time.perf_counter() - t_step
        n_modes_used = None
        info = {"newton_iterations": int(h.iterations.sum())}
    elif method == "kernel":
        rm = reduce_model(model, fobjs, n_modes)
        follow = None
        if follow_tables and model.supports is not None:
            follow = SpeedFollower(model.supports, rm.Psi, rm.Kr, rm.Cr)
            Kr, Cr = follow.matrices(speed)
            rm = dataclasses.replace(rm, Kr=Kr, Cr=Cr)
        check_time_step(dt, w_max * float(np.max(model.speed_ratios)),
                        rm.max_frequency() if rm.method != "full" else None)
        u0, ud0 = (None if key not in start else np.linalg.lstsq(rm.Psi, start[key],
                                                                rcond=None)[0]
                   for key in ("displacement", "velocity"))
        ig = NewmarkIntegrator(rm, dt, speed=speed, faults=fobjs, output_matrix=R,
                               output_names=names, record_every=record_every, beta=beta,
                               gamma=gamma, u0=u0, ud0=ud0)
        if ramp_to is not None:
            ig.set_speed(ramp_to, ramp_rate)
        ig.step_block(0)  # loads the compiled kernel before timing
        blocks = []
        t_step = time.perf_counter()
        bar = _progress(n_steps, progress)
        done = 0
        block_steps = max(record_every, block_steps // record_every * record_every)
        if follow is not None:
            sched = speed_profile.ramp(speed, 0.0, ramp_to, ramp_rate, dt, n_steps)[0]
            held = float(speed)
        while done < n_steps:
            k = min(block_steps, n_steps - done)
            if follow is None:
                blocks.append(ig.step_block(k))
            else:  # split where the speed leaves the band; the tables taken anew there
                w = sched[done:done + k]
                prev = float(speed) if done == 0 else float(sched[done - 1])
                j = follow.outside_band(w, held, prev)
                if j == 0:
                    held = float(w[0])
                    ig.set_matrices(*follow.matrices(held))
                    j = follow.outside_band(w, held, prev)
                k = max(record_every, j // record_every * record_every) if j < k else k
                blocks.append(ig.step_block(k, speed=w[:k]))
            done += k
            if bar is not None:
                bar.update(k)
        stepping = time.perf_counter() - t_step
        if bar is not None:
            bar.close()
        t = np.concatenate([b.t for b in blocks])
        spd = np.concatenate([b.speed for b in blocks])
        theta = np.concatenate([b.theta for b in blocks])
        out = np.concatenate([b.outputs for b in blocks])
        contact = np.concatenate([b.contact for b in blocks])
        n_modes_used = n_modes
        info = {"newton_iterations": int(ig.stats[0]),
                "substep_retries": int(ig.stats[2]), "refactorisations": int(ig.stats[3])}
    else:
        raise ValueError(f"unknown method {method!r} (kernel or reference)")
    wall = time.perf_counter() - t0
    return TimeResponse(
        t=t, speed=spd, theta=theta, outputs=out, output_names=names,
        contact=np.asarray(contact, dtype=bool),
        fault_names=[str(getattr(f, "name", f"fault{i}")) for i, f in enumerate(fobjs)],
        nodes=nodes, speed_ratios=np.asarray(model.speed_ratios, dtype=float),
        model_name=model.name,
        method=("newmark_reference" if method == "reference" else
                "newmark_full" if n_modes is None else f"newmark_cms{n_modes}"),
        n_modes=n_modes_used, dt=dt, steps_per_rev=steps_per_rev, n_steps=n_steps,
        wall_time_s=wall, stepping_time_s=stepping, info=info)


def _progress(total: int, enabled: bool):
    if not enabled or total < 50000:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", unit_scale=True, file=sys.stderr, desc="newmark")
