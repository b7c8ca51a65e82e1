"""One case of a study: the rotor file with the case's values, one solve, one result row.

Runs the same way in this process (serial) and on a Dask worker: plain data in, a flat dict
of numbers out. Models are cached per worker by the part of the rotor file that is not a
fault (fault parameters and the speed do not rebuild the finite-element model).
"""

from __future__ import annotations

import copy
import json
import time
from collections import OrderedDict
from typing import Any

import numpy as np

from rotor_twin.errors import RotorTwinError
from rotor_twin.faults.resolve import resolve_faults
from rotor_twin.io.rotor_file import parse_rotor_dict
from rotor_twin.model.assembly import RotorModel, build_model

_MODELS: OrderedDict[str, RotorModel] = OrderedDict()
_MAX_MODELS = 8


def _model(raw: dict[str, Any], source: str) -> RotorModel:
    """The model of ``raw``, built once per structure: fault values are read afresh."""
    structure = {k: v for k, v in raw.items() if k != "faults"}
    key = json.dumps(structure, sort_keys=True, default=str)
    m = _MODELS.get(key)
    desc = parse_rotor_dict(raw, source)
    if m is None:
        m = build_model(desc)
        _MODELS[key] = m
        if len(_MODELS) > _MAX_MODELS:
            _MODELS.popitem(last=False)
    else:
        _MODELS.move_to_end(key)
        m = copy.copy(m)
        m.fault_specs = desc.faults
    return m


def case_raw(settings: dict[str, Any], values: np.ndarray) -> tuple[dict[str, Any], float | None]:
    """(rotor file data with the case's values set, the case's speed or None)."""
    from rotor_twin.studies.spec import set_value

    raw = copy.deepcopy(settings["rotor_raw"])
    speed = None
    for path, v in zip(settings["paths"], values, strict=True):
        if path == "speed":
            speed = float(v)
        else:
            set_value(raw, path, float(v))
    return raw, speed


def run_case(settings: dict[str, Any], case_id: int, values: np.ndarray) -> dict[str, Any]:
    """The result row of one case; a case that fails is a row with ``converged`` False and
    ``error`` saying why (a study never stops for one case)."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"case": int(case_id)}
    for col, v in zip(settings["columns"], values, strict=True):
        row[col] = float(v)
    row.update(converged=False, error="")
    try:
        raw, speed = case_raw(settings, values)
        model = _model(raw, settings["rotor_source"])
        speed = model.default_speed_rad_s if speed is None else speed
        if settings["solver"] == "harmonic_balance":
            row.update(_harmonic_balance(model, speed, settings))
        elif settings["solver"] == "diagnosis":
            from rotor_twin.studies.detection import run_detection

            row.update(run_detection(model, speed, settings, case_id))
        else:
            row.update(_newmark(model, speed, settings))
    except (RotorTwinError, ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
        row["error"] = f"{type(exc).__name__}: {exc}"[:500]
    except Exception as exc:  # noqa: BLE001 - a study never stops for one case
        row["error"] = f"unexpected {type(exc).__name__}: {exc}"[:500]
    row["cost_s"] = time.perf_counter() - t0
    return _complete(row, settings)


def output_columns(settings: dict[str, Any]) -> list[str]:
    """The result columns beyond the parameters, in table order."""
    if settings["solver"] == "diagnosis":
        from rotor_twin.studies.detection import COLUMNS

        return list(COLUMNS)
    cols = ["converged", "error", "speed_rad_s"]
    for n in settings["nodes"]:
        for h in range(1, settings["harmonics"] + 1):
            cols.append(f"amp_{h}x_n{n}")
        cols.append(f"max_radius_n{n}")
    cols += ["max_radius", "contact_fraction", "stable", "floquet_max_modulus",
             "iterations", "residual", "cost_s"]
    return cols


def text_columns(settings: dict[str, Any]) -> tuple[str, ...]:
    """The result columns that hold text (the rest are numbers)."""
    if settings["solver"] == "diagnosis":
        from rotor_twin.studies.detection import TEXT_COLUMNS

        return tuple(TEXT_COLUMNS)
    return ()


def _complete(row: dict[str, Any], settings: dict[str, Any]) -> dict[str, Any]:
    """Fill absent outputs with NaN ('' for text; a failed case), so every row has every
    column."""
    text = text_columns(settings)
    for c in output_columns(settings):
        if c not in row:
            row[c] = "" if c in text else np.nan
    if "stable" in row:
        row["stable"] = float(row["stable"]) if row["stable"] is not None else np.nan
    return row


def _major(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Major semi-axis (m) of each harmonic's orbit ellipse."""
    return 0.5 * (np.abs(X + 1j * Y) + np.abs(X - 1j * Y))


def _harmonic_balance(model: RotorModel, speed: float, settings: dict[str, Any]
                      ) -> dict[str, Any]:
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    H = settings["harmonics"]
    sol = steady_state(model, speed, settings["faults"], harmonics=H,
                       stability=settings["stability"], use_cache=False)
    m2 = sol.extra.get("model", model)
    out: dict[str, Any] = {"converged": bool(sol.converged), "speed_rad_s": speed,
                           "iterations": sol.iterations, "residual": sol.residual}
    freqs = sol.frequencies
    orders = np.rint(freqs / speed).astype(int) if speed > 0 else np.zeros(len(freqs), int)
    radii = []
    for n in settings["nodes"]:
        i = m2.node_index(n)
        X, Y = sol.node_harmonics(i)
        amp = _major(X, Y)
        for h in range(1, H + 1):
            sel = orders == h
            out[f"amp_{h}x_n{n}"] = float(amp[sel].sum()) if sel.any() else 0.0
        r = sol.max_radius(i)
        out[f"max_radius_n{n}"] = r
        radii.append(r)
    out["max_radius"] = max(radii)
    out["contact_fraction"] = _hb_contact_fraction(sol, m2, settings)
    if sol.stability is not None:
        out["stable"] = sol.stability.stable
        out["floquet_max_modulus"] = sol.stability.max_modulus
    return out


def _hb_contact_fraction(sol, model: RotorModel, settings: dict[str, Any]) -> float:
    """Fraction of the period with any fault force non-zero."""
    _, objs = resolve_faults(model, settings["faults"], None)
    t = sol.sample_times(256)
    active = np.zeros(len(t), dtype=bool)
    for f in objs:
        q, qd = sol.time_response(t, list(f.dofs))
        theta = t * sol.speed * float(model.speed_ratios[f.rotor])
        force, _, _ = f.evaluate(q, qd, theta, np.full(len(t), sol.speed))
        active |= np.any(force != 0.0, axis=1)
    return float(active.mean())


def _newmark(model: RotorModel, speed: float, settings: dict[str, Any]) -> dict[str, Any]:
    from rotor_twin.solvers.time_response import simulate

    nm = settings["newmark"]
    nodes = settings["nodes"]
    res = simulate(model, speed, float(nm["duration_s"]), faults=settings["faults"],
                   n_modes=nm.get("n_modes"), steps_per_rev=float(nm["steps_per_rev"]),
                   nodes=nodes)
    theta = res.theta[:, 0]
    revs = int(nm.get("revolutions", 10))
    start = theta[-1] - 2 * np.pi * revs
    if theta[0] > start:
        raise ValueError(f"newmark.duration_s {nm['duration_s']} s is shorter than the "
                         f"{revs} revolutions analysed")
    sel = theta > start
    th = theta[sel]
    w = np.gradient(th)
    out: dict[str, Any] = {"converged": True, "speed_rad_s": speed}
    radii = []
    for n in nodes:
        x = res.outputs[sel, res.output_names.index(f"{n}:x")]
        y = res.outputs[sel, res.output_names.index(f"{n}:y")]
        for h in range(1, settings["harmonics"] + 1):
            e = np.exp(-1j * h * th) * w
            X, Y = (e @ x) / (np.pi * revs), (e @ y) / (np.pi * revs)
            out[f"amp_{h}x_n{n}"] = float(_major(np.array(X), np.array(Y)))
        r = float(np.hypot(x, y).max())
        out[f"max_radius_n{n}"] = r
        radii.append(r)
    out["max_radius"] = max(radii)
    c = res.contact[sel]
    out["contact_fraction"] = float(c.any(axis=1).mean()) if c.size else 0.0
    return out
