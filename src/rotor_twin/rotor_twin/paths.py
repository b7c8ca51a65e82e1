"""Where the built-in rotor files live: the repository's ``config/`` in a
checkout, or ``share/rotor_twin/config`` in an installed (colcon/pip) tree.
``ROTOR_TWIN_CONFIG`` overrides both."""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

DEFAULT_CASE = "two_span.yaml"


def _candidates() -> list[Path]:
    out: list[Path] = []
    env = os.environ.get("ROTOR_TWIN_CONFIG")
    if env:
        out.append(Path(env))
    here = Path(__file__).resolve()
    # checkout: <repo>/src/rotor_twin/rotor_twin/paths.py -> <repo>/config
    for parent in here.parents[:5]:
        out.append(parent / "config")
    # ROS 2 install tree; any failure means not a ROS environment or not indexed
    with contextlib.suppress(Exception):
        from ament_index_python.packages import get_package_share_directory

        out.append(Path(get_package_share_directory("rotor_twin")) / "config")
    for prefix in {sys.prefix, sys.base_prefix}:
        out.append(Path(prefix) / "share" / "rotor_twin" / "config")
    return out


def config_dir() -> Path:
    """The first directory that holds the built-in rotor files."""
    for c in _candidates():
        if (c / DEFAULT_CASE).is_file():
            return c
    raise FileNotFoundError(
        "cannot find the rotor_twin config directory (looked in: "
        + ", ".join(str(c) for c in _candidates())
        + "); set ROTOR_TWIN_CONFIG to the folder with two_span.yaml")


def default_case(name: str = DEFAULT_CASE) -> Path:
    """Path of a built-in rotor file (default: the two-span rotor)."""
    if not name.endswith((".yaml", ".yml")):
        name += ".yaml"
    p = config_dir() / name
    if not p.is_file():
        raise FileNotFoundError(f"no built-in rotor file {name!r} in {p.parent}")
    return p
