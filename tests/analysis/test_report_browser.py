"""The ``rotor-twin analyze`` page of a real twin run, opened in headless Chromium.

The default scenario (run-up, rub injected and cleared at 450 rad/s, coast-down, crack at
215 rad/s) is recorded by the twin's own node set (the session's shared run), analysed,
and the page loaded in a real browser: every figure must load (no broken image), the page
must open with the verdict, name every topic of the twin and show no NaN. A screenshot is
kept beside the report.

Chromium is Debian's ``chromium`` package: installed here with apt-get when missing and
the test runs as root; otherwise the test is skipped and says why.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

CHECK = """
<script>
window.addEventListener('load', () => {
  const imgs = Array.from(document.images);
  const good = imgs.filter(i => i.complete && i.naturalWidth > 0);
  const out = document.createElement('pre');
  out.id = 'browser-check';
  out.textContent = JSON.stringify({
    images: imgs.length, loaded: good.length,
    broken: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src),
    first_heading: (document.querySelector('h2, .verdict') || {}).textContent || '',
    verdict: (document.querySelector('.verdict') || {}).textContent || '',
    text: document.body.innerText});
  document.body.appendChild(out);
});
</script>
"""


def chromium() -> str:
    """Path of a headless-capable Chromium, installing Debian's package if needed."""
    for name in ("chromium", "chromium-browser"):
        if shutil.which(name):
            return shutil.which(name)
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        pytest.skip("Debian's chromium is not installed and this user cannot install it "
                    "(not root or no apt-get): apt-get install chromium")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    p = subprocess.run(["apt-get", "install", "-y", "--no-install-recommends", "chromium"],
                       capture_output=True, text=True, env=env, timeout=900)
    if p.returncode != 0 or not shutil.which("chromium"):
        tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or ["no output"]
        pytest.skip(f"apt-get install chromium failed: {tail[0]}")
    return shutil.which("chromium")


def browse(browser: str, page: Path, shot: Path, home: Path) -> dict:
    """Load ``page`` with the check script in headless Chromium; its JSON findings."""
    checked = page.with_name("browser_check.html")
    checked.write_text(page.read_text().replace("</body>", CHECK + "</body>"))
    common = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
              "--disable-dev-shm-usage", "--allow-file-access-from-files",
              f"--user-data-dir={home / 'profile'}", "--virtual-time-budget=20000"]
    env = dict(os.environ, HOME=str(home))
    dom = subprocess.run(common + ["--dump-dom", checked.as_uri()], capture_output=True,
                         text=True, timeout=300, env=env)
    m = re.search(r'<pre id="browser-check">(.*?)</pre>', dom.stdout, re.S)
    assert m, f"no check output from chromium: {dom.stderr[-2000:]}"
    import html

    subprocess.run(common + ["--window-size=1200,4000", f"--screenshot={shot}",
                             page.as_uri()], capture_output=True, timeout=300, env=env)
    checked.unlink()
    return json.loads(html.unescape(m.group(1)))


def test_report_of_the_default_run_renders_in_chromium(default_scenario_run, tmp_path,
                                                       capsys, monkeypatch):
    browser = chromium()
    from rotor_twin.analysis.recording import TWIN_TOPICS
    from rotor_twin.cli.main import main

    bag = default_scenario_run.bag_dir
    monkeypatch.chdir(tmp_path)
    assert main(["analyze", str(bag), "--out", "report"]) == 0
    cap = capsys.readouterr()
    assert "warning" not in cap.err.lower(), cap.err  # no warnings, no unknown topics
    assert "verdict:" in cap.out and "rub at node 24" in cap.out
    page = tmp_path / "report" / "index.html"
    figures = sorted((tmp_path / "report").glob("*.png"))
    assert len(figures) >= 10

    found = browse(browser, page, tmp_path / "report" / "screenshot.png", tmp_path)
    assert found["images"] == len(figures), found["images"]
    assert found["loaded"] == found["images"] and not found["broken"], found["broken"]
    # the page opens with the verdict: faults flagged, when, how sure, with evidence
    assert found["first_heading"].startswith("Verdict"), found["first_heading"][:200]
    assert "rub" in found["verdict"] and "crack" in found["verdict"]
    text = found["text"]
    # the evidence that moved each raised flag, as the comparator reported it
    from rotor_twin.analysis.recording import load_recording

    raised = [f for f in load_recording(bag).faults if f.active and f.evidence]
    assert raised and "evidence when raised" in text
    for f in raised:
        for key in [k for k in f.evidence if k != "plane"][:1]:
            assert f"{key} = " in text, key
    assert not re.search(r"\bnan\b", text, re.I), "NaN shown on the page"
    assert "does not know" not in text and "not analysed" not in text
    for topic in default_scenario_run.topic_counts:
        assert topic in text, topic
        if topic in TWIN_TOPICS:
            assert TWIN_TOPICS[topic][1].split(" (")[0] in text
    shot = tmp_path / "report" / "screenshot.png"
    assert shot.exists() and shot.stat().st_size > 50_000


def test_report_of_a_synthetic_run_up_renders_in_chromium(tmp_path, capsys, monkeypatch):
    """The same browser check on a recorded-like run-up that needs no node set (seconds):
    every figure of the page loads, the page opens with the verdict, no NaN."""
    browser = chromium()
    from rotor_twin.cli.main import main
    from synthetic_bags import probe_blocks, write_bag

    msgs, _ = probe_blocks(duration_s=4.0, speed0=100.0, speed1=300.0)
    write_bag(tmp_path / "bag", msgs)
    monkeypatch.chdir(tmp_path)
    assert main(["analyze", "bag", "--out", "report"]) == 0
    cap = capsys.readouterr()
    assert "warning" not in cap.err.lower(), cap.err
    figures = sorted((tmp_path / "report").glob("*.png"))
    assert {"waterfall_n1.png", "bode_n1.png", "orbit_n1.png"} <= {f.name for f in figures}
    found = browse(browser, tmp_path / "report" / "index.html",
                   tmp_path / "report" / "screenshot.png", tmp_path)
    assert found["images"] == len(figures)
    assert found["loaded"] == found["images"] and not found["broken"], found["broken"]
    assert found["first_heading"].startswith("Verdict: no fault flagged")
    assert not re.search(r"\bnan\b", found["text"], re.I)
