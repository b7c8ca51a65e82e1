"""High-level harmonic-balance entry points for the CLI and the ROS nodes."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence

import numpy as np

from rotor_twin.errors import HarmonicBalanceConvergenceError
from rotor_twin.faults.resolve import file_faults, resolve_faults
from rotor_twin.reduction.craig_bampton import reduce_model
from rotor_twin.solvers.harmonic_balance.condensation import LinearStructure, ReducedStructure
from rotor_twin.solvers.harmonic_balance.continuation import (
    ContinuationOptions,
    continue_branch,
    fixed_speed_sweep,
)
from rotor_twin.solvers.harmonic_balance.harmonics import HarmonicSet, for_model
from rotor_twin.solvers.harmonic_balance.results import Branch, PeriodicSolution
from rotor_twin.solvers.harmonic_balance.solve import HarmonicBalanceProblem

_PROBLEMS: OrderedDict[tuple, HarmonicBalanceProblem] = OrderedDict()
_SOLUTIONS: OrderedDict[tuple, PeriodicSolution] = OrderedDict()


def _resolve(model, faults: Sequence | None, overrides: dict | None = None):
    """The faults of the HB entry points: as given, or (None) the file's active ones.
    Refuses a free-free rotor (no supports)."""
    model.require_held("a harmonic-balance steady state")
    return resolve_faults(model, file_faults(model) if faults is None else faults, overrides)


def _branch_problem(what: str, model, faults, overrides, hset, harmonics: int, torus: bool,
                    n_modes: int | None, node):
    """(model the faults leave, a fresh problem, output node index) of a speed sweep;
    the output node defaults to the first fault's."""
    model2, objs = _resolve(model, faults, overrides)
    if not objs:
        raise ValueError(f"{what} needs at least one active fault")
    hs = hset or for_model(model2.speed_ratios, harmonics, torus=torus)
    prob = HarmonicBalanceProblem(linear_structure(model2, objs, n_modes), objs, hs)
    node_i = int(objs[0].dofs[0]) // 4 if node is None else model2.node_index(node)
    return model2, prob, node_i


def linear_structure(model, faults: list, n_modes: int | None = None) -> LinearStructure:
    """The linear part HB condenses: the full FE model (``n_modes`` None, exact
    condensation) or its Craig–Bampton model with ``n_modes`` fixed-interface
    modes and the faults' DOFs as interface — built by the same
    :func:`rotor_twin.reduction.craig_bampton.reduce_model` as Newmark CMS-k, so
    both solve the same reduced model. Raises ValueError for a bad ``n_modes``."""
    if n_modes is None:
        return LinearStructure.from_rotor_model(model)
    if isinstance(n_modes, bool) or int(n_modes) != n_modes:
        raise ValueError(f"n_modes must be an integer or None, got {n_modes!r}")
    if not faults:
        raise ValueError("a Craig–Bampton model for harmonic balance needs the faults "
                         "(their DOFs are the interface)")
    return ReducedStructure.from_reduced_model(reduce_model(model, list(faults),
                                                            int(n_modes)),
                                               list(model.dof_names), model.supports)


def problem_for(model, faults: list, hset: HarmonicSet, n_modes: int | None = None
                ) -> HarmonicBalanceProblem:
    """A (cached) harmonic-balance problem for a model, fault objects and set;
    ``n_modes``: None = exact condensation of the full model, an int = HB on the
    Craig–Bampton model with that many fixed-interface modes (see
    :func:`linear_structure`)."""
    key = (id(model), tuple((f.kind_code, f.params.tobytes(), tuple(f.dofs), f.rotor)
                            for f in faults), hset._key, n_modes)
    prob = _PROBLEMS.get(key)
    if prob is None:
        prob = HarmonicBalanceProblem(linear_structure(model, faults, n_modes), faults, hset)
        prob.model = model
        _PROBLEMS[key] = prob
        if len(_PROBLEMS) > 16:
            _PROBLEMS.popitem(last=False)
    return prob


def steady_state(model, speed: float, faults: Sequence | None = None, harmonics: int = 3,
                 subharmonic: int = 1, hset: HarmonicSet | None = None,
                 stability: bool = True, use_cache: bool = True,
                 torus: bool = False, n_modes: int | None = None) -> PeriodicSolution:
    """Steady state at reference speed ``speed`` (rad/s).

    ``faults``: fault names (switched on) or objects; None = the file's active
    faults. ``harmonics``: H per base frequency (box limit for several
    rotor speeds). ``hset`` None: :func:`for_model`'s set, for commensurate rotor
    speeds the one-frequency equivalent of the box (labels (l1, l2) kept) unless
    ``torus`` (ignored when ``hset`` is given). ``n_modes``: None = exact
    condensation of the full model; an int = the Craig–Bampton model with that
    many fixed-interface modes (the model Newmark ``n_modes`` integrates).
    Solutions are cached per speed and warm-start neighbours. Raises
    :class:`~rotor_twin.errors.HarmonicBalanceConvergenceError` (speed, residual)
    when Newton fails.
    """
    model2, objs = _resolve(model, faults)
    if not objs:
        raise ValueError("steady_state needs at least one active fault; the linear "
                         "response is model-level (unbalance response)")
    hs = hset or for_model(model2.speed_ratios, harmonics, subharmonic, torus=torus)
    prob = problem_for(model2 if model2 is not model else model, objs, hs, n_modes)
    pkey = (id(prob), round(float(speed), 9))
    if use_cache and pkey in _SOLUTIONS:
        return _SOLUTIONS[pkey]
    near = [s for (pid, w), s in _SOLUTIONS.items() if pid == id(prob)]
    z0 = None
    if near:
        best = min(near, key=lambda s: abs(s.speed - speed))
        if abs(best.speed - speed) <= 0.02 * max(speed, 1.0):
            z0 = best.z
    try:
        sol = prob.solve(speed, z0=z0, stability=stability)
    except HarmonicBalanceConvergenceError:
        if z0 is None:
            raise
        sol = prob.solve(speed, stability=stability)
    sol.extra["model"] = model2
    if use_cache:
        _SOLUTIONS[pkey] = sol
        if len(_SOLUTIONS) > 256:
            _SOLUTIONS.popitem(last=False)
    return sol


def sweep(model, speed_from: float, speed_to: float, faults: Sequence | None = None, *,
          node: str | int | None = None, harmonics: int = 3, hset: HarmonicSet | None = None,
          overrides: dict | None = None, options: ContinuationOptions | None = None,
          progress: bool = False, label: str = "", torus: bool = False,
          n_modes: int | None = None) -> Branch:
    """Amplitude–speed branch by pseudo-arclength continuation (through folds).
    ``torus``, ``n_modes``: as in :func:`steady_state`."""
    model2, prob, node_i = _branch_problem("sweep", model, faults, overrides, hset, harmonics,
                                           torus, n_modes, node)
    lab = model2.node_labels[node_i]
    opt = options or ContinuationOptions()
    if opt.amplitude_scale <= 0:
        speeds = np.linspace(min(speed_from, speed_to), max(speed_from, speed_to), 41)
        amp = max(float(np.abs(prob.cache.get(w).Q_lin_nl).max()) for w in speeds[1:])
        opt = ContinuationOptions(**{**opt.__dict__, "amplitude_scale": amp})
    br = continue_branch(prob, speed_from, speed_to, lambda s: s.max_radius(node_i),
                         options=opt, progress=progress, label=label or f"node {lab}")
    br.node_label = lab
    br.extra_model = model2
    return br


def stability_steps(hset: HarmonicSet) -> int:
    """Cayley steps per common period for the run-up's Floquet multipliers:
    4 per AFT sample of each base frequency's revolutions in that period
    (``4 · max_j k_j · grid_j``, k = (5, 7) for 1 : 1.4), at least 128, a power of 2.

    The monodromy default (``max(128, 4 n_max)``, 128 steps over 5 inner
    revolutions) does not resolve the dual rotor's smoothed 5° arc edges: its
    largest multiplier is off by up to 6x (230 rad/s: 6.4 against 0.949) and
    flips between "fold", "period doubling" and "Neimark–Sacker" from speed to
    speed; with 2048 steps it agrees with 8192 to 2e-3 over 160–341 rad/s.

    A collapsed one-frequency set gets the steps of the torus it came from: the
    monodromy samples the solution in time, so the steps that resolve the contact
    events do not depend on how the harmonics are indexed (the 1-D AFT grid, 2048
    samples, would give 8192).
    """
    from rotor_twin.solvers.harmonic_balance.results import commensurate_or_ones

    if hset.origin is not None:
        return stability_steps(hset.origin)
    k = commensurate_or_ones(hset)
    nmax = int(np.abs(hset.indices @ k).max())
    revs = max(int(kj) * int(g) for kj, g in zip(k, hset.grid, strict=True))
    n = max(128, 4 * nmax, 4 * revs)
    return int(2 ** np.ceil(np.log2(n)))


def run_up(model, speeds: Sequence[float], faults: Sequence | None = None, *,
           node: str | int | None = None, harmonics: int = 3, hset: HarmonicSet | None = None,
           overrides: dict | None = None, stability: bool = False, progress: bool = False,
           label: str = "", n_stability_steps: int | None = None,
           torus: bool = False, n_modes: int | None = None) -> Branch:
    """Amplitude–speed curve at fixed speeds (warm-started, in the given order):
    the robust choice where the branch has many folds (the dual rotor's
    partial rub); unconverged speeds are listed in ``Branch.failures``.
    ``stability``: Floquet multipliers of every converged point with
    ``n_stability_steps`` Cayley steps per period (default :func:`stability_steps`).
    ``torus``, ``n_modes``: as in :func:`steady_state`."""
    model2, prob, node_i = _branch_problem("run_up", model, faults, overrides, hset,
                                           harmonics, torus, n_modes, node)
    lab = model2.node_labels[node_i]
    br = fixed_speed_sweep(prob, speeds, lambda s: s.max_radius(node_i), stability=False,
                           progress=progress, label=label or f"node {lab}")
    if stability:
        import time

        from rotor_twin.solvers.harmonic_balance.stability import floquet_stability

        t0, n_steps = time.perf_counter(), n_stability_steps or stability_steps(prob.hset)
        pts = [p for p in br.points if p.converged]
        if progress:
            import sys

            from tqdm import tqdm

            pts = tqdm(pts, desc=f"Floquet stability ({n_steps} steps/period)", unit="pt",
                       file=sys.stderr, leave=False)
        for p in pts:
            p.solution.stability = st = floquet_stability(prob, p.solution, n_steps)
            p.stable, p.kind = st.stable, st.kind
        br.time_s += time.perf_counter() - t0
    br.node_label = lab
    br.extra_model = model2
    return br
