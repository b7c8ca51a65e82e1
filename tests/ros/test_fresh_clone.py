"""The README's main job as a new user meets it: a fresh clone (this checkout's HEAD), no
environment, an empty kernel cache, and ``./twin run`` typed once. It must set everything
up, run the default scenario to the end on the first try and print the fault reports the
scenario calls for.

Cost: a new .venv (pip installs the lock from its wheel cache / local wheels), the
interface package built with CMake, the kernels compiled from cold, the 25 s scenario;
several minutes on a loaded 2-core machine, so marked slow (``-m "not slow"`` skips it).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(3600)]

ROOT = Path(__file__).resolve().parents[2]
#: What the project itself puts into an environment (./twin, the venv, the test session):
#: a new user's shell has none of it.
PROJECT_ENV = ("VIRTUAL_ENV", "NUMBA_CACHE_DIR", "AMENT_PREFIX_PATH", "LD_LIBRARY_PATH",
               "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "PYTHONPATH", "PYTHONHOME", "MPLBACKEND",
               "TWIN_CALLER_CWD", "CMAKE_PREFIX_PATH", "PYTHONUNBUFFERED")
PROJECT_PREFIXES = ("ROS_", "FASTDDS_", "RMW_", "PYTEST_", "ROTOR_TWIN_", "COV_")
REPORT = re.compile(r"^\s+t =\s*([0-9.]+) s\s+(\S+)\s+at (.+?)\s+(RAISED|cleared)\s+onset")
DETECTOR = {"rub": "rub", "crack": "crack", "oil_film": "oil_whirl"}  # fault kind -> flag


def new_user_env(domain_id: int) -> dict[str, str]:
    """This machine's environment without anything the project set; loopback DDS on the
    test's own domain id (the only thing a test must add: isolation from other runs)."""
    env = {k: v for k, v in os.environ.items()
           if k not in PROJECT_ENV and not k.startswith(PROJECT_PREFIXES)}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if p and "/.venv/" not in p + "/")
    env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


def expected_reports(clone: Path) -> tuple[list[tuple[str, float, float]], float, float]:
    """From the clone's own files: for each fault the default scenario injects, (flag
    kind, injection time, time it is cleared or the run ends); the first injection time;
    the end time."""
    from rotor_twin.nodes.scenario import load_scenario

    sc = load_scenario(clone / "config" / "scenario_default.yaml")
    params = yaml.safe_load((clone / "config" / "twin.yaml").read_text())
    rotor = yaml.safe_load((clone / "config" /
                            params["/**/integrator"]["ros__parameters"]["rotor_file"]).read_text())
    kinds = {name: spec["kind"] for name, spec in rotor["faults"].items()}
    spans, open_at = [], {}
    for step in sc.steps:
        if step.action != "fault":
            continue
        name, act = step.args["name"], step.args["action"]
        if act == "inject":
            open_at[name] = step.at_s
        elif act == "clear" and name in open_at:
            spans.append((DETECTOR[kinds[name]], open_at.pop(name), step.at_s))
    spans += [(DETECTOR[kinds[n]], t, sc.end_s) for n, t in open_at.items()]
    first = min(t for _, t, _ in spans)
    return spans, first, sc.end_s


def test_fresh_clone_twin_run_reports_the_scenarios_faults(tmp_path, ros_domain_id):
    clone = tmp_path / "rotor_twin"
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True,
                   timeout=300)
    # an empty kernel cache: no venv (its cache lives there), no cache files in the tree
    assert not (clone / ".venv").exists()
    assert not [p for p in clone.rglob("*") if p.suffix in (".nbi", ".nbc")]

    t0 = time.monotonic()
    run = subprocess.run(["./twin", "run"], cwd=clone, env=new_user_env(ros_domain_id),
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         timeout=3300)
    wall = time.monotonic() - t0
    out = run.stdout
    print(f"fresh clone: ./twin run took {wall:.0f} s (set-up included)\n{out[-6000:]}")
    assert run.returncode == 0, out[-6000:]
    assert (clone / ".venv" / "numba_cache").is_dir()  # the kernels were compiled here

    reports = [(m[2], float(m[1]), m[4] == "RAISED", m[3])
               for m in map(REPORT.match, out.splitlines()) if m]
    spans, first_injection, end = expected_reports(clone)
    assert spans and reports, out[-6000:]
    # nothing a fault detector flags before the first fault is injected
    early = [r for r in reports if r[1] < first_injection and r[0] in DETECTOR.values()]
    assert not early, early
    for kind, t_on, t_off in spans:
        raised = [r for r in reports if r[0] == kind and r[2] and t_on < r[1] < t_off]
        assert raised, f"no {kind} raised between {t_on} s and {t_off} s: {reports}"
        if t_off < end:  # cleared after its clear, before the run ends
            cleared = [r for r in reports if r[0] == kind and not r[2] and t_off < r[1] <= end]
            assert cleared, f"{kind} not cleared after {t_off} s: {reports}"
    # every block the integrator published is in the bag
    published = int(re.search(r"integrator published (\d+) probe blocks", out)[1])
    recorded = int(re.search(r"/rotor/probes\s+(\d+) messages", out)[1])
    assert published == recorded > 0
    shutil.rmtree(clone, ignore_errors=True)  # a venv is large: do not leave it behind
