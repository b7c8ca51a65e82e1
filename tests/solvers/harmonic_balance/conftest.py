import sys
import warnings
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(autouse=True)
def _quiet_time_step_warnings():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="time step")
        yield
