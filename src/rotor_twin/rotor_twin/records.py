"""The records the twin passes around: fault flags and steady-state predictions.

Plain dataclasses, ROS-free, one definition each, used by the comparator (which raises
flags), the steady-state predictor (which makes predictions), the launcher (which collects
both from the live topics) and the analysis of a recorded bag (which reads both back).

At the ROS edge a record is one message: a :class:`FaultFlag` is a
``rotor_twin_msgs/FaultReport``, a :class:`Prediction` a
``rotor_twin_msgs/SteadyStatePrediction``. ``from_msg`` reads any object with the
message's fields (an rclpy message or one decoded from a bag's schema), so it needs no
ROS; the other direction builds message classes and lives with the nodes
(:mod:`rotor_twin.nodes.messages`). Times are simulated seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: Fault levels, as diagnostic_msgs/DiagnosticStatus.
OK, WARN, ERROR = 0, 1, 2

#: Severity estimate status, as rotor_twin_msgs/SeverityEstimate.
SEVERITY_NONE, SEVERITY_ESTIMATED, SEVERITY_FAILED = 0, 1, 2


def time_s(t) -> float:
    """Seconds of a builtin_interfaces/Time (``sec``, ``nanosec``)."""
    return float(t.sec) + 1e-9 * float(t.nanosec)


@dataclass
class Severity:
    """How large a flagged fault is: the fitted parameters of the rotor file's fault with
    their 95 % intervals (SI; ``units[i]`` the unit of ``names[i]``), from the order
    vectors at ``speeds_rad_s``. ``status``: SEVERITY_NONE (not estimated),
    SEVERITY_ESTIMATED, SEVERITY_FAILED (``reason`` says why); ``reason`` may also carry
    a note on an estimate (e.g. why an interval is wide)."""

    status: int = SEVERITY_NONE
    fault: str = ""
    names: list[str] = field(default_factory=list)
    units: list[str] = field(default_factory=list)
    values: list[float] = field(default_factory=list)
    low: list[float] = field(default_factory=list)
    high: list[float] = field(default_factory=list)
    speeds_rad_s: list[float] = field(default_factory=list)
    chi2_reduced: float = math.nan
    reason: str = ""

    def interval(self, name: str) -> tuple[float, float, float]:
        """(value, low, high) of parameter ``name``."""
        i = self.names.index(name)
        return self.values[i], self.low[i], self.high[i]

    @classmethod
    def from_msg(cls, msg) -> Severity:
        return cls(status=int(msg.status), fault=str(msg.fault),
                   names=[str(v) for v in msg.names], units=[str(v) for v in msg.units],
                   values=[float(v) for v in msg.values],
                   low=[float(v) for v in msg.lower], high=[float(v) for v in msg.upper],
                   speeds_rad_s=[float(v) for v in msg.speeds_rad_s],
                   chi2_reduced=float(msg.chi2_reduced), reason=str(msg.reason))


@dataclass
class FaultFlag:
    """One raised (or just cleared) fault: what a FaultReport carries.

    ``onset_s``: start of the window streak that raised it; ``stamp_s``: time of the
    report (the end of the window that raised or cleared it; NaN until reported).
    ``level`` (OK/WARN/ERROR) and ``message`` are the comparator's; a FaultReport does
    not carry them, so a flag read from a message has ``level`` None and no message.
    ``evidence``: feature values as text, as they go into the report; ``severity``: the
    estimate of how large the fault is (None: not estimated; bags recorded before the
    field read as None).
    """

    kind: str
    plane: str
    level: int | None
    confidence: float
    message: str
    evidence: dict[str, str]
    onset_s: float
    active: bool = True
    stamp_s: float = math.nan
    severity: Severity | None = None

    @classmethod
    def from_msg(cls, msg) -> FaultFlag:
        """The flag of a FaultReport (plane: the evidence's ``plane``, else the header's
        frame id)."""
        evidence = {str(kv.key): str(kv.value) for kv in msg.evidence}
        return cls(kind=str(msg.kind), plane=evidence.get("plane", str(msg.header.frame_id)),
                   level=None, confidence=float(msg.confidence), message="",
                   evidence=evidence,
                   onset_s=time_s(msg.onset), active=bool(msg.active),
                   stamp_s=time_s(msg.header.stamp),
                   severity=_severity(getattr(msg, "severity", None)))


@dataclass
class Prediction:
    """A steady-state prediction of the probe responses at one reference speed.

    ``amplitudes[i, h]``: complex amplitude (m, 0-peak) of probe ``probe_names[i]`` at
    harmonic ``h`` (frequency ``harmonic_frequencies_rad_s[h]``, multi-index
    ``harmonic_indices[h]`` on the rotor speeds). ``orbit_x``/``orbit_y``: one period at
    the first probe's node (m). ``stamp_s``: publication time (NaN before publishing).
    """

    speed_ref_rad_s: float
    speeds_rad_s: np.ndarray  # [n_rotors]
    harmonic_frequencies_rad_s: np.ndarray  # [n_h]
    harmonic_indices: np.ndarray  # [n_h, n_base] int
    probe_names: list[str]
    amplitudes: np.ndarray  # [n_probes, n_h] complex, m 0-peak
    orbit_x: np.ndarray
    orbit_y: np.ndarray
    stable: bool | None  # None: not computed
    converged: bool
    solve_time_s: float
    message: str
    cached: bool = False
    stamp_s: float = math.nan

    @classmethod
    def from_msg(cls, msg) -> Prediction:
        """The prediction of a SteadyStatePrediction message (the reference speed is the
        first rotor's, as the nodes publish it)."""
        speeds = np.asarray(msg.speeds_rad_s, float)
        freqs = np.asarray(msg.harmonic_frequencies_rad_s, float)
        nb = int(msg.n_base_frequencies)
        idx = np.asarray(msg.harmonic_indices, dtype=int)
        idx = idx.reshape(-1, nb) if nb > 0 else np.zeros((freqs.size, 0), dtype=int)
        amps = np.array([np.asarray(p.real, float) + 1j * np.asarray(p.imag, float)
                         for p in msg.probes], dtype=complex).reshape(len(msg.probes), -1)
        return cls(speed_ref_rad_s=float(speeds[0]) if speeds.size else math.nan,
                   speeds_rad_s=speeds, harmonic_frequencies_rad_s=freqs,
                   harmonic_indices=idx, probe_names=[str(p.probe_name) for p in msg.probes],
                   amplitudes=amps, orbit_x=np.asarray(msg.orbit_x, float),
                   orbit_y=np.asarray(msg.orbit_y, float), stable=_stability(msg),
                   converged=bool(msg.converged), solve_time_s=float(msg.solve_time_s),
                   message=str(msg.message), stamp_s=time_s(msg.header.stamp))


def _severity(msg) -> Severity | None:
    """The severity of a FaultReport; None when not estimated or the bag predates it."""
    if msg is None or int(msg.status) == SEVERITY_NONE:
        return None
    return Severity.from_msg(msg)


def _stability(msg) -> bool | None:
    """Stable / unstable / unknown (None) of a SteadyStatePrediction; bags recorded before
    the ``stability`` constants carry a bool ``stable``."""
    if hasattr(msg, "stability"):
        return {1: True, 2: False}.get(int(msg.stability))
    return bool(msg.stable)
