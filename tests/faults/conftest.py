"""Shared helpers for the fault tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rotor_twin.model.assembly import load_model

CONFIG = Path(__file__).resolve().parents[2] / "config"


@pytest.fixture(scope="session")
def two_span():
    return load_model(CONFIG / "two_span.yaml")


@pytest.fixture(scope="session")
def dual_rotor():
    return load_model(CONFIG / "dual_rotor.yaml")


def fd_jacobians(fun, q, qd, h_q, h_qd):
    """Central finite differences of ``fun(q, qd) -> f`` in q and qd."""
    n = len(q)
    J = np.zeros((n, n))
    Jd = np.zeros((n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = h_q
        J[:, k] = (fun(q + e, qd) - fun(q - e, qd)) / (2 * h_q)
        e = np.zeros(n)
        e[k] = h_qd
        Jd[:, k] = (fun(q, qd + e) - fun(q, qd - e)) / (2 * h_qd)
    return J, Jd


def assert_jacobian_close(J, J_fd, scale, rtol=1e-5):
    """Entries agree to rtol of the Jacobian's overall magnitude ``scale``."""
    np.testing.assert_allclose(J, J_fd, atol=rtol * scale, rtol=1e-4)
