"""Several twins in one ROS graph, each in its own namespace: nothing crosses.

``rotor-twin launch --fleet FLEET.yaml`` starts both from one command, in the test's ROS
domain (one graph, loopback): ``m1`` (the two-span rotor file) runs up to 450 rad/s and
gets the rotor file's rub injected, ``m2`` (a rotor file of its own: the same rotor with
probes of other names and half the unbalance) stays healthy at 300 rad/s. Each bag must
hold its own twin alone: its probes (machine, probe names of its rotor file, speeds, an
unbroken sequence), its predictions (the speeds it was commanded), its fault reports (the
rub only in m1) and, of the global /diagnostics, only its machine's statuses. A second
fleet loses one machine's integrator mid-run: the failure is reported by name and the
other machine is stopped with its bag closed complete.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_launcher import _gone, _wait

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"

SCENARIOS = {
    "m1": """\
name: m1_rub
mode: fast
initial_speed_rad_s: 420.0
steps:
  - {at_s: 0.3, set_speed: {target_rad_s: 450.0, ramp_rad_s2: 100.0}}
  - {at_s: 2.0, fault: {name: rub, action: inject}}
  - {at_s: 4.5, stop: true}
""",
    "m2": """\
name: m2_healthy
mode: fast
initial_speed_rad_s: 300.0
steps:
  - {at_s: 4.5, stop: true}
""",
}
COMMANDED = {"m1": {420.0, 450.0}, "m2": {300.0}}
M1_PROBES = ["n24_x", "n24_y", "n8_x", "n8_y"]


def _m2_rotor(tmp_path: Path) -> tuple[Path, list[str]]:
    """The two-span rotor as another machine: probes renamed, unbalance halved."""
    data = yaml.safe_load((ROOT / "config" / "two_span.yaml").read_text())
    data["name"] = "two_span_m2"
    for p in data["probes"]:
        p["name"] = "m2_" + p["name"]
    for u in data["unbalances"]:
        u["mr_kg_m"] *= 0.5
    path = tmp_path / "rotor_m2.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path, [p["name"] for p in data["probes"]]


def _sections(summary: str) -> dict[str, str]:
    """The fleet summary's per-machine sections ("== m1 (/m1) ==" ... )."""
    parts = re.split(r"^== (\S+) \(/\S+\) ==$", summary, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2], strict=True))


def _fleet_cmd(fleet: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "rotor_twin.cli.main", "launch", "--fleet", str(fleet),
            "--output", str(out)]


@pytest.mark.timeout(900)  # two node sets at once on a shared 2-core machine
def test_a_fleet_of_two_namespaced_twins_in_one_graph_keep_to_themselves(tmp_path,
                                                                      recorder_domain,
                                                                      two_span):
    from rotor_twin.analysis.unbalance import unbalance_response
    from rotor_twin.io.bag_reader import open_bag

    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    rotor_m2, m2_probes = _m2_rotor(tmp_path)
    machines = []
    for ns, text in SCENARIOS.items():
        (tmp_path / f"{ns}.yaml").write_text(text)
        machines.append({"namespace": ns, "scenario": f"{ns}.yaml",
                         "rotor_file": "two_span.yaml" if ns == "m1" else str(rotor_m2)})
    fleet = tmp_path / "fleet.yaml"  # scenarios beside it, the rotor files found as usual
    fleet.write_text(yaml.safe_dump({"params": str(CONFIG), "machines": machines}))
    p = subprocess.run(_fleet_cmd(fleet, tmp_path / "fleet"), env=env, capture_output=True,
                       text=True, timeout=840)
    assert p.returncode == 0, f"{p.stdout}\n{p.stderr}"
    out = _sections(p.stdout)
    assert set(out) == {"m1", "m2"}, p.stdout
    probe_names = {"m1": M1_PROBES, "m2": m2_probes}

    for ns in SCENARIOS:
        with open_bag(tmp_path / "fleet" / ns / "bag") as bag:
            topics = set(bag.topics())
            assert topics == {f"/{ns}/{t}" for t in ("probes", "prediction", "speed_command",
                                                     "fault_reports")} | {"/diagnostics"} \
                or topics == {f"/{ns}/{t}" for t in ("probes", "prediction", "speed_command")
                              } | {"/diagnostics"}, topics
            blocks = [bag.decode(r) for r in bag.records([f"/{ns}/probes"])]
            preds = [bag.decode(r) for r in bag.records([f"/{ns}/prediction"])]
            cmds = [bag.decode(r) for r in bag.records([f"/{ns}/speed_command"])]
            reports = [bag.decode(r) for r in bag.records([f"/{ns}/fault_reports"])] \
                if f"/{ns}/fault_reports" in topics else []
            diags = [bag.decode(r) for r in bag.records(["/diagnostics"])]
        # probes: this machine's, unbroken, at its own commanded speeds
        assert blocks and {b.machine for b in blocks} == {ns}
        assert {tuple(b.probe_names) for b in blocks} == {tuple(probe_names[ns])}
        assert [b.sequence for b in blocks] == list(range(len(blocks)))
        assert {b.target_speed_rad_s for b in blocks} == COMMANDED[ns]
        assert f"integrator published {len(blocks)} probe blocks" in out[ns], out[ns]
        final = np.asarray(blocks[-1].speed_rad_s)
        assert np.allclose(final, max(COMMANDED[ns]) if ns == "m1" else 300.0)
        # predictions and speed commands: its own speeds, from its own launcher
        assert {p.machine for p in preds} == {ns}
        assert {round(p.speeds_rad_s[0], 6) for p in preds} == COMMANDED[ns]
        assert {c.machine for c in cmds} == {ns}
        assert {c.target_rad_s for c in cmds} == COMMANDED[ns]
        assert all(c.source.startswith(f"/{ns}/") for c in cmds), [c.source for c in cmds]
        # fault reports: the rub in m1 only, located at a plane frame
        assert {r.machine for r in reports} <= {ns}
        raised = {(r.kind, r.header.frame_id) for r in reports if r.active}
        if ns == "m1":
            assert ("rub", "node_24") in raised, raised
        else:
            assert raised == set(), raised
            # m2's steady_state predicts m2's rotor: healthy, hence linear, so its 1x is
            # half the two-span rotor's direct unbalance response at 300 rad/s
            linear = unbalance_response(two_span, np.array([300.0]))
            pred = preds[-1]
            k = list(pred.harmonic_indices).index(1)
            assert [h.probe_name for h in pred.probes] == probe_names[ns]
            for h, name in zip(pred.probes, M1_PROBES, strict=True):
                ratio = abs(complex(h.real[k], h.imag[k])) / abs(linear.probe(name)[0])
                assert ratio == pytest.approx(0.5, rel=0.02), (name, ratio)
        # /diagnostics is global; the bag keeps this machine's statuses only
        ids = {st.hardware_id for d in diags for st in d.status}
        assert ids == {ns}, ids
        # the launcher's own summary: its predictions only
        assert f"predictions: {len(COMMANDED[ns])}" in out[ns], out[ns]
        # the analysis loader reads a namespaced twin's bag like the default one: every
        # topic known, its speed commands (SpeedCommand) and probes
        from rotor_twin.analysis.recording import load_recording

        rec = load_recording(tmp_path / "fleet" / ns / "bag")
        assert rec.unknown_topics == [], rec.unknown_topics
        assert {w for _, w in rec.speed_commands} == COMMANDED[ns]
        assert rec.probes is not None and rec.probes.blocks == len(blocks)


@pytest.mark.timeout(900)
def test_a_fleet_machine_that_dies_is_named_and_the_others_stop_cleanly(tmp_path,
                                                                        recorder_domain):
    """SIGKILL of one machine's integrator: the fleet names the machine and the node, the
    other machine's node set is stopped in order (every node "stopped", none left
    running) and its bag is closed complete with every block."""
    from rotor_twin.io.bag_reader import open_bag
    from rotor_twin.nodes import status

    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    fleet = tmp_path / "fleet.yaml"
    fleet.write_text(yaml.safe_dump({
        "params": str(CONFIG), "mode": "fast", "duration_s": 600.0,
        "machines": [{"namespace": "m1"}, {"namespace": "m2"}]}))
    out = tmp_path / "fleet"
    logs = {ns: out / ns / "logs" for ns in ("m1", "m2")}
    nodes = ("integrator", "steady_state", "comparator", "recorder")

    def pids(ns: str) -> dict[str, int]:
        return {n: st.pid for n in nodes
                if (st := status.read_status(status.status_path(logs[ns], n))) is not None}

    err_path = tmp_path / "stderr.txt"
    with open(err_path, "w") as err:
        proc = subprocess.Popen(_fleet_cmd(fleet, out), env=env, stdout=subprocess.PIPE,
                                stderr=err, text=True, start_new_session=True)
    try:
        def said(text: str) -> bool:
            return text in err_path.read_text()

        _wait(lambda: (said("m1: node set up") and said("m2: node set up"))
              or proc.poll() is not None, 600, "both node sets to come up")
        assert proc.poll() is None, err_path.read_text()
        mcap = out / "m1" / "bag" / "bag_0.mcap"
        _wait(lambda: mcap.exists() and mcap.stat().st_size > 200_000, 120,
              "m1's recorder to write blocks")
        survivors = pids("m1")
        assert len(survivors) == 4, survivors
        os.kill(pids("m2")["integrator"], signal.SIGKILL)
        stdout, _ = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for ns in ("m1", "m2"):  # nothing of this run may outlive the test
            for pid in pids(ns).values():
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
    err = err_path.read_text()
    assert proc.returncode == 1, (stdout, err)
    assert "rotor-twin launch: error: machine m2 failed (the others were stopped)" in err
    assert "m2 failed: node integrator was killed by SIGKILL" in err, err
    lines = {ln.split()[0]: ln for ln in stdout.splitlines()[1:3]}
    assert lines["m2"].split(None, 1)[1].startswith(
        "FAILED: node integrator was killed by SIGKILL"), stdout
    assert lines["m1"].split(None, 1)[1].startswith("stopped (m2 failed) at t = "), stdout
    assert "(truncated)" not in lines["m1"], stdout
    # m1: every node stopped on request and gone, its bag complete and unbroken
    for n, pid in survivors.items():
        st = status.read_status(status.status_path(logs["m1"], n))
        assert st.phase.startswith("stopped"), (n, st)
        assert _gone(pid), n
    with open_bag(out / "m1" / "bag") as bag:
        assert not bag.truncated
        seqs = [int(bag.decode(m).sequence) for m in bag.messages(["/m1/probes"])]
    assert len(seqs) > 50 and seqs == list(range(len(seqs)))
    text = (logs["m1"] / "integrator.log").read_text(errors="replace")
    assert "Traceback" not in text, text[-3000:]
