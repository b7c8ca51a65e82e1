"""Records to messages at the ROS edge (the other direction is ``Record.from_msg`` in
:mod:`rotor_twin.records`, which needs no ROS)."""

from __future__ import annotations

from builtin_interfaces.msg import Time

from rotor_twin.nodes import common
from rotor_twin.records import FaultFlag, Prediction
from rotor_twin_msgs.msg import FaultReport, HarmonicAmplitude, SteadyStatePrediction


def fault_flag_to_msg(flag: FaultFlag, stamp_s: float) -> FaultReport:
    """A FaultReport stamped ``stamp_s`` (simulated s) with the plane as frame id and in
    the evidence."""
    report = FaultReport(kind=flag.kind, confidence=float(flag.confidence),
                         evidence=common.key_values({"plane": flag.plane, **flag.evidence}),
                         onset=common.stamp(max(flag.onset_s, 0.0)), active=bool(flag.active))
    report.header.stamp = common.stamp(stamp_s)
    report.header.frame_id = flag.plane
    return report


def prediction_to_msg(pred: Prediction, stamp: Time, frame_id: str) -> SteadyStatePrediction:
    """A SteadyStatePrediction (harmonic indices flattened row by row)."""
    msg = SteadyStatePrediction()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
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
    msg.stable, msg.converged = bool(pred.stable), bool(pred.converged)
    msg.solve_time_s = float(pred.solve_time_s)
    msg.message = pred.message
    return msg
