"""The dependency arrows of the package point down (docs/architecture.md).

Every ``import`` of every module under ``rotor_twin/`` is read from its source (module
level, inside functions, under ``TYPE_CHECKING``) and checked against the layering: a
module may import its own folder and the folders of lower layers only. Two exceptions,
both written here: a result object may import ``rotor_twin.plots`` inside its ``plot_*``
method (plotting is loaded when asked for, never at import), and ``io`` may try rclpy
inside a function (bag decoding prefers rclpy's deserialiser and falls back without it).
ROS is imported by ``nodes`` only; matplotlib by ``plots``, the HTML report and the CLI.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "rotor_twin" / "rotor_twin"

#: Layer of each folder (or top-level module); a module may import layers below its own
#: and its own folder, never a higher layer nor another folder of its own layer.
LAYERS: dict[str, int] = {
    # foundation: no rotor_twin imports but each other
    "__init__": 0, "errors": 0, "records": 0, "paths": 0, "numba_cache": 0,
    "dense_solve": 0,
    # the linear model and signal processing
    "model": 1, "signals": 1,
    # faults on the model, reduced models of it, files and bags to and from plain data
    "faults": 2, "reduction": 2, "io": 2,
    # time domain and harmonic balance
    "solvers": 3,
    # diagnosis from signals; linear analyses and recorded-run analysis
    "diagnosis": 4, "analysis": 4,
    # parameter studies (many solves, Dask) over the layers below
    "studies": 5, "estimation": 5,
    # the faces: figures, the ROS node set, the command line
    "plots": 5, "nodes": 6, "cli": 7,
}
FOUNDATION = {k for k, v in LAYERS.items() if v == 0}
ROS = {"rclpy", "rosidl_runtime_py", "rosidl_parser", "rosbag2_py", "builtin_interfaces",
       "std_msgs", "std_srvs", "diagnostic_msgs", "rosgraph_msgs", "rotor_twin_msgs",
       "geometry_msgs", "sensor_msgs"}
MATPLOTLIB_OK = {"plots", "cli", "analysis.report"}
#: Sub-packages that must not import their folder's other modules, nor they them: the
#: harmonic balance and the time domain share only what lies below solvers (reduction,
#: faults, model), so neither reaches into the other.
INDEPENDENT = {"rotor_twin.solvers.harmonic_balance": "rotor_twin.solvers"}


@dataclass(frozen=True)
class Import:
    module: str  # importing module, e.g. rotor_twin.solvers.results
    target: str  # imported module, e.g. rotor_twin.plots.time
    lazy: bool  # inside a function body
    line: int


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(module: str, source: str, is_package: bool = False) -> list[Import]:
    """Every import in ``source`` (the module ``module``), with whether it is lazy."""
    out: list[Import] = []

    def visit(node: ast.AST, lazy: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = lazy or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                               ast.Lambda))
            if isinstance(child, ast.Import):
                out.extend(Import(module, a.name, lazy, child.lineno) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                target = _resolve(module, is_package, child)
                out.append(Import(module, target, lazy, child.lineno))
            visit(child, inner)

    visit(ast.parse(source), False)
    return out


def part(module: str) -> str:
    """The folder (or top-level module) of a rotor_twin module: its layer key."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def violations(imp: Import) -> list[str]:
    """What is wrong with one import (empty: allowed)."""
    where = f"{imp.module}:{imp.line} imports {imp.target}"
    src, top = part(imp.module), imp.target.split(".")[0]
    bad = []
    if top in ROS and src != "nodes" and not (src == "io" and imp.lazy):
        bad.append(f"{where}: ROS outside nodes")
    if top == "matplotlib" and not any(
            imp.module == f"rotor_twin.{m}" or imp.module.startswith(f"rotor_twin.{m}.")
            for m in MATPLOTLIB_OK):
        bad.append(f"{where}: matplotlib outside plots, the report and the CLI")
    if top != "rotor_twin":
        return bad
    for sub, folder in INDEPENDENT.items():
        inside = (imp.module == sub or imp.module.startswith(sub + "."),
                  imp.target == sub or imp.target.startswith(sub + "."))
        if inside[0] != inside[1] and imp.target.startswith(folder + ".") and \
                imp.module.startswith(folder + "."):
            bad.append(f"{where}: {sub} and the rest of {folder} are independent")
    dst = part(imp.target)
    if dst == src or dst not in LAYERS or src not in LAYERS:
        if dst not in LAYERS or src not in LAYERS:
            bad.append(f"{where}: {src if src not in LAYERS else dst} has no layer")
        return bad
    if dst == "plots" and imp.lazy and LAYERS[src] < LAYERS["plots"]:
        return bad  # a result's plot_* method
    if src in FOUNDATION and dst in FOUNDATION:
        return bad
    if LAYERS[dst] >= LAYERS[src]:
        bad.append(f"{where}: {src} (layer {LAYERS[src]}) must not import {dst} "
                   f"(layer {LAYERS[dst]})")
    return bad


def package_modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out.append((".".join(parts), path))
    return out


def test_every_folder_has_a_layer():
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"}
    modules = {p.stem for p in PACKAGE.glob("*.py")}
    assert folders | modules <= set(LAYERS), sorted((folders | modules) - set(LAYERS))


def test_imports_point_down():
    problems = []
    for module, path in package_modules():
        for imp in imports_of(module, path.read_text(), path.name == "__init__.py"):
            problems += violations(imp)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize(("module", "source", "message"), [
    ("rotor_twin.model.assembly", "from rotor_twin.io.rotor_file import load_model",
     "model (layer 1) must not import io"),
    ("rotor_twin.solvers.results", "from rotor_twin.plots.time import plot_time_response",
     "solvers (layer 3) must not import plots"),
    ("rotor_twin.analysis.campbell", "from rotor_twin.plots import linear",
     "must not import plots"),
    ("rotor_twin.plots.linear", "def f():\n    import rotor_twin.nodes.launch",
     "plots (layer 5) must not import nodes"),
    ("rotor_twin.nodes.replay", "def main():\n    from rotor_twin.cli.main import main",
     "nodes (layer 6) must not import cli"),
    ("rotor_twin.solvers.kernel", "def f():\n    import rclpy", "ROS outside nodes"),
    ("rotor_twin.diagnosis.comparator", "from rotor_twin_msgs.msg import FaultReport",
     "ROS outside nodes"),
    ("rotor_twin.io.bag_reader", "from rclpy.serialization import deserialize_message",
     "ROS outside nodes"),
    ("rotor_twin.signals.order_tracking", "def plot():\n    import matplotlib.pyplot",
     "matplotlib outside"),
    ("rotor_twin.faults.rub", "from rotor_twin.solvers import stepper",
     "faults (layer 2) must not import solvers"),
    ("rotor_twin.analysis.report", "from rotor_twin.diagnosis import comparator",
     "analysis (layer 4) must not import diagnosis"),
    ("rotor_twin.solvers.harmonic_balance.api",
     "def f():\n    from rotor_twin.solvers.time_response import reduce_model", "independent"),
    ("rotor_twin.solvers.time_response",
     "from rotor_twin.solvers.harmonic_balance import steady_state", "independent"),
])
def test_the_check_catches_upward_arrows(module, source, message):
    """The checker is not vacuous: each forbidden direction is reported."""
    found = [v for imp in imports_of(module, source) for v in violations(imp)]
    assert any(message in v for v in found), found


@pytest.mark.parametrize(("module", "source"), [
    ("rotor_twin.solvers.results", "def plot(self):\n    from rotor_twin.plots import time"),
    ("rotor_twin.io.bag_reader", "def f():\n    from rclpy.serialization import x"),
    ("rotor_twin.solvers.harmonic_balance.api", "from . import solve"),
    ("rotor_twin.cli.cmd_launch", "def run():\n    from rotor_twin.nodes import launch"),
    ("rotor_twin.errors", "from rotor_twin import records"),
])
def test_the_check_allows_the_written_exceptions(module, source):
    assert [v for imp in imports_of(module, source) for v in violations(imp)] == []


def test_relative_imports_resolve():
    imp, = imports_of("rotor_twin.solvers.harmonic_balance", "from .solve import x",
                      is_package=True)
    assert imp.target == "rotor_twin.solvers.harmonic_balance.solve"
    imp, = imports_of("rotor_twin.solvers.harmonic_balance.api", "from ..results import x")
    assert imp.target == "rotor_twin.solvers.results"


def test_every_error_is_in_the_family():
    """Each exception class rotor_twin defines derives from RotorTwinError, so the CLI's
    main and the nodes catch all of them."""
    from rotor_twin.errors import RotorTwinError

    strays = []
    for info in pkgutil.walk_packages([str(PACKAGE)], prefix="rotor_twin."):
        mod = importlib.import_module(info.name)
        for name, obj in inspect.getmembers(mod, inspect.isclass):
            if (obj.__module__ == mod.__name__ and issubclass(obj, BaseException)
                    and not issubclass(obj, Warning) and not issubclass(obj, RotorTwinError)):
                strays.append(f"{mod.__name__}.{name}")
    assert not strays, strays


def test_the_repository_stands_on_its_own():
    """No source, test, benchmark or document names a file outside the repository."""
    import re

    root = PACKAGE.parents[2]
    pattern = re.compile(r"(?<![\w.])/(?:work|home|root|Users)/[\w.-]+")
    hits = []
    for folder in ("src", "tests", "benchmarks", "docs", "config"):
        for path in (root / folder).rglob("*"):
            if path.suffix not in {".py", ".md", ".yaml", ".yml", ".toml", ".txt", ".msg"}:
                continue
            for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                if pattern.search(line) and path.name != "test_architecture.py":
                    hits.append(f"{path.relative_to(root)}:{n}: {line.strip()}")
    for name in ("README.md", "twin", "pyproject.toml"):
        for n, line in enumerate((root / name).read_text().splitlines(), 1):
            if pattern.search(line):
                hits.append(f"{name}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)
