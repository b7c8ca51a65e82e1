"""Argument helpers shared by the ``rotor-twin`` subcommands."""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import stat
from pathlib import Path
from typing import Any

import numpy as np

from rotor_twin.errors import SolverError, UserError
from rotor_twin.io.rotor_file import load_model
from rotor_twin.model.assembly import RotorModel

RPM_TO_RAD_S = 2.0 * math.pi / 60.0


def add_case_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", metavar="CASE.yaml", help="rotor description file")


def add_speed_arguments(p: argparse.ArgumentParser, *, required: bool = False) -> None:
    """``--speed W`` (rad/s) or ``--rpm N``."""
    g = p.add_mutually_exclusive_group(required=required)
    g.add_argument("--speed", type=float, metavar="W", help="reference speed in rad/s")
    g.add_argument("--rpm", type=float, metavar="N", help="reference speed in rev/min")


def speed_from_args(args: argparse.Namespace, model: RotorModel | None = None,
                    default: float | None = None) -> float:
    """Reference speed (rad/s) from --speed/--rpm, checked against the model."""
    if getattr(args, "rpm", None) is not None:
        w = args.rpm * RPM_TO_RAD_S
    elif getattr(args, "speed", None) is not None:
        w = args.speed
    elif default is not None:
        w = default
    elif model is not None:
        w = model.default_speed_rad_s
    else:
        raise UserError("give a speed with --speed W (rad/s) or --rpm N")
    check_speed(w, model)
    return float(w)


def check_speed(w: float, model: RotorModel | None = None) -> None:
    if not math.isfinite(w):
        raise UserError(f"speed must be a finite number, got {w}")
    if w < 0:
        raise UserError(f"speed must be >= 0 rad/s, got {w}")
    if model is not None and w > model.max_speed_rad_s:
        raise UserError(f"speed {w:g} rad/s exceeds the rotor file's maximum "
                        f"speed.max_rad_s = {model.max_speed_rad_s:g} rad/s ({model.source})")


def headless_plots() -> None:
    """Draw figures to files only (no display needed): the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")


def parse_range(text: str, *, rpm: bool = False) -> np.ndarray:
    """``A:B:N`` -> N speeds from A to B (rad/s; converted if ``rpm``)."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise UserError(f"speed range {text!r} must look like A:B:N, e.g. 0:1000:201") from None
    if n < 2 or not (math.isfinite(a) and math.isfinite(b)) or a < 0 or b <= a:
        raise UserError(f"speed range {text!r}: need 0 <= A < B and N >= 2")
    out = np.linspace(a, b, n)
    return out * RPM_TO_RAD_S if rpm else out


def parse_nodes(text: str | None, model: RotorModel) -> list[str]:
    """Comma-separated user node numbers, checked against the model."""
    if not text:
        labels = sorted({model.node_labels[p.node] for p in model.probes},
                        key=model.node_labels.index)
        return labels or [model.node_labels[0]]
    out = []
    for tok in text.split(","):
        tok = tok.strip()
        try:
            model.node_index(tok)
        except KeyError as exc:
            raise UserError(str(exc.args[0])) from None
        out.append(tok)
    return out


def fault_clearance(model: RotorModel, node: str, faults: list[str]) -> float | None:
    """Radial clearance (m) of an active fault (rub, oil film) at ``node``, for the
    clearance circle and line of the plots; None when none of them sits there."""
    return next((float(s.params["clearance_m"]) for s in model.fault_specs
                 if s.name in faults and "clearance_m" in s.params
                 and str(s.params.get("node", node)) == str(node)), None)


def load_case(path: str) -> RotorModel:
    """The rotor model of a file (a relative path is the user's, from where they stand)."""
    if not Path(path).exists():
        from rotor_twin.paths import config_dir

        shipped = config_dir()
        hint = ""
        if not Path(path).is_absolute():
            hint = f" in {Path.cwd()}"
            if (shipped / Path(path).name).is_file():
                hint += f"; the shipped one is {shipped / Path(path).name}"
        raise UserError(f"rotor file {path!r} does not exist{hint}")
    return load_model(path)


# --- outputs: checked before the work, so a long run never ends in an unwritable path ---
#: Output options by argument name: "file", "dir", or per command.
OUTPUT_OPTIONS: dict[str, str | dict[str, str]] = {
    "plot": "file",
    "json": "file",  # a flag (bool) for some commands: skipped
    "out": {"analyze": "dir", "linear": "dir", "*": "file"},
    "output": "dir",
}
PLOT_SUFFIXES = {"", ".png", ".pdf", ".svg", ".svgz", ".jpg", ".jpeg", ".eps", ".ps",
                 ".tif", ".tiff", ".webp"}


def check_outputs(args: argparse.Namespace) -> None:
    """Every output path of a command can be written (UserError naming the option and
    the problem if not): checked before the command runs."""
    command = getattr(args, "command", "") or ""
    for dest, kind in OUTPUT_OPTIONS.items():
        value = getattr(args, dest, None)
        if not isinstance(value, str) or value == "-":
            continue
        if isinstance(kind, dict):
            kind = kind.get(command, kind["*"])
        option = "--" + dest.replace("_", "-")
        if kind == "dir":
            check_output_dir(value, option)
        else:
            check_output_file(value, option)
            if dest == "plot" and Path(value).suffix.lower() not in PLOT_SUFFIXES:
                raise UserError(f"{option} {value!r}: a figure is written as "
                                f"{', '.join(sorted(s for s in PLOT_SUFFIXES if s))}; "
                                f"{Path(value).suffix!r} is none of these")


def _nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _creatable(path: Path, option: str, what: str) -> None:
    """The missing ``path`` can be created: its nearest existing parent is a writable
    folder."""
    base = _nearest_existing(path.parent)
    if not base.is_dir():
        raise UserError(f"{option} {str(path)!r}: cannot create the {what}: {str(base)!r} "
                        "is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise UserError(f"{option} {str(path)!r}: cannot create the {what}: no permission "
                        f"to write in {str(base)!r}")


def check_output_file(target: str, option: str) -> None:
    """``target`` can be written as a file (a new one, or an existing regular file, device
    or pipe with a reader)."""
    if not target.strip():
        raise UserError(f"{option}: empty file name")
    path = Path(target)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        _creatable(path, option, "file")
        return
    except OSError as exc:
        raise UserError(f"{option} {target!r}: cannot write: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise UserError(f"{option} {target!r} is a folder; give a file name")
    if stat.S_ISFIFO(st.st_mode):
        try:  # a pipe nobody reads would block the write for ever
            os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
        except OSError as exc:
            why = "no program reads that pipe" if exc.errno == errno.ENXIO else exc.strerror
            raise UserError(f"{option} {target!r}: cannot write: {why}") from None
        return
    if not os.access(path, os.W_OK):
        raise UserError(f"{option} {target!r}: cannot write: permission denied")


def check_output_dir(target: str, option: str) -> None:
    """``target`` is a writable folder, or one that can be created."""
    if not target.strip():
        raise UserError(f"{option}: empty folder name")
    path = Path(target)
    if path.exists():
        if not path.is_dir():
            raise UserError(f"{option} {target!r} is a file, not a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise UserError(f"{option} {target!r}: cannot write in that folder: "
                            "permission denied")
        return
    _creatable(path, option, "folder")


def write_json(obj: Any, target: str | None) -> None:
    """Write JSON to a file, or to stdout when target is None or '-'."""
    try:
        text = json.dumps(obj, indent=2, default=_json_default, allow_nan=False)
    except ValueError:  # NaN or inf: a numerical failure, not an answer
        where = _first_non_finite(json.loads(json.dumps(obj, default=_json_default)))
        raise SolverError(f"the result is not finite at {where}: the computation failed "
                          "numerically on this model (look for supports far stiffer than "
                          "the shaft, or very short elements)") from None
    if target in (None, "-"):
        print(text)
    else:
        try:
            Path(target).parent.mkdir(parents=True, exist_ok=True)
            Path(target).write_text(text + "\n")
        except OSError as exc:
            raise UserError(f"cannot write {target!r}: {exc.strerror}") from None


def _first_non_finite(obj: Any, path: str = "") -> str:
    """Path (``modes[2].frequency_rad_s``) of the first NaN or inf in plain data."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return path or "the top"
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) \
        if isinstance(obj, list) else ()
    for k, v in items:
        found = _first_non_finite(v, f"{path}.{k}" if isinstance(k, str) else f"{path}[{k}]")
        if found:
            return found.lstrip(".")
    return ""


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
