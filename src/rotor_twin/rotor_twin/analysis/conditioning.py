"""Is a linear result an answer? Checks of modal results against the model's round-off.

A model can be valid, value by value, and still numerically meaningless: a support of
1e13 N/m on a 1 mm shaft, a slice of an element, a rotor that hangs on a hair. Its
eigen-solve then returns frequencies at the round-off floor (8e-9 rad/s), NaN, or nothing.
:func:`checked_modes` turns each of these into a :class:`SolverError` that names the
stiffest and the softest part of the model, i.e. what to change.

The floor: the eigenvalues ω² of (K, M) are computed to about ``eps · ω_max²`` with
``ω_max² ≈ max_i K_ii / M_ii``; a mode with ``ω² < 100 · eps · ω_max²`` is known to
worse than 1 %, so it is no answer.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from rotor_twin.analysis.modes import ModalResults, complex_modes
from rotor_twin.errors import SolverError
from rotor_twin.model.assembly import RotorModel

ROUND_OFF_FACTOR = 100.0  # ω² below this many eps·ω_max² is round-off


def stiffness_extremes(model: RotorModel) -> str:
    """Where the model is stiffest relative to its mass (the highest ω² it can have), in
    the user's terms: the bearing or the element at that node."""
    kd, md = np.diag(model.K), np.diag(model.M)
    ratio = np.where(md > 0, np.abs(kd) / np.where(md > 0, md, 1.0), np.inf)
    i = int(np.argmax(ratio))
    node = model.node_labels[i // 4]
    parts = []
    kb = np.diag(model.K_bearing)[i]
    if kb > 0.5 * abs(kd[i]):
        names = [b.name for b in model.bearings if i in b.dofs]
        k = max((float(np.max(np.abs(b.K))) for b in model.bearings if i in b.dofs),
                default=kb)
        parts.append(f"bearing {', '.join(names) or '?'} ({k:.3g} N/m) at node {node}")
    else:
        els = [e for e in model.elements if i // 4 in (e.node_i, e.node_j)]
        if els:
            e = min(els, key=lambda e: e.length_m)
            parts.append(f"element {e.label} ({e.length_m:.3g} m long, {e.od_m:.3g} m "
                         f"across) at node {node}")
        else:
            parts.append(f"node {node}")
    return f"stiffest: {parts[0]}, sqrt(K/M) = {np.sqrt(ratio[i]):.3g} rad/s"


def check_modes(res: ModalResults, model: RotorModel) -> None:
    """Refuse a modal result that is no answer (SolverError saying what to change)."""
    lam = np.asarray(res.eigenvalues)
    if lam.size and not np.all(np.isfinite(lam)):
        raise SolverError(f"{model.source}: the modes are not finite (NaN or inf): the "
                          f"model is numerically singular; {stiffness_extremes(model)}")
    if lam.size == 0:
        raise SolverError(
            f"{model.source}: no oscillating mode at {res.speed_rad_s:g} rad/s: every root "
            f"is overdamped (damping ratio >= 0.999); the damping is too high for this "
            f"rotor (alpha0 = {model.alpha0:g} 1/s, beta0 = {model.beta0:g} s, largest "
            f"bearing damping {float(np.max(np.abs(np.diag(model.C_bearing)))):.3g} N s/m)"
            "; lower it, or use --undamped")
    kd, md = np.diag(model.K), np.diag(model.M)
    w_max2 = float(np.max(np.abs(kd) / np.where(md > 0, md, np.inf)))
    w_min = float(np.min(res.natural_frequency_rad_s))
    floor2 = ROUND_OFF_FACTOR * np.finfo(float).eps * w_max2
    if w_min ** 2 < floor2 and getattr(model, "held", True):
        raise SolverError(
            f"{model.source}: the lowest mode ({w_min:.3g} rad/s) is below the round-off "
            f"floor of this model ({np.sqrt(floor2):.3g} rad/s): its stiffness-to-mass "
            f"ratios span too many orders of magnitude ({stiffness_extremes(model)}). "
            "Soften the stiffest supports, lengthen the shortest elements, or stiffen the "
            "softest supports")


def checked_modes(model: RotorModel, speed_rad_s: float = 0.0, **kw) -> ModalResults:
    """:func:`rotor_twin.analysis.modes.complex_modes`, refused when it is no answer."""
    try:
        with np.errstate(all="ignore"):
            res = complex_modes(model, speed_rad_s, **kw)
    except (sla.LinAlgError, ValueError, np.linalg.LinAlgError) as exc:
        raise SolverError(f"{model.source}: the modes cannot be computed "
                          f"({type(exc).__name__}: {str(exc)[:120]}): the mass or stiffness "
                          f"matrix is singular to machine precision; "
                          f"{stiffness_extremes(model)}") from None
    check_modes(res, model)
    return res
