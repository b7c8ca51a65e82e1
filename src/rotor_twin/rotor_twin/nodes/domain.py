"""A ROS_DOMAIN_ID that no other twin or test on this machine uses at the same time.

Every process that brings up a ROS graph of its own (a test, the launcher) claims a domain
id by holding an exclusive ``flock`` on ``<lock dir>/rotor_twin-ros-domain-<id>.lock``
for as long as its graph lives. Ids run 1..101 (Fast DDS derives its ports from the id;
101 is the highest that stays clear of the ephemeral port range on Linux). The kernel
drops a lock when its process dies, so a crashed run never blocks an id. No rclpy here:
the claim is made before any DDS participant exists.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

MIN_DOMAIN_ID = 1
MAX_DOMAIN_ID = 101


class DomainClaim:
    """An exclusive hold on one domain id; :meth:`release` (or process exit) frees it."""

    def __init__(self, domain_id: int, fd: int, path: Path) -> None:
        self.domain_id, self._fd, self.path = domain_id, fd, path

    def release(self) -> None:
        if self._fd >= 0:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            finally:
                os.close(self._fd)
                self._fd = -1

    def __enter__(self) -> DomainClaim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def lock_dir() -> Path:
    """Where the domain locks live (``ROTOR_TWIN_LOCK_DIR``, else the system temp dir)."""
    return Path(os.environ.get("ROTOR_TWIN_LOCK_DIR") or tempfile.gettempdir())


def try_claim(domain_id: int) -> DomainClaim | None:
    """Claim ``domain_id`` if no other process holds it; None otherwise."""
    path = lock_dir() / f"rotor_twin-ros-domain-{int(domain_id)}.lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return DomainClaim(int(domain_id), fd, path)


def claim_free_domain(start: int | None = None) -> DomainClaim:
    """The first free domain id from ``start`` (wrapping in 1..101).

    Raises RuntimeError when every id is held (more than 101 graphs on one machine)."""
    span = MAX_DOMAIN_ID - MIN_DOMAIN_ID + 1
    first = (os.getpid() if start is None else int(start)) - MIN_DOMAIN_ID
    for k in range(span):
        claim = try_claim(MIN_DOMAIN_ID + (first + k) % span)
        if claim is not None:
            return claim
    raise RuntimeError(f"every ROS domain id {MIN_DOMAIN_ID}..{MAX_DOMAIN_ID} is in use by "
                       f"another twin or test on this machine (locks in {lock_dir()})")
