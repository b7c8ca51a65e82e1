"""Keep numba's on-disk cache honest across source changes.

numba keys a cached function on its own file only. A module that compiles
another module's functions into itself (the Newmark kernel and the AFT loops
inline ``faults/kernels.py``) would otherwise load stale machine code after that
other file changed. ``drop_stale`` stamps the cache with a digest of the
dependencies and deletes the module's cache entries when it differs.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path


def drop_stale(module_file: str, cached_function, dependencies: Iterable[str | Path]) -> None:
    """Delete ``module_file``'s cache entries if any dependency changed.

    ``cached_function``: any ``@njit(cache=True)`` function of that module (to find
    where numba keeps its cache: ``__pycache__`` or ``NUMBA_CACHE_DIR``). Call at
    import, before any cached function of the module runs."""
    stem = Path(module_file).stem
    try:
        cache = Path(cached_function._cache._cache_path)
    except AttributeError:
        raise TypeError(f"{cached_function!r} is not an @njit(cache=True) function") from None
    digest = hashlib.sha256()
    for dep in dependencies:
        try:
            digest.update(Path(dep).read_bytes())
        except OSError:
            digest.update(b"absent")
    stamp = cache / f"{stem}.deps.sha"
    try:
        if stamp.exists() and stamp.read_text() == digest.hexdigest():
            return
        for f in cache.glob(f"{stem}.*.nb[ic]"):
            f.unlink()
        cache.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:
        pass
