"""The linear subcommands of ``rotor-twin`` and their handling of bad rotor files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from rotor_twin.cli.main import main
from rotor_twin.io.rotor_file import load_model

CONFIG = Path(__file__).resolve().parents[2] / "config"
TWO_SPAN = str(CONFIG / "two_span.yaml")
DUAL = str(CONFIG / "dual_rotor.yaml")


def small_rotor() -> dict:
    return {
        "materials": {"steel": {"youngs_modulus_pa": 2.0e11, "density_kg_m3": 7850}},
        "shafts": [{"material": "steel", "segments": [
            {"length_m": 0.3, "od_m": 0.05}, {"length_m": 0.3, "od_m": 0.05}]}],
        "disks": [{"node": 2, "mass_kg": 5.0, "polar_kg_m2": 0.02, "diametral_kg_m2": 0.01}],
        "bearings": [{"node": 1, "kxx": 1e8, "kyy": 1e8}, {"node": 3, "kxx": 1e8, "kyy": 1e8}],
        "unbalances": [{"node": 2, "mr_kg_m": 1e-4}],
    }


def write(tmp_path: Path, data, name="rotor.yaml") -> str:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return str(p)


def test_modes_json(capsys):
    assert main(["modes", TWO_SPAN, "--speed", "450", "--count", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["speed"] == 450.0
    assert len(out["modes"]) == 4
    m = out["modes"][1]
    assert m["whirl"] == "forward"
    assert m["frequency_hz"] == pytest.approx(m["frequency_rad_s"] / (2 * np.pi))
    assert m["undamped_frequency_rad_s"] == pytest.approx(430.20, abs=0.01)
    assert {"damping_ratio", "log_decrement", "damped_frequency_rad_s"} <= set(m)


def test_modes_table_and_rpm(capsys):
    assert main(["modes", DUAL, "--rpm", "955", "--count", "3"]) == 0
    out = capsys.readouterr().out
    assert "rad/s" in out and ("forward" in out or "backward" in out)
    assert len([ln for ln in out.splitlines() if ln.strip()[:1].isdigit()]) == 3


def test_campbell_json_and_plot(tmp_path, capsys):
    js, png = tmp_path / "c.json", tmp_path / "c.png"
    assert main(["campbell", TWO_SPAN, "--speeds", "0:1000:6", "--count", "4",
                 "--json", str(js), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "430.15" in out and "522.54" in out
    data = json.loads(js.read_text())
    assert [round(c["speed_rad_s"], 2) for c in data["critical_speeds"]
            if c["whirl"] == "forward"] == [430.15, 522.54]
    assert png.stat().st_size > 1000


def test_unbalance_json_dual_rotor(capsys):
    assert main(["unbalance", DUAL, "--speeds", "0:400:81", "--nodes", "4,12", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["nodes"]) == {"4", "12"}
    node = out["nodes"]["12"]
    assert set(node["rotors"]) == {"inner", "outer"}
    comb = np.array(node["combined_major_m"])
    parts = sum(np.array(node["rotors"][r]["major_m"]) for r in ("inner", "outer"))
    np.testing.assert_allclose(comb, parts)


def test_unbalance_summary_and_plot(tmp_path, capsys):
    png = tmp_path / "b.png"
    assert main(["unbalance", TWO_SPAN, "--speeds", "400:500:101", "--nodes", "24",
                 "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "1.1641e-04 m" in out and "448.3" in out
    assert png.stat().st_size > 1000


def test_export_npz(tmp_path, capsys):
    out = tmp_path / "m.npz"
    assert main(["export", DUAL, "--out", str(out)]) == 0
    z = np.load(out)
    model = load_model(DUAL)
    n = model.n_dof
    assert z["M"].shape == (n, n) and z["G"].shape == (2, n, n)
    np.testing.assert_array_equal(z["K"], model.K)
    np.testing.assert_array_equal(z["speed_ratios"], [1.0, 1.4])
    assert z["dofs"][0] == "1:x" and z["dofs"][4 * 10 + 3] == "11:ry"
    # unbalance rows use user node numbers; the outer rotor's at node 11 is rotor 1
    np.testing.assert_allclose(z["unbalance"], [[4, 0.02, 0.0, 0], [11, 0.05, 0.0, 1]])
    assert np.allclose(z["G"][1], -z["G"][1].T)


def test_linear_writes_plots_and_summary(tmp_path, capsys):
    assert main(["linear", "--out", str(tmp_path / "linear")]) == 0
    out = capsys.readouterr().out
    assert "429.04" in out and "430.15" in out
    for f in ("campbell.png", "unbalance_bode.png", "mode_shapes.png", "summary.json"):
        assert (tmp_path / "linear" / f).stat().st_size > 100
    s = json.loads((tmp_path / "linear" / "summary.json").read_text())
    assert s["unbalance_peaks"]["24"][0]["speed_rad_s"] == pytest.approx(448.3, abs=0.1)


def test_default_case_lookup(tmp_path, monkeypatch):
    from rotor_twin.paths import config_dir, default_case

    assert default_case().name == "two_span.yaml"
    assert default_case("dual_rotor").is_file()
    (tmp_path / "two_span.yaml").write_text("x: 1\n")
    monkeypatch.setenv("ROTOR_TWIN_CONFIG", str(tmp_path))
    assert config_dir() == tmp_path


def _mutate(path_keys, value):
    data = small_rotor()
    d = data
    for k in path_keys[:-1]:
        d = d[k]
    d[path_keys[-1]] = value
    return data


BAD = [
    ("negative_length", _mutate(["shafts", 0, "segments", 0, "length_m"], -0.3),
     "shafts[0].segments[0].length_m", "must be > 0"),
    ("id_ge_od", _mutate(["shafts", 0, "segments", 1, "id_m"], 0.05),
     "shafts[0].segments[1].id_m", "inner diameter"),
    ("bearing_node", _mutate(["bearings", 1, "node"], 7),
     "bearings[1].node", "node 7 does not exist"),
    # one bearing holds no rotor (a rotor without any bearing is free-free: modes only)
    ("floating", _mutate(["bearings"], [{"node": 1, "kxx": 1e8, "kyy": 1e8}]), "bearings",
     "not held"),
    ("unknown_key", _mutate(["disks", 0, "colour"], "red"), "disks[0]", "unknown key 'colour'"),
    ("not_yaml", "shafts: [1, 2\nbearings: {", "line", "not valid YAML"),
]


@pytest.mark.parametrize("cmd", ["modes", "campbell", "unbalance", "export"])
@pytest.mark.parametrize("name,data,entry,problem", BAD, ids=[b[0] for b in BAD])
def test_bad_rotor_files_are_refused_in_one_line(tmp_path, capsys, cmd, name, data, entry,
                                                 problem):
    path = write(tmp_path, data, f"{name}.yaml")
    extra = {"modes": [], "campbell": ["--speeds", "0:100:3"],
             "unbalance": ["--speeds", "0:100:3"], "export": ["--out", str(tmp_path / "x.npz")]}
    assert main([cmd, path, *extra[cmd]]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert path in err and entry in err and problem in err


def test_good_small_rotor_runs(tmp_path, capsys):
    path = write(tmp_path, small_rotor())
    assert main(["unbalance", path, "--speeds", "0:1000:11", "--json"]) == 0
    assert main(["modes", path, "--count", "2", "--json"]) == 0


@pytest.mark.parametrize("args,msg", [
    (["modes", TWO_SPAN, "--speed", "-5"], "speed must be >= 0"),
    (["campbell", TWO_SPAN, "--speeds", "0:100"], "A:B:N"),
    (["unbalance", TWO_SPAN, "--speeds", "0:100:5", "--nodes", "99"], "node 99"),
    (["modes", "nowhere.yaml"], "nowhere.yaml"),
    (["campbell", TWO_SPAN, "--speeds", "0:5000:3"], "max_rad_s"),
])
def test_bad_arguments(capsys, args, msg):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert msg in err and len(err.strip().splitlines()) == 1
