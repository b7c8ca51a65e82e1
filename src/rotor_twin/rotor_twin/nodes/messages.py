"""Records to messages at the ROS edge (the other direction is ``Record.from_msg`` in
:mod:`rotor_twin.records`, which needs no ROS)."""

from __future__ import annotations

from builtin_interfaces.msg import Time

from rotor_twin.nodes import common
from rotor_twin.records import FaultFlag, Prediction, Severity
from rotor_twin_msgs.msg import (
    FaultReport,
    HarmonicAmplitude,
    SeverityEstimate,
    SteadyStatePrediction,
)


def plane_frame(plane: str) -> str:
    """The frame id of a measurement plane (``node 24`` -> ``node_24``): letters, digits
    and underscores, as a tf frame."""
    return "".join(c if c.isalnum() else "_" for c in plane.strip())


#: Prediction.stable (True / False / None) -> SteadyStatePrediction.stability.
STABILITY = {True: SteadyStatePrediction.STABILITY_STABLE,
             False: SteadyStatePrediction.STABILITY_UNSTABLE,
             None: SteadyStatePrediction.STABILITY_UNKNOWN}


def severity_to_msg(sev: Severity | None) -> SeverityEstimate:
    """A SeverityEstimate (STATUS_NONE, chi2 NaN, for None)."""
    if sev is None:
        return SeverityEstimate(status=SeverityEstimate.STATUS_NONE, chi2_reduced=float("nan"))
    return SeverityEstimate(status=int(sev.status), fault=sev.fault, names=list(sev.names),
                            units=list(sev.units), values=common.doubles(sev.values),
                            lower=common.doubles(sev.low), upper=common.doubles(sev.high),
                            speeds_rad_s=common.doubles(sev.speeds_rad_s),
                            chi2_reduced=float(sev.chi2_reduced), reason=sev.reason)


def fault_flag_to_msg(flag: FaultFlag, stamp_s: float, machine: str = "") -> FaultReport:
    """A FaultReport stamped ``stamp_s`` (simulated s), the plane's frame as frame id, the
    plane's name in the evidence and the flag's severity (STATUS_NONE when it has none)."""
    report = FaultReport(machine=machine, kind=flag.kind, confidence=float(flag.confidence),
                         evidence=common.key_values({"plane": flag.plane, **flag.evidence}),
                         onset=common.stamp(max(flag.onset_s, 0.0)), active=bool(flag.active),
                         severity=severity_to_msg(flag.severity))
    report.header.stamp = common.stamp(stamp_s)
    report.header.frame_id = plane_frame(flag.plane)
    return report


def prediction_to_msg(pred: Prediction, stamp: Time, machine: str) -> SteadyStatePrediction:
    """A SteadyStatePrediction (harmonic indices flattened row by row; no frame id: the
    probes sit at several planes)."""
    msg = SteadyStatePrediction(machine=machine)
    msg.header.stamp = stamp
    msg.speeds_rad_s = common.doubles(pred.speeds_rad_s)
    msg.harmonic_frequencies_rad_s = common.doubles(pred.harmonic_frequencies_rad_s)
    idx = pred.harmonic_indices
    msg.harmonic_indices = [int(v) for v in idx.ravel()]
    msg.n_base_frequencies = int(idx.shape[1])
    msg.probes = [
        HarmonicAmplitude(probe_name=name, real=common.doubles(a.real),
                          imag=common.doubles(a.imag))
        for name, a in zip(pred.probe_names, pred.amplitudes, strict=True)
    ]
    msg.orbit_x = common.doubles(pred.orbit_x)
    msg.orbit_y = common.doubles(pred.orbit_y)
    msg.stability = STABILITY[None if pred.stable is None else bool(pred.stable)]
    msg.converged = bool(pred.converged)
    msg.solve_time_s = float(pred.solve_time_s)
    msg.message = pred.message
    return msg
