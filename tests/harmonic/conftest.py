import sys
import warnings
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def two_span():
    from rotor_twin.model.assembly import load_model

    return load_model(ROOT / "config" / "two_span.yaml")


@pytest.fixture(scope="session")
def dual_rotor():
    from rotor_twin.model.assembly import load_model

    return load_model(ROOT / "config" / "dual_rotor.yaml")


@pytest.fixture(autouse=True)
def _quiet_time_step_warnings():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="time step")
        yield
