"""numba's on-disk cache: one location for every process, and honest across source changes.

Location. numba fixes where a ``@njit(cache=True)`` function keeps its machine
code when the function is decorated, from ``NUMBA_CACHE_DIR`` (read at numba's
import) or, unset, ``__pycache__`` beside the source. Every compiled module of
rotor_twin imports this module first, and :func:`use_shared_cache` picks one
directory for all processes of an installation: ``NUMBA_CACHE_DIR`` when set
(``./twin`` sets ``.venv/numba_cache``), else, in a virtual environment,
``<venv>/numba_cache`` -- the same directory, so nodes started as console scripts
or by ``ros2 run`` with the venv's Python, outside ``./twin``, load what
``./twin setup`` precompiled (:mod:`rotor_twin.solvers.warmup`). Outside a venv
(or a read-only one) numba's default applies.

Staleness. numba keys a cached function on its own file only. A function that
calls compiled functions of another module carries their machine code in its
own cache entry (numba links the callees in; LLVM inlines them), so after that
other file changed it would load stale code. ``drop_stale`` stamps the cache
with a digest of the dependencies and deletes the module's entries when it
differs.
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Iterable
from pathlib import Path

ENV = "NUMBA_CACHE_DIR"


def shared_cache_dir() -> Path | None:
    """The cache directory every process of this installation uses: ``NUMBA_CACHE_DIR``
    if set, else ``<venv>/numba_cache`` in a writable virtual environment, else None
    (numba's default, ``__pycache__`` beside the sources)."""
    given = os.environ.get(ENV)
    if given:
        return Path(given)
    if sys.prefix != sys.base_prefix and os.access(sys.prefix, os.W_OK):
        return Path(sys.prefix) / "numba_cache"
    return None


def use_shared_cache() -> Path | None:
    """Point numba (and child processes) at :func:`shared_cache_dir`; returns it.
    Affects functions decorated afterwards (called at this module's import)."""
    path = shared_cache_dir()
    if path is None:
        return None
    os.environ.setdefault(ENV, str(path))
    config = sys.modules.get("numba.core.config")
    if config is not None and not getattr(config, "CACHE_DIR", ""):
        config.CACHE_DIR = str(path)  # numba imported before: its config read the env then
    return path


use_shared_cache()


def drop_stale(module_file: str, cached_function, dependencies: Iterable[str | Path]) -> None:
    """Delete ``module_file``'s cache entries if any dependency changed.

    ``cached_function``: any ``@njit(cache=True)`` function of that module (to find
    where numba keeps its cache). Call at import, before any cached function of the
    module runs; ``dependencies``: the source files whose compiled functions the
    module's functions call (directly or through each other)."""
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
