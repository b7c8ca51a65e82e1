"""The stale-cache guard: a module's numba cache entries are dropped when a
dependency's source changes, kept while it does not."""

import os
import re
import subprocess
import sys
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


def test_one_cache_directory_for_every_process(monkeypatch, tmp_path):
    """NUMBA_CACHE_DIR wins; else a writable virtual environment's numba_cache; else
    numba's default (None)."""
    from rotor_twin import numba_cache

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "given"))
    assert numba_cache.shared_cache_dir() == tmp_path / "given"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    monkeypatch.setattr(sys, "base_prefix", "/usr")
    assert numba_cache.shared_cache_dir() == tmp_path / "numba_cache"
    assert numba_cache.use_shared_cache() == tmp_path / "numba_cache"
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "numba_cache")  # children too
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setattr(sys, "base_prefix", str(tmp_path))  # not a venv
    assert numba_cache.shared_cache_dir() is None


def test_a_process_started_outside_twin_uses_the_venv_cache():
    """A console script or ``ros2 run`` with the venv's Python and no NUMBA_CACHE_DIR
    keeps every kernel of every compiled module (each ``@njit`` source of the package)
    in ``<venv>/numba_cache``, where ``./twin setup`` put them."""
    if sys.prefix == sys.base_prefix:
        pytest.skip("not running in a virtual environment")
    import rotor_twin

    pkg = Path(rotor_twin.__file__).parent
    modules = sorted("rotor_twin." + ".".join(f.relative_to(pkg).with_suffix("").parts)
                     for f in pkg.rglob("*.py") if re.search(r"^@njit", f.read_text(), re.M))
    assert "rotor_twin.solvers.kernel" in modules
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    code = ("import importlib, sys; from numba.core.registry import CPUDispatcher\n"
            "for name in sys.argv[1:]:\n"
            "    mod = importlib.import_module(name)\n"
            "    for k, d in vars(mod).items():\n"
            "        if isinstance(d, CPUDispatcher) and d.__module__ == name:\n"
            "            print(name, k, d._cache._cache_path)\n")
    out = subprocess.run([sys.executable, "-c", code, *modules], env=env, capture_output=True,
                         text=True, check=True).stdout.splitlines()
    assert {line.split()[0] for line in out} == set(modules)
    for line in out:
        name, fn, path = line.split(" ", 2)
        assert Path(path).is_relative_to(Path(sys.prefix) / "numba_cache"), (name, fn, path)
