"""The layout `colcon test` relies on: colcon runs ``python -m pytest`` in
``src/rotor_twin`` with no test paths, for a package that declares pytest as its test
dependency. There pytest must find ``src/rotor_twin/pytest.ini`` (whose options are the
repository's, so a test behaves the same under colcon and ``./twin test``) and collect its
testpaths from ``test/``, the repository's ``tests/``."""

from __future__ import annotations

import ast
import configparser
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "src" / "rotor_twin"


def _ini() -> configparser.SectionProxy:
    cp = configparser.ConfigParser(interpolation=None)
    cp.read(PKG / "pytest.ini")
    return cp["pytest"]


def _lines(text: str) -> list[str]:
    return [ln.strip() for ln in text.strip().splitlines() if ln.strip()]


def test_the_package_test_folder_is_the_repository_tests():
    assert (PKG / "test").is_symlink()
    assert (PKG / "test").resolve() == ROOT / "tests"


def test_pytest_ini_has_the_repository_options():
    ini = _ini()
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]
    opts = pyproject["ini_options"]
    assert set(ini) - {"testpaths"} == set(opts) - {"testpaths"}
    for key, value in opts.items():
        if key == "testpaths":
            continue
        if isinstance(value, list):
            assert _lines(ini[key]) == value, key
        else:
            assert ini[key].strip() == str(value), key


def test_every_testpath_exists_under_test():
    paths = _lines(_ini()["testpaths"])
    assert paths
    for p in paths:
        assert p.startswith("test/") and (PKG / p).exists(), p


def test_colcon_would_run_pytest_for_the_package():
    """colcon's pytest step matches a package whose setup.py lists pytest in
    ``tests_require`` or ``extras_require['test']``."""
    tree = ast.parse((PKG / "setup.py").read_text())
    kw = {n.arg: ast.literal_eval(n.value) for n in ast.walk(tree)
          if isinstance(n, ast.keyword) and n.arg in ("tests_require", "extras_require")}
    assert "pytest" in kw.get("tests_require", []) + kw.get("extras_require", {}).get("test",
                                                                                        [])


def test_pytest_in_the_package_folder_collects_the_colcon_part():
    """What colcon does, collection only: the inifile is the package's, and what is
    collected is the testpaths' tests (many, all of them from those paths)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTEST_ADDOPTS"}  # colcon's junit
    p = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q",
                        "-p", "no:cacheprovider"], cwd=PKG, env=env, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    ids = [ln for ln in p.stdout.splitlines() if "::" in ln]
    m = re.search(r"(\d+) tests? collected", p.stdout)
    assert m and int(m.group(1)) == len(ids) > 100, p.stdout[-2000:]
    paths = _lines(_ini()["testpaths"])
    assert all(any(i.startswith(t) for t in paths) for i in ids), \
        [i for i in ids if not any(i.startswith(t) for t in paths)][:5]
    assert {t for t in paths if any(i.startswith(t) for i in ids)} == set(paths)
