"""The analysis of a recorded run-up finds the 1× peaks where the linear unbalance
response of the model puts them (within the speed resolution of the run-up)."""

from __future__ import annotations

from array import array

import numpy as np
import pytest
from rotor_twin.analysis.recording import load_recording
from rotor_twin.analysis.report import write_report
from rotor_twin.analysis.unbalance import unbalance_response
from rotor_twin.io.rotor_file import load_model
from rotor_twin.paths import default_case
from rotor_twin.solvers.time_response import simulate
from synthetic_bags import write_bag

RAMP = 40.0  # rad/s²: slow enough that the response follows the steady one closely


def _blocks(resp, names, block=200):
    """ProbeBlock messages of a simulated response (as the integrator node publishes)."""
    from rotor_twin_msgs.msg import ProbeBlock

    fs = 1.0 / resp.dt
    cols = [resp.output_names.index(n) for n in names]
    theta = resp.theta[:, 0]
    msgs = []
    for b, k0 in enumerate(range(0, resp.t.size - block + 1, block)):
        sl = slice(k0, k0 + block)
        m = ProbeBlock()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(round(resp.t[k0] * 1e9)), 10**9)
        m.sample_rate_hz = fs
        m.probe_names = list(names)
        m.samples_per_probe = block
        m.data = array("d", resp.outputs[sl][:, cols].T.ravel())
        m.speed_rad_s = array("d", resp.speed[sl])
        m.shaft_angle_rad = array("d", theta[sl])
        m.sequence = b
        msgs.append(m)
    return msgs


@pytest.fixture(scope="module")
def runup_report(tmp_path_factory):
    model = load_model(default_case())
    w0, w1 = 330.0, 640.0
    resp = simulate(model, w0, (w1 - w0) / RAMP + 0.2, ramp_to=w1, ramp_rate=RAMP,
                    n_modes=20, steps_per_rev=60)
    out = tmp_path_factory.mktemp("runup")
    write_bag(out / "bag", _blocks(resp, ["n24_x", "n24_y", "n8_x", "n8_y"]))
    rec = load_recording(out / "bag")
    return model, rec, write_report(rec, out / "report")


@pytest.mark.parametrize("node,label", [("24", "n24"), ("8", "n8")])
def test_bode_peak_of_the_run_up_is_at_the_linear_response_peak(runup_report, node, label):
    model, rec, report = runup_report
    lin = unbalance_response(model, np.linspace(300.0, 700.0, 801))
    lin_peaks = [s for s, _ in lin.peaks(node, "x")]
    measured = report.bode_peaks[label]
    assert len(measured) == 1 and len(lin_peaks) == 1, (measured, lin_peaks)
    # speed resolution of the run-up: the speed swept during one analysis window
    # (8 revolutions at the peak speed) at the ramp rate
    resolution = RAMP * 8 * 2 * np.pi / lin_peaks[0]
    print(f"node {node}: run-up 1x peak {measured[0]:.1f} rad/s, linear {lin_peaks[0]:.1f} rad/s,"
          f" resolution {resolution:.1f} rad/s")
    assert abs(measured[0] - lin_peaks[0]) <= resolution, (measured, lin_peaks, resolution)


def test_run_up_report_has_waterfall_and_bode_for_every_plane(runup_report):
    _, _, report = runup_report
    names = {p.name for p in report.figures}
    for label in ("n24", "n8"):
        assert {f"waterfall_{label}.png", f"bode_{label}.png"} <= names
