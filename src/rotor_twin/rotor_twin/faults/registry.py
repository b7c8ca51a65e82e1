"""Faults from the rotor file (``faults:``) or made at run time."""

from __future__ import annotations

from typing import Any

from rotor_twin.errors import RotorFileError
from rotor_twin.faults.base import Fault
from rotor_twin.faults.crack import Crack
from rotor_twin.faults.oil_film import OilFilm
from rotor_twin.faults.rub import PartialRub, Rub

FAULT_KINDS: dict[str, type[Fault]] = {cls.kind: cls for cls in (Rub, PartialRub, Crack, OilFilm)}


def make_fault(model: Any, name: str, kind: str, params: dict[str, Any]) -> Fault:
    """A fault of ``kind`` (rub, partial_rub, crack, oil_film) named ``name``;
    ``params`` are the YAML keys, optionally with ``active`` (default true)."""
    if kind not in FAULT_KINDS:
        raise RotorFileError(getattr(model, "source", "<model>"), f"faults.{name}.kind",
                             f"unknown fault kind {kind!r} (known: {', '.join(FAULT_KINDS)})")
    params = dict(params)
    active = params.pop("active", True)
    params.pop("kind", None)
    return FAULT_KINDS[kind](model, name, params, active)


def build_faults(model: Any, names: list[str] | None = None,
                 overrides: dict[str, dict[str, Any]] | None = None) -> list[Fault]:
    """Faults declared in the model's rotor file.

    ``names``: only these (default: all, in file order); ``overrides``: per
    fault name, keys replacing the file's (e.g. ``{"rub": {"active": True}}``).
    """
    specs = {s.name: s for s in model.fault_specs}
    overrides = overrides or {}
    for n in list(names or []) + list(overrides):
        if n not in specs:
            raise RotorFileError(model.source, f"faults.{n}",
                                 f"no fault named {n!r} in the rotor file (faults: "
                                 f"{', '.join(specs) or 'none'})")
    chosen = list(specs) if names is None else list(names)
    out = []
    for n in chosen:
        s = specs[n]
        params = {**s.params, "active": s.active, **overrides.get(n, {})}
        out.append(make_fault(model, n, s.kind, params))
    return out
