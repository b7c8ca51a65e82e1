"""Which faults a solver runs with, and the model they act on (one resolver for the time
domain, the harmonic balance and the CLI)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rotor_twin.faults.base import Fault
from rotor_twin.faults.registry import build_faults
from rotor_twin.model.assembly import RotorModel


def file_faults(model: RotorModel) -> list[str]:
    """Names of the faults the rotor file marks active, in file order."""
    return [s.name for s in model.fault_specs if s.active]


def resolve_faults(model: RotorModel, faults: Sequence[str | Fault],
                   overrides: dict[str, dict[str, Any]] | None = None
                   ) -> tuple[RotorModel, list[Fault]]:
    """(model without the bearings the faults replace, the active fault objects).

    ``faults``: rotor-file fault names, built and switched on (``overrides[name]``:
    keys replacing the file's, e.g. a contact stiffness), and fault objects, taken as
    given; names first, in the order given. No faults: ``[]``; the file's active ones:
    :func:`file_faults`. Inactive faults are left out: they exert no force, and one that
    replaces a bearing (an oil film) must not remove it.
    """
    if faults is None or isinstance(faults, str):
        raise TypeError("faults must be a sequence of fault names or objects "
                        f"(got {faults!r}; the rotor file's active faults: file_faults(model))")
    names = [f for f in faults if isinstance(f, str)]
    objs = [f for f in faults if not isinstance(f, str)]
    if names:
        ov = {n: {"active": True, **(overrides or {}).get(n, {})} for n in names}
        objs = list(build_faults(model, names, overrides=ov)) + objs
    objs = [f for f in objs if f.active]
    replaced = sorted({r for f in objs for r in _replaced(f)})
    if replaced:
        model = model.without_bearings(replaced)
    return model, objs


def _replaced(fault: Fault) -> list[str]:
    r = fault.replaces_bearing
    return [] if not r else [r] if isinstance(r, str) else list(r)
