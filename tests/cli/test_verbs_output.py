"""Issue 13's output convention, verb by verb, run from a folder outside the repository.

Each verb: a short human summary on stdout naming what was computed and its key figures,
the files written listed with their full paths under ``wrote:``, the files themselves in
the folder the user stands in (relative paths), no JSON on stdout unless ``--json -``,
and nothing created that was not asked for.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rotor_twin.cli.main import build_parser, main

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "config"
TWO_SPAN = str(CONFIG / "two_span.yaml")
DUAL = str(CONFIG / "dual_rotor.yaml")
sys.path.insert(0, str(REPO / "tests"))


@pytest.fixture
def outside(tmp_path, monkeypatch) -> Path:
    """A working folder outside the repository, made the current one."""
    here = tmp_path / "user"
    here.mkdir()
    assert REPO not in here.resolve().parents
    monkeypatch.chdir(here)
    return here


def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def wrote(out: str) -> dict[Path, str]:
    """The ``wrote:`` block of a summary: full path -> what."""
    lines = out.splitlines()
    assert "wrote:" in lines, out
    block = lines[lines.index("wrote:") + 1:]
    files = {}
    for ln in block:
        path, _, what = ln.strip().partition("  ")
        files[Path(path)] = what.strip()
    return files


def check_files(out: str, here: Path, names: list[str]) -> None:
    """Every named file written in ``here``, listed with its full path, and no others."""
    files = wrote(out)
    for n in names:
        p = here / n
        assert p.exists() and p.stat().st_size > 0, (p, out)
        assert p in files, (p, files)
        assert p.is_absolute()
    assert set(files) == {here / n for n in names}, files


def no_json(out: str) -> None:
    assert not out.lstrip().startswith(("{", "[")), out[:200]


def test_help_lists_every_verb(capsys):
    verbs = set(build_parser()._subparsers._group_actions[0].choices)
    assert {"simulate", "steady", "sweep", "campbell", "modes", "unbalance", "launch",
            "replay", "analyze", "reindex", "export", "linear", "demo"} <= verbs
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for v in verbs:
        assert f"    {v}" in out, v


def test_a_verbs_mistake_shows_that_verbs_usage(capsys, outside):
    with pytest.raises(SystemExit) as exc:
        main(["steady", TWO_SPAN, "--sped", "450"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "usage: rotor-twin steady" in err
    assert "--sped" in err and "--speed" in err  # with the near match named


def test_plot_into_a_missing_folder_is_refused_and_nothing_created(capsys, outside):
    rc, out, err = run(capsys, "campbell", TWO_SPAN, "--speeds", "0:100:3",
                       "--plot", "no_such_dir/c.png")
    assert rc == 2
    assert "no_such_dir" in err and "does not exist" in err
    assert list(outside.iterdir()) == []


def test_modes(capsys, outside):
    rc, out, err = run(capsys, "modes", TWO_SPAN, "--speed", "450", "--count", "4",
                       "--plot", "modes.png")
    assert rc == 0
    assert out.startswith("damped complex modes of two_span")
    assert "430.2" in out  # the first forward mode at 450 rad/s (test_cli_linear)
    check_files(out, outside, ["modes.png"])
    no_json(out)


def test_campbell(capsys, outside):
    rc, out, err = run(capsys, "campbell", TWO_SPAN, "--speeds", "0:1000:6", "--count", "4",
                       "--plot", "c.png", "--json", "c.json")
    assert rc == 0
    assert out.startswith("Campbell diagram of")
    assert "critical speeds:" in out and "430.15" in out
    check_files(out, outside, ["c.png", "c.json"])
    assert json.loads((outside / "c.json").read_text())["critical_speeds"]
    no_json(out)


def test_unbalance(capsys, outside):
    rc, out, err = run(capsys, "unbalance", TWO_SPAN, "--speeds", "0:1000:101",
                       "--nodes", "24,8", "--plot", "bode.png")
    assert rc == 0
    assert out.startswith("unbalance response of") and "nodes 24, 8" in out
    check_files(out, outside, ["bode.png"])
    no_json(out)


def test_export(capsys, outside):
    rc, out, err = run(capsys, "export", TWO_SPAN, "--out", "m.npz")
    assert rc == 0
    assert out.startswith("exported") and "DOF" in out
    check_files(out, outside, ["m.npz"])
    assert {"M", "K"} <= set(np.load(outside / "m.npz").files)


def test_linear_creates_the_folder_it_was_asked_for(capsys, outside):
    rc, out, err = run(capsys, "linear", "--out", "lin/two_span")
    assert rc == 0
    assert out.startswith("linear analyses of")
    assert "critical speeds" in out
    check_files(out, outside, [f"lin/two_span/{n}" for n in
                               ("campbell.png", "unbalance_bode.png", "mode_shapes.png",
                                "summary.json")])


def test_steady_readme_line_prints_a_summary_not_json(capsys, outside):
    rc, out, err = run(capsys, "steady", DUAL, "--speed", "100", "--fault", "partial_rub",
                       "--nodes", "4,12")
    assert rc == 0
    no_json(out)
    lines = out.splitlines()
    assert len(lines) <= 8, out
    assert lines[0].startswith("harmonic-balance steady state of")
    assert "converged in" in out
    assert any(ln.strip().startswith("node 4:") for ln in lines)
    assert any(ln.strip().startswith("node 12:") for ln in lines)
    assert "wrote:" not in out and list(outside.iterdir()) == []
    # --json -: the JSON alone on stdout, the summary on stderr
    rc, out, err = run(capsys, "steady", DUAL, "--speed", "100", "--fault", "partial_rub",
                       "--nodes", "4,12", "--json", "-")
    assert rc == 0
    data = json.loads(out)
    assert set(data["nodes"]) == {"4", "12"}
    assert "harmonic-balance steady state of" in err


def test_simulate(capsys, outside):
    rc, out, err = run(capsys, "simulate", TWO_SPAN, "--speed", "450", "--duration", "0.2",
                       "--nodes", "24", "--no-progress", "--json", "sim.json",
                       "--plot", "sim.png")
    assert rc == 0
    assert out.startswith("Newmark time response of")
    assert "node 24: max radius" in out and "steady state" in out
    check_files(out, outside, ["sim.json", "sim.png"])
    no_json(out)


def test_simulate_of_a_ramp_does_not_call_its_end_steady(capsys, outside):
    rc, out, err = run(capsys, "simulate", TWO_SPAN, "--speed", "100", "--ramp-to", "600",
                       "--ramp-rate", "2000", "--duration", "0.2", "--no-progress")
    assert rc == 0
    assert "not steady (speed still changing)" in out
    assert list(outside.iterdir()) == []


def test_sweep(capsys, outside):
    rc, out, err = run(capsys, "sweep", TWO_SPAN, "--from", "400", "--to", "440",
                       "--method", "run-up", "--points", "5", "--fault", "rub",
                       "--no-stability", "--no-progress", "--plot", "sweep.png")
    assert rc == 0
    assert out.startswith("amplitude-speed curve of")
    assert "of 5 speeds converged" in out
    check_files(out, outside, ["sweep.png"])
    no_json(out)


def _twin_bag(here: Path) -> Path:
    from synthetic_bags import probe_blocks, write_bag

    msgs, _ = probe_blocks(duration_s=2.0, speed0=150.0, speed1=250.0)
    write_bag(here / "bag", msgs)
    return here / "bag"


def test_analyze(capsys, outside):
    _twin_bag(outside)
    rc, out, err = run(capsys, "analyze", "bag", "--out", "report")
    assert rc == 0
    assert out.startswith("report of")
    assert "verdict: no fault flagged" in out
    files = wrote(out)
    assert outside / "report" / "index.html" in files
    assert all(p.parent == outside / "report" and p.exists() for p in files)
    assert "Warning" not in err and "nan" not in out.lower()


def test_reindex(capsys, outside):
    bag = _twin_bag(outside)
    rc, out, err = run(capsys, "reindex", "bag")
    assert rc == 0
    assert out.startswith(f"bag {bag}")
    no_json(out)


def test_replay(capsys, outside):
    from rotor_twin.io.bag_reader import open_bag

    _twin_bag(outside)
    with open_bag(outside / "bag") as bag:
        n = sum(t.message_count for t in bag.topics().values())
    rc, out, err = run(capsys, "replay", "bag", "--rate", "50",
                       "--wait-for-subscribers", "0")
    assert rc == 0
    assert out.startswith(f"replayed {n} messages") and str(outside / "bag") in out
    assert list(outside.iterdir()) == [outside / "bag"]


def test_twin_runs_commands_where_the_user_stands(outside):
    """``./twin VERB`` from another folder: relative paths are the caller's."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("TWIN_")}
    p = subprocess.run([str(REPO / "twin"), "export", TWO_SPAN, "--out", "here.npz"],
                       cwd=outside, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert (outside / "here.npz").exists()
    assert str(outside / "here.npz") in p.stdout
    assert not (REPO / "here.npz").exists()


def test_launch(capsys, outside):
    """``launch`` from another folder: the run directory it was told lands there, and the
    summary is headed ``launch:`` (not the demo's ``twin run:``)."""
    rc, out, err = run(capsys, "launch", "--duration", "0.2", "--output", "run1")
    assert rc == 0, err
    assert out.startswith("launch: ")
    assert "s start-up" in out.splitlines()[0] or "s wall" in out.splitlines()[0]
    mcap = [ln.split("MCAP: ", 1)[1].split()[0] for ln in out.splitlines()
            if ln.startswith("MCAP: ")]
    assert mcap and all(Path(m).is_relative_to(outside / "run1") for m in mcap), out
    assert all(Path(m).exists() for m in mcap)


def test_demo_summary_is_the_twin_run():
    """``demo`` (= ``./twin run``) heads its summary ``twin run:``; ``launch`` ``launch:``;
    with the start-up measured apart, the wall time is the run's alone."""
    from rotor_twin.cli.cmd_launch import _summary
    from rotor_twin.nodes.launch import LaunchResult

    r = LaunchResult(bag_dir=Path("/x"), sim_time_s=25.0, wall_time_s=30.0)
    assert _summary(r, "demo").startswith("twin run: 25.00 s simulated")
    assert _summary(r, "launch").startswith("launch: 25.00 s simulated")
    r.startup_s = 12.0
    assert _summary(r, "demo").splitlines()[0] == (
        "twin run: 25.00 s simulated in 18.0 s wall after a 12.0 s start-up")


def test_missing_scenario_file_is_named_as_such(capsys, outside):
    rc, out, err = run(capsys, "launch", "--scenario", "no_such_scenario.yaml")
    assert rc == 2
    assert "scenario file 'no_such_scenario.yaml' not found" in err
    for folder in err.split("looked in: ", 1)[1].rstrip(")\n").split(", "):
        assert Path(folder).is_dir(), folder
    assert list(outside.iterdir()) == []


def test_static(capsys, outside):
    rc, out, err = run(capsys, "static", TWO_SPAN, "--plot")
    assert rc == 0
    assert out.startswith("static analysis of two_span") and "weight 39346.5 N" in out
    check_files(out, outside, ["two_span_static.png"])
    no_json(out)


def test_critical_map(capsys, outside):
    rc, out, err = run(capsys, "critical-map", TWO_SPAN, "--stiffness", "1e6:1e11:11",
                       "--count", "2", "--plot", "map.png", "--json", "map.json")
    assert rc == 0
    assert out.startswith("critical speed map of two_span: 11 stiffnesses")
    check_files(out, outside, ["map.png", "map.json"])
    no_json(out)
