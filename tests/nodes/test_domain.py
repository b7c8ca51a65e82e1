"""Machine-wide ROS domain claims: one holder per id, freed on release or process exit."""

from __future__ import annotations

import subprocess
import sys

from rotor_twin.nodes import domain


def test_claim_is_exclusive_and_released(tmp_path, monkeypatch):
    monkeypatch.setenv("ROTOR_TWIN_LOCK_DIR", str(tmp_path))
    a = domain.try_claim(7)
    assert a is not None and a.domain_id == 7
    assert domain.try_claim(7) is None  # held (also within one process: separate fds)
    b = domain.claim_free_domain(7)
    assert b.domain_id == 8  # the next free one
    a.release()
    c = domain.try_claim(7)
    assert c is not None
    b.release()
    c.release()


def test_claim_wraps_and_dies_with_its_process(tmp_path, monkeypatch):
    monkeypatch.setenv("ROTOR_TWIN_LOCK_DIR", str(tmp_path))
    held = domain.try_claim(domain.MAX_DOMAIN_ID)
    assert domain.claim_free_domain(domain.MAX_DOMAIN_ID).domain_id == domain.MIN_DOMAIN_ID
    held.release()
    # a child that claims 5 and exits without releasing: the kernel drops its lock
    code = ("import os; from rotor_twin.nodes import domain; "
            "c = domain.try_claim(5); assert c is not None; os._exit(0)")
    subprocess.run([sys.executable, "-c", code], check=True,
                   env={"ROTOR_TWIN_LOCK_DIR": str(tmp_path), "PATH": "/usr/bin:/bin"})
    again = domain.try_claim(5)
    assert again is not None
    again.release()
