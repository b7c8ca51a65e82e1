"""The study, balance and estimate verbs: output, files, and clear errors on bad input."""

from __future__ import annotations

from array import array

import numpy as np
import pytest
import yaml
from rotor_twin.analysis.balancing import model_influence
from rotor_twin.cli.main import main
from rotor_twin.io.rotor_file import load_model
from rotor_twin.paths import default_case

CASE = str(default_case("two_span.yaml"))


def test_study_verb_writes_parquet_and_plots(tmp_path, capsys):
    import pyarrow.parquet as pq

    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump({
        "rotor": CASE, "faults": ["rub"], "stability": False, "nodes": [24],
        "parameters": [{"path": "speed", "from": 400.0, "to": 500.0, "n": 3},
                       {"path": "faults.rub.clearance_m", "from": 7e-5, "to": 1e-4, "n": 2}]}))
    out = tmp_path / "res"
    assert main(["study", str(f), "--workers", "0", "--out", str(out), "--no-progress",
                 "--export", str(tmp_path / "all.parquet"), "--plot", str(tmp_path / "p")]) == 0
    text = capsys.readouterr().out
    assert "6/6 cases finished" in text
    assert pq.read_table(tmp_path / "all.parquet").num_rows == 6
    for name in ("p_surface.png", "p_scatter.png", "p_rubmap.png"):
        assert (tmp_path / name).stat().st_size > 1000
    # run again: nothing left to do
    assert main(["study", str(f), "--workers", "0", "--out", str(out), "--no-progress"]) == 0
    assert "0 now, 6 done before" in capsys.readouterr().out


def test_study_verb_names_bad_input(tmp_path, capsys):
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump({"rotor": CASE, "faults": ["rub"],
                                 "parameters": [{"path": "faults.rub.nope.x", "values": [1]}]}))
    assert main(["study", str(f), "--workers", "0"]) == 2
    assert "faults.rub.nope is not in the rotor file" in capsys.readouterr().err
    assert main(["study", str(tmp_path / "missing.yaml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def _readings(V, speeds, probes):
    return [{"speed_rad_s": float(w), "probe": p, "amplitude_m": float(abs(V[s, j])),
             "phase_deg": float(np.degrees(np.angle(V[s, j])))}
            for s, w in enumerate(speeds) for j, p in enumerate(probes)]


def test_balance_verb_from_a_measurement_file(tmp_path, capsys):
    """Readings made with an unbalance in the balance planes: the correction is its
    opposite, by both methods."""
    model = load_model(CASE)
    planes, speeds = ["9", "25"], [300.0, 450.0]
    probes = [p.name for p in model.probes]
    A = model_influence(model, planes, speeds)
    U = np.array([0.01 * np.exp(0.5j), 0.03 * np.exp(-2.0j)])
    R0 = A @ U
    T = 0.02
    trials = [{"plane": n, "mr_kg_m": T, "phase_deg": 0.0,
               "readings": _readings(R0 + A[:, :, k] * T, speeds, probes)}
              for k, n in enumerate(planes)]
    f = tmp_path / "m.yaml"
    f.write_text(yaml.safe_dump({"initial": _readings(R0, speeds, probes), "trials": trials}))
    assert main(["balance", CASE, "--planes", "9,25", "--measured", str(f), "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    for method in ("model", "influence_coefficients"):
        got = out[method]["planes"]
        for k, g in enumerate(got):
            w = g["mr_kg_m"] * np.exp(1j * np.radians(g["angle_deg"]))
            assert w == pytest.approx(-U[k], rel=1e-5)
    f.write_text(yaml.safe_dump({"initial": _readings(R0, speeds, probes)[:-1]}))
    assert main(["balance", CASE, "--planes", "9,25", "--measured", str(f)]) == 2
    assert "no reading of probe n8_y at 450 rad/s" in capsys.readouterr().err
    assert main(["balance", CASE, "--planes", "9,99", "--measured", str(f)]) == 2
    assert "node 99" in capsys.readouterr().err


def test_estimate_verb_on_a_bag(tmp_path, capsys):
    """A recorded 1x of an unbalance the estimator is not told, with noise, written as a bag
    of ProbeBlock messages: the printed interval holds the truth."""
    pytest.importorskip("rclpy")
    from rclpy.serialization import serialize_message
    from rotor_twin.io.bag_writer import BagWriter

    from rotor_twin_msgs.msg import ProbeBlock

    model = load_model(CASE)
    planes, speeds = ["8", "24"], [300.0, 450.0]
    truth = np.array([6e-3 * np.exp(1j * 0.7), 3.5e-2 * np.exp(-1j * 1.9)])
    A = model_influence(model, planes, speeds)
    fs, block = 4000.0, 200
    rng = np.random.default_rng(11)
    t_all, w_all, th_all, x_all = [], [], [], []
    t0, th0 = 0.0, 0.0
    for s, w in enumerate(speeds):
        t = t0 + np.arange(int(2.0 * fs)) / fs
        th = th0 + w * (t - t0)
        x = np.real((A[s] @ truth)[:, None] * np.exp(1j * th)[None, :])
        x += 4e-7 * rng.standard_normal(x.shape)
        t_all.append(t)
        w_all.append(np.full(len(t), w))
        th_all.append(th)
        x_all.append(x)
        t0, th0 = t[-1] + 1 / fs, th[-1] + w / fs
    t, w, th, x = (np.concatenate(t_all), np.concatenate(w_all), np.concatenate(th_all),
                   np.hstack(x_all))
    bag = tmp_path / "bag"
    with BagWriter(bag) as wr:
        wr.add_topic("/rotor/probes", "rotor_twin_msgs/msg/ProbeBlock",
                     [{"reliability": "reliable", "durability": "volatile"}])
        for b, k0 in enumerate(range(0, len(t), block)):
            sl = slice(k0, k0 + block)
            m = ProbeBlock()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(round(t[k0] * 1e9)), 10**9)
            m.sample_rate_hz = fs
            m.probe_names = [p.name for p in model.probes]
            m.samples_per_probe = len(t[sl])
            m.data = array("d", x[:, sl].ravel())
            m.speed_rad_s = array("d", w[sl])
            m.shaft_angle_rad = array("d", th[sl])
            m.sequence = b
            wr.write("/rotor/probes", serialize_message(m), int(round(t[k0] * 1e9)) + 1)
    assert main(["estimate", str(bag), "--fault", "unbalance", "--case", CASE,
                 "--planes", "8,24", "--json"]) == 0
    import json

    est = json.loads(capsys.readouterr().out)
    assert est["speeds_rad_s"] == pytest.approx(speeds)
    for k, n in enumerate(planes):
        p = est["parameters"][f"mr_kg_m@{n}"]
        assert p["low_95"] <= abs(truth[k]) <= p["high_95"], (n, p, abs(truth[k]))
    assert main(["estimate", str(tmp_path / "nobag"), "--fault", "rub"]) == 2
