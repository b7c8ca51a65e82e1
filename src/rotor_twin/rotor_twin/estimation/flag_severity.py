"""The fit behind a raised flag's severity: the comparator's windows since the flag's onset
→ order vectors → :func:`estimate_fault` of the rotor file's fault at the flagged location
→ a :class:`~rotor_twin.records.Severity` (ESTIMATED with 95 % intervals, or FAILED with
the reason). Given to the comparator (``Comparator(..., severity_fit=fit_severity)``) by
the node: the collection of windows is diagnosis's, the fitting is estimation's (see
:mod:`rotor_twin.diagnosis.severity`)."""

from __future__ import annotations

import math

from rotor_twin.diagnosis.severity import STEADY_TOL, SeverityRequest
from rotor_twin.estimation.orders import order_vectors_from_windows
from rotor_twin.estimation.severity import PARAMETERS, estimate_fault
from rotor_twin.records import SEVERITY_ESTIMATED, SEVERITY_FAILED, Severity

#: orders fitted, and the unit of each fitted parameter in the report
ORDERS = (1.0, 2.0, 3.0)
UNITS = {"clearance_m": "m", "contact_stiffness_n_per_m": "N/m", "friction": "1",
         "depth_ratio": "1"}


def fit_severity(req: SeverityRequest) -> Severity:
    """Fit ``req``'s fault to its windows (seconds to a minute of harmonic-balance solves).
    A parameter the order vectors do not constrain gets its whole admissible range as
    interval, and the reason says which."""
    if req.reason:
        return Severity(SEVERITY_FAILED, req.fault, reason=req.reason)
    try:
        ov = order_vectors_from_windows(req.windows, req.probes, ORDERS,
                                        rel_tol=STEADY_TOL, min_windows=req.min_windows)
    except ValueError as exc:
        return Severity(SEVERITY_FAILED, req.fault, reason=f"no order vectors: {exc}")
    speeds = [float(w) for w in ov.speeds_rad_s]
    try:
        est = estimate_fault(req.model, ov, req.fault, kind=req.kind)
    except Exception as exc:  # noqa: BLE001 - a failed fit is reported, not raised
        return Severity(SEVERITY_FAILED, req.fault, speeds_rad_s=speeds,
                        reason=f"fit failed: {type(exc).__name__}: {exc}")
    ps = est.parameters
    sev = Severity(SEVERITY_ESTIMATED, req.fault, names=[p.name for p in ps],
                   units=[UNITS.get(p.name, "") for p in ps],
                   values=[p.value for p in ps], low=[p.low for p in ps],
                   high=[p.high for p in ps], speeds_rad_s=speeds,
                   chi2_reduced=est.chi2_reduced)
    bad = [p.name for p in ps if not all(map(math.isfinite, (p.value, p.low, p.high)))]
    if bad:
        return Severity(SEVERITY_FAILED, req.fault, speeds_rad_s=speeds,
                        reason=f"no finite interval for {', '.join(bad)}")
    notes = [f"{len(speeds)} steady speed(s), {int(ov.windows.sum())} window(s)"]
    if not est.converged:
        notes.append(f"fit stopped before converging ({est.message})")
    ranges = {k: (lo, hi) for k, _, lo, hi in PARAMETERS[req.kind]}
    free = [p.name for p in ps if p.name in ranges  # (the range to rounding)
            and p.low <= ranges[p.name][0] * (1 + 1e-9)
            and p.high >= ranges[p.name][1] * (1 - 1e-9)]
    if free:
        why = (": at one steady speed clearance and contact stiffness are not separable"
               if req.kind == "rub" and len(speeds) == 1 else "")
        notes.append(f"not constrained by these order vectors{why}: "
                     f"{', '.join(free)} (interval: the admissible range)")
    sev.reason = "; ".join(notes)
    return sev
