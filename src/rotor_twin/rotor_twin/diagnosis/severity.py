"""Severity of a raised flag: how large the fault is, from the comparator's own windows.

Once a rub or crack flag is raised, the comparator keeps the windows from the flag's onset
on; when ``min_windows`` non-overlapping steady windows at one speed are in (or the speed
leaves its set point, or the flag clears), a :class:`SeverityRequest` is due. The default,
one, makes it due at the raise itself, from the windows that raised it: a report never
waits for data that may not come (a run that stops). The windows' order vectors then carry
the estimator's noise floor (10⁻³ of the largest) and the model's 1 % uncertainty rather
than a window-to-window scatter. Running it
(pure: a snapshot of the windows, no comparator state; the node runs it in a worker
thread) calls the fit the comparator was given — the node and the tests give
:func:`rotor_twin.estimation.flag_severity.fit_severity` (estimation sits above diagnosis:
it fits the rotor file's fault at the flagged location to the windows' order vectors with
:func:`rotor_twin.estimation.estimate_fault`: harmonic balance, weighted least squares,
95 % intervals); a comparator without a fit makes no requests — and returns a
:class:`~rotor_twin.records.Severity`: ESTIMATED with the intervals, or FAILED with the
reason. A parameter the order vectors do not constrain gets its whole admissible range as
interval, and the estimate says which: at one steady speed a full annular rub's orbit is a
synchronous circle, whose 1× fixes two combinations of clearance, contact stiffness and
friction, not the three.

Unbalance changes (``sync_change``) are not estimated here: the whole unbalance
(:func:`rotor_twin.estimation.estimate_unbalance`) needs the planes of the machine's
unbalance, which a one-node flag does not give.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from rotor_twin.diagnosis.candidates import element_label
from rotor_twin.model.assembly import RotorModel
from rotor_twin.records import SEVERITY_FAILED, FaultFlag, Severity

#: flag kinds whose severity is estimated
ESTIMATED_KINDS = ("rub", "crack")
STEADY_TOL = 2e-3  # relative speed spread of a steady window (as estimation.orders)


def _key(flag: FaultFlag) -> str:
    return flag.kind  # one flag per kind at a time (the comparator's hysteresis)


@dataclass
class SeverityRequest:
    """One estimate to make: the flag, the rotor-file fault to fit (``fault``; empty with
    ``reason`` when there is none) and the windows since the flag's onset."""

    model: RotorModel
    flag: FaultFlag
    stamp_s: float
    fault: str
    kind: str
    probes: list[tuple[str, int, float]]
    windows: list = field(default_factory=list)
    reason: str = ""
    min_windows: int = 1
    fit: Callable[[SeverityRequest], Severity] | None = None

    def run(self) -> Severity:
        """Fit (seconds to a minute of harmonic-balance solves) → the severity record; the
        fit is the estimator given to :class:`SeverityEstimator` (``fit``)."""
        if self.reason or self.fit is None:
            return Severity(SEVERITY_FAILED, self.fault,
                            reason=self.reason or "no severity fit given")
        return self.fit(self)


class SeverityEstimator:
    """Keeps the windows since each raised flag's onset and says when its estimate is due
    (module docstring). ``planes``: the comparator's (order of the features in a window)."""

    def __init__(self, model: RotorModel, planes: list,
                 fit: Callable[[SeverityRequest], Severity], min_windows: int = 1,
                 max_windows: int = 64) -> None:
        self.model = model
        self.fit = fit
        self.planes = list(planes)
        self.min_windows = int(min_windows)
        self.max_windows = int(max_windows)
        self.probes = []
        for i, pl in enumerate(self.planes):
            for ch, ang in ((pl.channel_a, pl.angle_a_rad), (pl.channel_b, pl.angle_b_rad)):
                self.probes.append((model.probes[ch].name, i, float(ang)))
        self._pending: dict[str, SeverityRequest] = {}

    @property
    def pending(self) -> int:
        return len(self._pending)

    def request(self, flag: FaultFlag, stamp_s: float) -> SeverityRequest | None:
        """Register a raised flag (kinds :data:`ESTIMATED_KINDS`); the request collects
        windows until :meth:`add` says it is due (None: not an estimated kind)."""
        if flag.kind not in ESTIMATED_KINDS:
            return None
        fault, reason = self._fault_of(flag)
        req = SeverityRequest(self.model, flag, stamp_s, fault,
                              "rub" if flag.kind == "rub" else "crack", self.probes,
                              reason=reason, min_windows=1, fit=self.fit)
        self._pending[_key(flag)] = req
        return req

    def add(self, window: list, cleared: list[FaultFlag] = ()) -> list[SeverityRequest]:
        """Take one complete window (per-plane features, in ``planes`` order); the requests
        now due: enough non-overlapping steady windows at one speed since the onset, the
        speed left it, or the flag was cleared (``cleared``: flags this window cleared)."""
        due = []
        gone = {_key(f) for f in cleared}
        w0 = window[0]
        steady = (w0.speed_max_rad_s - w0.speed_min_rad_s) <= STEADY_TOL * max(
            abs(w0.speed_rad_s), 1e-9)
        for key, req in list(self._pending.items()):
            if w0.t_start_s >= req.flag.onset_s - 1e-9:
                if steady:
                    req.windows.append(list(window))
                    del req.windows[:-self.max_windows]
            done = key in gone or req.reason
            if not done and req.windows:
                if not steady or abs(w0.speed_rad_s - req.windows[0][0].speed_rad_s) > \
                        STEADY_TOL * abs(req.windows[0][0].speed_rad_s):
                    done = True  # the speed moved on: estimate from what there is
                else:
                    done = _independent(req.windows) >= self.min_windows
            if done:
                due.append(self._pending.pop(key))
        return due

    def _fault_of(self, flag: FaultFlag) -> tuple[str, str]:
        """(rotor-file fault name, '') of the flagged location, or ('', why not)."""
        m = self.model
        for spec in m.fault_specs:
            p = spec.params
            if flag.kind == "rub" and spec.kind in ("rub", "partial_rub") and "node" in p:
                if f"node {m.node_labels[m.node_index(p['node'])]}" == flag.plane:
                    return spec.name, ""
            if flag.kind == "crack" and spec.kind == "crack" and "nodes" in p:
                a, b = (m.node_index(n) for n in p["nodes"])
                for e, el in enumerate(m.elements):
                    if {el.node_i, el.node_j} == {a, b} and element_label(m, e) == flag.plane:
                        return spec.name, ""
        return "", (f"{m.source} has no {flag.kind} fault at {flag.plane} whose parameters "
                    "could be fitted")


def _independent(windows: list) -> int:
    """Non-overlapping windows among ``windows`` (taken in time order)."""
    n, t_free = 0, -math.inf
    for w in windows:
        if w[0].t_start_s >= t_free - 1e-9:
            n += 1
            t_free = w[0].t_end_s
    return n
