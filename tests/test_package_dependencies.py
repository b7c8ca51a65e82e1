"""Every run-time import of the rotor_twin package is declared where a packager looks.

The imports are read from the source (``ast``: module level and inside functions, which
run lazily but run; not those under ``if TYPE_CHECKING:``), and each top-level module
outside the standard library and the package is classified by what is installed, not by
a list kept here:

- a ROS package (in the ament index of this environment: ``rclpy``, ``std_srvs``,
  ``rotor_twin_msgs``, ...) must be an ``exec_depend`` (or ``depend``) of
  ``src/rotor_twin/package.xml`` under its own name;
- any other module is mapped to the distribution that installed it
  (``importlib.metadata.packages_distributions``: ``yaml`` -> PyYAML, ``mcap_ros2`` ->
  mcap-ros2-support); that distribution must be in setup.py's ``install_requires``, pinned
  in ``requirements.lock``, and in package.xml as the rosdep-style key
  ``python3-<distribution>`` or ``python3-<module>`` (``python3-yaml``).

And the other way: every key package.xml declares names something installed here (no
typo, nothing stale).
"""

from __future__ import annotations

import ast
import os
import re
import sys
import xml.etree.ElementTree as ET
from functools import cache
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "src" / "rotor_twin"
SOURCE = PKG / "rotor_twin"


def _canonical(name: str) -> str:
    """PEP 503 normalised distribution name (extras dropped)."""
    return re.sub(r"[-_.]+", "-", name.split("[", 1)[0].strip()).lower()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST) -> set[str]:
    """Top-level module names a module imports at run time (absolute imports only)."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


@cache
def runtime_imports() -> dict[str, list[str]]:
    """Third-party top-level module -> the package files importing it."""
    out: dict[str, list[str]] = {}
    for f in sorted(SOURCE.rglob("*.py")):
        for mod in _imports(ast.parse(f.read_text(), filename=str(f))):
            if mod in sys.stdlib_module_names or mod in ("rotor_twin", "__future__"):
                continue
            out.setdefault(mod, []).append(str(f.relative_to(PKG)))
    return out


def _ament_prefixes() -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
                if p]
    return list(dict.fromkeys([*prefixes, Path(sys.prefix)]))


def is_ros_package(name: str) -> bool:
    """Whether ``name`` is a ROS package of this environment (its ament index marker)."""
    return any((p / "share" / "ament_index" / "resource_index" / "packages" / name).is_file()
               for p in _ament_prefixes())


def package_xml_runtime() -> set[str]:
    root = ET.parse(PKG / "package.xml").getroot()
    return {e.text.strip() for tag in ("exec_depend", "depend") for e in root.iter(tag)}


def install_requires() -> set[str]:
    """setup.py's ``install_requires``, read without running setup.py."""
    tree = ast.parse((PKG / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "install_requires":
            return {_canonical(ast.literal_eval(e)) for e in node.value.elts}
    raise AssertionError("setup.py has no install_requires")


def locked() -> set[str]:
    names = set()
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            names.add(_canonical(line.split("==", 1)[0]))
    return names


def distributions(module: str) -> list[str]:
    return sorted({_canonical(d) for d in metadata.packages_distributions().get(module, [])})


def test_the_walk_sees_the_imports_it_must():
    """The walker itself: lazy imports inside functions count, TYPE_CHECKING ones do not,
    relative imports are the package's own."""
    tree = ast.parse(
        "import numpy as np\nfrom typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    import pandas\nelse:\n    import json\n"
        "def f():\n    from mcap_ros2.decoder import DecoderFactory\n"
        "    from .sibling import x\n    import scipy.linalg\n")
    assert _imports(tree) == {"numpy", "typing", "json", "mcap_ros2", "scipy"}
    # and the package does import things from all three kinds
    mods = runtime_imports()
    assert {"rclpy", "numpy", "mcap_ros2"} <= set(mods), sorted(mods)


def test_every_runtime_import_is_declared():
    declared = package_xml_runtime()
    requires, pins = install_requires(), locked()
    problems = []
    for mod, files in sorted(runtime_imports().items()):
        where = f"{mod} (imported in {files[0]}" + (f" and {len(files) - 1} more)"
                                                    if len(files) > 1 else ")")
        if is_ros_package(mod):
            if mod not in declared:
                problems.append(f"{where}: ROS package missing from package.xml "
                                f"<exec_depend>{mod}</exec_depend>")
            continue
        dists = distributions(mod)
        if not dists:
            problems.append(f"{where}: no installed distribution provides it")
            continue
        dist = dists[0]
        keys = {f"python3-{d}" for d in dists} | {f"python3-{_canonical(mod)}"}
        if not keys & declared:
            problems.append(f"{where}: missing from package.xml (one of {sorted(keys)})")
        if not set(dists) & requires:
            problems.append(f"{where}: distribution {dist} missing from setup.py "
                            "install_requires")
        if not set(dists) & pins:
            problems.append(f"{where}: distribution {dist} not pinned in requirements.lock")
    assert not problems, "\n".join(problems)


def test_every_declared_dependency_is_installed_here():
    """No stale or misspelt key: each exec_depend names a ROS package of the ament index
    or (``python3-X``) an installed distribution or importable module X."""
    installed = {_canonical(d.metadata["Name"]) for d in metadata.distributions()}
    modules = {_canonical(m) for m in metadata.packages_distributions()}
    unknown = []
    for key in sorted(package_xml_runtime()):
        if key.startswith("python3-"):
            name = _canonical(key.removeprefix("python3-"))
            if name not in installed and name not in modules:
                unknown.append(key)
        elif not is_ros_package(key):
            unknown.append(key)
    assert not unknown, unknown


@pytest.mark.parametrize("module", ["rclpy", "rotor_twin_msgs", "std_srvs"])
def test_ros_packages_are_found_in_the_ament_index(module):
    """The classification rests on the ament index: the ROS packages the nodes use are in
    it (else every ROS import would be misread as a missing PyPI distribution)."""
    assert is_ros_package(module), _ament_prefixes()
    assert not is_ros_package("numpy")
