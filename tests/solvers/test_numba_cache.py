"""The stale-cache guard: a module's numba cache entries are dropped when a
dependency's source changes, kept while it does not."""

from pathlib import Path

import pytest
from numba import njit
from rotor_twin.numba_cache import drop_stale


@njit(cache=True)
def _cached_twice(x):
    return 2.0 * x


def test_cache_entries_dropped_when_a_dependency_changes(tmp_path):
    dep = tmp_path / "kernels.py"
    dep.write_text("a = 1\n")
    _cached_twice(1.0)
    cache = Path(_cached_twice._cache._cache_path)
    stem = Path(__file__).stem
    drop_stale(__file__, _cached_twice, [dep])  # first stamp
    _cached_twice.recompile()  # write an entry again, then: same digest -> kept
    entries = list(cache.glob(f"{stem}.*.nb[ic]"))
    assert entries
    drop_stale(__file__, _cached_twice, [dep])
    assert list(cache.glob(f"{stem}.*.nb[ic]")) == entries
    dep.write_text("a = 2\n")  # the dependency changed -> dropped
    drop_stale(__file__, _cached_twice, [dep])
    assert not list(cache.glob(f"{stem}.*.nb[ic]"))
    assert _cached_twice(2.0) == 4.0  # compiles afresh


def test_needs_a_cached_compiled_function():
    with pytest.raises(TypeError, match="njit"):
        drop_stale(__file__, len, [])
