"""``rotor-twin static`` and ``rotor-twin critical-map``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rotor_twin.cli.main import main

CONFIG = Path(__file__).resolve().parents[2] / "config"
TWO_SPAN = str(CONFIG / "two_span.yaml")
FILM = str(CONFIG / "two_span_fluid_film.yaml")


def test_static_table_json_and_plot(tmp_path, capsys):
    assert main(["static", TWO_SPAN]) == 0
    out = capsys.readouterr().out
    assert "right_outboard" in out and "weight 39346.5 N" in out
    assert main(["static", TWO_SPAN, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    total = sum(r["fy_n"] for r in d["reactions"].values())
    assert total == pytest.approx(39346.495, rel=1e-6)  # the reactions carry the weight
    png = tmp_path / "s.png"
    assert main(["static", TWO_SPAN, "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_static_free_free_is_refused(tmp_path, capsys):
    p = tmp_path / "free.yaml"
    p.write_text("materials: {s: {youngs_modulus_pa: 2e11, density_kg_m3: 7850}}\n"
                 "shafts: [{material: s, segments: [{length_m: 1, od_m: 0.1}]}]\n")
    assert main(["static", str(p)]) == 2
    assert "free-free rotor" in capsys.readouterr().err
    assert main(["modes", str(p), "--count", "2"]) == 0


def test_critical_map(tmp_path, capsys):
    png, js = tmp_path / "m.png", tmp_path / "m.json"
    assert main(["critical-map", TWO_SPAN, "--stiffness", "1e6:1e11:21", "--count", "3",
                 "--plot", str(png), "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert "crossing" in out or "cross" in out
    d = json.loads(js.read_text())
    assert len(d["stiffness_n_m"]) == 21 and len(d["forward_critical_speeds_rad_s"][0]) == 3
    assert png.stat().st_size > 10_000
    assert main(["critical-map", TWO_SPAN, "--stiffness", "5:1"]) == 2
    assert main(["critical-map", TWO_SPAN, "--bearings", "nope"]) == 2


def test_fluid_film_case(capsys):
    assert main(["static", FILM]) == 0
    assert main(["campbell", FILM, "--speeds", "100:1000:10", "--count", "4"]) == 0
    out = capsys.readouterr().out
    assert "critical speeds" in out
    assert main(["campbell", FILM, "--speeds", "0:1000:10"]) == 2
    assert "outside its coefficient table" in capsys.readouterr().err
