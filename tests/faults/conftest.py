"""Shared helpers for the fault tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from rotor_twin.model.assembly import load_model

CONFIG = Path(__file__).resolve().parents[2] / "config"


@pytest.fixture(scope="session")
def two_span():
    return load_model(CONFIG / "two_span.yaml")


@pytest.fixture(scope="session")
def dual_rotor():
    return load_model(CONFIG / "dual_rotor.yaml")
