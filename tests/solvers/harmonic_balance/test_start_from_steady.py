"""``rotor-twin simulate --start-from-steady``: Newmark started on the harmonic-balance
orbit stays on it (no transient), which a start from rest does not."""

import json
from pathlib import Path

import pytest
from rotor_twin.cli.main import main as cli
from rotor_twin.io.rotor_file import load_model
from rotor_twin.solvers.harmonic_balance import steady_state

CASE = str(Path(__file__).resolve().parents[3] / "config" / "two_span.yaml")


def _run(tmp_path, *extra):
    out = tmp_path / "sim.json"
    rc = cli(["simulate", CASE, "--speed", "450", "--duration", "0.05", "--fault", "rub",
              "--nodes", "24", "--no-progress", "--json", str(out), *extra])
    assert rc == 0
    return json.loads(out.read_text())


def test_newmark_from_the_steady_state_stays_on_the_orbit(tmp_path):
    model = load_model(CASE)
    hb = steady_state(model, 450.0, faults=["rub"], harmonics=5, stability=False)
    r_hb = hb.max_radius(model.node_index(24))
    steady = _run(tmp_path, "--start-from-steady")
    rest = _run(tmp_path)
    assert steady["start"] == "steady_state" and rest["start"] == "rest"
    assert steady["nodes"]["24"]["max_radius"] == pytest.approx(r_hb, rel=5e-3)
    # from rest, 0.05 s (3.6 revolutions) is still transient
    assert abs(rest["nodes"]["24"]["max_radius"] / r_hb - 1) > 0.02


def test_start_from_steady_needs_a_fault(tmp_path, capsys):
    rc = cli(["simulate", CASE, "--speed", "450", "--duration", "0.01", "--start-from-steady",
              "--no-progress"])
    assert rc == 2
    assert "needs a fault" in capsys.readouterr().err
