"""``rotor-twin steady`` / ``sweep`` on the dual rotor: the default one-frequency set
(base ω1/5) and ``--torus`` both report the harmonics by their (l1, l2) on the rotor
speeds, and give the same steady state."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rotor_twin.cli.main import main

CONFIG = Path(__file__).resolve().parents[2] / "config"
DUAL = str(CONFIG / "dual_rotor.yaml")


def _steady(tmp_path, *extra) -> dict:
    out = tmp_path / f"steady{'_'.join(extra)}.json"
    rc = main(["steady", DUAL, "--speed", "100", "--fault", "partial_rub", "--nodes", "4",
               "--json", str(out), *extra])
    assert rc == 0
    return json.loads(out.read_text())


def test_steady_json_indices_in_both_modes(tmp_path, capsys):
    one, tor = _steady(tmp_path), _steady(tmp_path, "--torus")
    assert "1-D" in one["harmonic_set"] and "1-D" not in tor["harmonic_set"]
    assert len(one["harmonics"]) == len(tor["harmonics"]) == 25
    for d in (one, tor):
        for h in d["harmonics"]:
            l1, l2 = h["index"]  # on (ω1, ω2) = (100, 140) rad/s in both modes
            assert h["frequency_rad_s"] == pytest.approx(100.0 * l1 + 140.0 * l2, abs=1e-9)
    assert all(h["base_index"] == 5 * h["index"][0] + 7 * h["index"][1]
               for h in one["harmonics"])
    assert not any("base_index" in h for h in tor["harmonics"])
    idx_one = [tuple(h["index"]) for h in one["harmonics"]]
    idx_tor = [tuple(h["index"]) for h in tor["harmonics"]]
    assert set(idx_one) == set(idx_tor)
    # the same orbit and rotor lines at node 4, matched by (l1, l2)
    n1, n2 = one["nodes"]["4"], tor["nodes"]["4"]
    assert n1["max_radius"] == pytest.approx(n2["max_radius"], rel=2e-2)
    for line in ((1, 0), (0, 1)):
        a = complex(*n1["x"][idx_one.index(line)])
        b = complex(*n2["x"][idx_tor.index(line)])
        assert abs(a) == pytest.approx(abs(b), rel=2e-2)


def test_sweep_json_indices_and_run_up_in_both_modes(tmp_path, capsys):
    for extra in ([], ["--torus"]):
        out = tmp_path / "sweep.json"
        rc = main(["sweep", DUAL, "--from", "100", "--to", "101", "--points", "2",
                   "--no-stability", "--fault", "partial_rub", "--nodes", "4", "--json",
                   str(out), "--no-progress", *extra])
        assert rc == 0
        d = json.loads(out.read_text())
        assert d["method"] == "run-up"  # several rotor speeds, on one base or on the torus
        idx = np.array([h["index"] for h in d["harmonics"]])
        assert idx.shape == (25, 2) and {(1, 0), (0, 1), (-1, 1)} <= set(map(tuple, idx))
        if extra:
            assert not any("base_index" in h for h in d["harmonics"])
        else:
            assert [h["base_index"] for h in d["harmonics"]] == list(idx @ [5, 7])
        assert len(d["branches"][0]["points"][0]["x"]) == 25


def test_torus_flag_needs_several_rotor_speeds(capsys):
    rc = main(["steady", str(CONFIG / "two_span.yaml"), "--speed", "450", "--torus"])
    assert rc == 2
    assert "--torus needs several rotor speeds" in capsys.readouterr().err
