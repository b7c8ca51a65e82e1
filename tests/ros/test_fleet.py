"""Two twins in one ROS graph, each in its own namespace: nothing crosses.

Two ``rotor-twin launch --namespace`` processes share the test's ROS domain (one graph,
loopback): ``m1`` runs up to 450 rad/s and gets the rotor file's rub injected, ``m2``
stays healthy at 300 rad/s. Each bag must hold its own twin alone: its probes (machine,
speeds, an unbroken sequence), its predictions (the speeds it was commanded), its fault
reports (the rub only in m1) and, of the global /diagnostics, only its machine's
statuses.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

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


@pytest.mark.timeout(900)  # two node sets at once on a shared 2-core machine
def test_two_namespaced_twins_in_one_graph_keep_to_themselves(tmp_path, recorder_domain):
    from rotor_twin.io.bag_reader import open_bag

    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    procs = {}
    for ns, text in SCENARIOS.items():
        sc = tmp_path / f"{ns}.yaml"
        sc.write_text(text)
        procs[ns] = subprocess.Popen(
            [sys.executable, "-m", "rotor_twin.cli.main", "launch", str(CONFIG),
             "--namespace", ns, "--scenario", str(sc), "--output", str(tmp_path / ns)],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = {}
    for ns, p in procs.items():
        out[ns], _ = p.communicate(timeout=840)
        assert p.returncode == 0, f"{ns}:\n{out[ns]}"

    for ns in SCENARIOS:
        with open_bag(tmp_path / ns / "bag") as bag:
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
        # /diagnostics is global; the bag keeps this machine's statuses only
        ids = {st.hardware_id for d in diags for st in d.status}
        assert ids == {ns}, ids
        # the launcher's own summary: its predictions only
        assert f"predictions: {len(COMMANDED[ns])}" in out[ns], out[ns]
        # the analysis loader reads a namespaced twin's bag like the default one: every
        # topic known, its speed commands (SpeedCommand) and probes
        from rotor_twin.analysis.recording import load_recording

        rec = load_recording(tmp_path / ns / "bag")
        assert rec.unknown_topics == [], rec.unknown_topics
        assert {w for _, w in rec.speed_commands} == COMMANDED[ns]
        assert rec.probes is not None and rec.probes.blocks == len(blocks)
