"""``rotor-twin simulate`` end to end (small runs)."""

import json
from pathlib import Path

from rotor_twin.cli.main import main

CASE = str(Path(__file__).resolve().parents[2] / "config" / "two_span.yaml")


def test_simulate_json_and_plot(tmp_path, capsys):
    out, png = tmp_path / "r.json", tmp_path / "r.png"
    rc = main(["simulate", CASE, "--speed", "450", "--duration", "0.3", "--modes", "10",
               "--fault", "rub", "--nodes", "24", "--json", str(out), "--plot", str(png),
               "--no-progress"])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["speed"] == 450.0 and d["method"] == "newmark_cms10"
    node = d["nodes"]["24"]
    assert 8.0e-5 < node["max_radius"] < 1.2e-4  # rubbing: orbit near the 80 µm clearance
    top = node["spectrum"][0]
    assert abs(top["frequency_rad_s"] - 450.0) < 1.0
    assert abs(top["x_amplitude"] - node["max_radius"]) < 0.05 * node["max_radius"]
    assert png.stat().st_size > 10_000


def test_user_mistakes_are_one_line(capsys):
    assert main(["simulate", CASE, "--speed", "450", "--fault", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert "no fault 'nope'" in err and "\n" not in err
    assert main(["simulate", CASE, "--speed", "450", "--ramp-to", "600"]) == 2
    assert "--ramp-rate" in capsys.readouterr().err


def test_convergence_failure_is_one_line(capsys, monkeypatch):
    import rotor_twin.solvers.time_response as tr

    real = tr.NewmarkIntegrator

    def failing(*a, **kw):
        return real(*a, **{**kw, "max_iter": 1})

    monkeypatch.setattr(tr, "NewmarkIntegrator", failing)
    rc = main(["simulate", CASE, "--speed", "450", "--duration", "0.2", "--modes", "5",
               "--fault", "rub", "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "did not converge" in err and "t = " in err and "\n" not in err
