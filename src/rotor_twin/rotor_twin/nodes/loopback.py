"""Keep DDS on loopback: the Fast DDS profile shipped with the package, and where it applies.

``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` limits whom a node *discovers*, but rmw_fastrtps
(Jazzy, 8.4) still binds its UDP sockets on 0.0.0.0 and on every interface address. The
profile ``fastdds_loopback.xml`` (next to this module, installed with the package) binds
every socket to 127.0.0.1 or shared memory and discovers peers on 127.0.0.1 only. It takes
effect with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` (rmw_fastrtps then uses the
profile as written); it discovers exactly what LOCALHOST does, so the twin's nodes and plain
LOCALHOST tools (``ros2 topic echo``) still meet.

Every process of the twin applies it before ``rclpy.init`` (:func:`apply_loopback_profile`
in the node mains, the ``rotor-twin`` CLI and the launcher's child environment), unless:

* ``FASTRTPS_DEFAULT_PROFILES_FILE`` names another file: the user's own profile wins, and
  ``ROS_AUTOMATIC_DISCOVERY_RANGE`` stays as the user set it;
* ``ROTOR_TWIN_DDS_PROFILE=default``: no rotor_twin profile (ROS / Fast DDS defaults, i.e.
  ``ROS_AUTOMATIC_DISCOVERY_RANGE`` decides; use ``SUBNET`` to open the twin to a network);
* ``RMW_IMPLEMENTATION`` is not Fast DDS (the profile would mean nothing to it).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping, MutableMapping
from pathlib import Path

__all__ = [
    "CHOICE_ENV",
    "PROFILE_ENV",
    "apply_loopback_profile",
    "loopback_env",
    "profile_path",
]

#: Fast DDS 2.x reads its XML profile from the file this variable names.
PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
#: ``loopback`` (default) or ``default`` (no rotor_twin profile).
CHOICE_ENV = "ROTOR_TWIN_DDS_PROFILE"
_RANGE_ENV = "ROS_AUTOMATIC_DISCOVERY_RANGE"
_FASTDDS_RMWS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")


def profile_path() -> Path:
    """The shipped loopback profile (``fastdds_loopback.xml`` beside this module)."""
    return Path(__file__).resolve().with_name("fastdds_loopback.xml")


def _is_ours(path: str) -> bool:
    try:
        return Path(path).resolve() == profile_path() or os.path.samefile(path, profile_path())
    except OSError:
        return False


def loopback_env(env: Mapping[str, str]) -> dict[str, str]:
    """The variables to set in ``env`` so that DDS stays on loopback ({} = leave it alone).

    Raises ValueError for a ``ROTOR_TWIN_DDS_PROFILE`` other than ``loopback``/``default``.
    """
    choice = env.get(CHOICE_ENV, "").strip().lower() or "loopback"
    if choice not in ("loopback", "default"):
        raise ValueError(f"{CHOICE_ENV}={env.get(CHOICE_ENV)!r}: expected 'loopback' (DDS on "
                         "127.0.0.1 and shared memory only) or 'default' (ROS/Fast DDS defaults)")
    if choice == "default":
        return {}
    if env.get("RMW_IMPLEMENTATION", "") not in _FASTDDS_RMWS:
        return {}
    current = env.get(PROFILE_ENV, "")
    if current and not _is_ours(current):
        return {}  # the user's own profile
    if not profile_path().is_file():
        # never widen discovery without the profile that confines it: LOCALHOST stays
        return {}
    return {PROFILE_ENV: str(profile_path()), _RANGE_ENV: "SYSTEM_DEFAULT"}


def apply_loopback_profile(environ: MutableMapping[str, str] | None = None) -> bool:
    """Set up ``environ`` (default: this process's) for the loopback profile; True if applied.

    Call before ``rclpy.init``. Says so on stderr when it overrides a discovery range that
    would have opened the node to the network (``SUBNET``).
    """
    environ = os.environ if environ is None else environ
    changes = loopback_env(environ)
    if not changes:
        return False
    if environ.get(_RANGE_ENV, "").upper() == "SUBNET":
        print(f"rotor_twin: DDS kept on loopback ({_RANGE_ENV}=SUBNET is overridden by the "
              f"twin's loopback profile; set {CHOICE_ENV}=default to open it to the network)",
              file=sys.stderr)
    environ.update(changes)
    return True
