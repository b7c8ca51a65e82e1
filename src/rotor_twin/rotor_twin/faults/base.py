"""The ``Fault`` base class: validated parameters, packed kernel parameters,
and ``evaluate`` on arrays of instants (see docs/conventions.md, "Fault contract").

A fault kind declares ``SPEC`` (its YAML keys with defaults and checks),
``STRUCTURAL`` (keys that fix where it acts; they cannot change while running)
and ``_pack(model, values) -> (dofs, rotor, params, replaces_bearing)``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from rotor_twin.errors import RotorFileError
from rotor_twin.faults import kernels
from rotor_twin.model.plausibility import fault_parameter_problem

REQUIRED = object()


@dataclass(frozen=True)
class Param:
    """One fault parameter: default (``REQUIRED`` if none), check, description."""

    default: Any
    check: Callable[[Any], str | None]
    doc: str


def number(*, positive: bool = False, nonnegative: bool = False,
           lo: float | None = None, hi: float | None = None) -> Callable[[Any], str | None]:
    """A check for a finite real number with optional bounds (inclusive)."""

    def check(v: Any) -> str | None:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return f"expected a number, got {v!r}"
        if not math.isfinite(v):
            return f"must be finite, got {v!r}"
        if positive and v <= 0:
            return f"must be > 0, got {v!r}"
        if nonnegative and v < 0:
            return f"must be >= 0, got {v!r}"
        if lo is not None and v < lo or hi is not None and v > hi:
            return f"must lie in [{lo}, {hi}], got {v!r}"
        return None

    return check


def integer(v: Any) -> str | None:
    if isinstance(v, bool) or not isinstance(v, int):
        return f"expected an integer, got {v!r}"
    return None


def text(v: Any) -> str | None:
    return None if isinstance(v, str) and v else f"expected a non-empty string, got {v!r}"


def choice(*options: str) -> Callable[[Any], str | None]:
    def check(v: Any) -> str | None:
        return None if v in options else f"expected one of {', '.join(options)}, got {v!r}"

    return check


class Fault(ABC):
    """A malfunction force ``f_nl(q, q', θ, Ω)`` acting on a few global DOFs."""

    kind: ClassVar[str] = ""
    kind_code: ClassVar[int] = 0
    SPEC: ClassVar[dict[str, Param]] = {}
    STRUCTURAL: ClassVar[tuple[str, ...]] = ()

    def __init__(self, model: Any, name: str, values: dict[str, Any], active: bool = True):
        self.name = str(name)
        self._model = model
        self.values = self._validate(dict(values))
        self.active = self._check_active(active)
        dofs, rotor, params, replaces = self._pack(model, self.values)
        self.dofs = np.asarray(dofs, dtype=np.int64)
        self.rotor = int(rotor)
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self.replaces_bearing: str | None = replaces

    # --- validation -----------------------------------------------------
    def _fail(self, key: str | None, problem: str) -> None:
        entry = f"faults.{self.name}" + (f".{key}" if key else "")
        raise RotorFileError(getattr(self._model, "source", "<model>"), entry, problem)

    def _check_active(self, active: Any) -> bool:
        if not isinstance(active, (bool, np.bool_)):
            self._fail("active", f"expected true or false, got {active!r}")
        return bool(active)

    def _validate(self, values: dict[str, Any]) -> dict[str, Any]:
        unknown = sorted(set(values) - set(self.SPEC))
        if unknown:
            self._fail(unknown[0], f"unknown key for a {self.kind} fault (allowed: "
                       f"{', '.join(sorted(self.SPEC))})")
        out: dict[str, Any] = {}
        for key, p in self.SPEC.items():
            if key not in values:
                if p.default is REQUIRED:
                    self._fail(None, f"missing required key {key!r} ({p.doc})")
                out[key] = p.default
                continue
            v = values[key]
            if v is None and p.default is not REQUIRED:
                out[key] = None
                continue
            problem = p.check(v) or fault_parameter_problem(key, v)[0]  # plausible too
            if problem:
                self._fail(key, problem)
            out[key] = v
        self._check_together(out)
        return out

    def _check_together(self, values: dict[str, Any]) -> None:  # noqa: B027 - optional hook
        """Checks that involve several keys (override in kinds; none by default)."""

    @abstractmethod
    def _pack(self, model: Any, values: dict[str, Any]) -> tuple:
        """Where the fault acts and its kernel parameters, from validated values."""

    # --- run-time changes -----------------------------------------------
    def set_params(self, **kw: Any) -> None:
        """Change parameters (and ``active``) while a simulation runs.

        Validated like the file; the packed ``params`` array is updated in
        place so a compiled loop holding it sees the change. Keys that say
        where the fault acts (``STRUCTURAL``) cannot change: make a new fault.
        """
        if "active" in kw:
            active = self._check_active(kw.pop("active"))
        else:
            active = self.active
        for key, value in kw.items():
            if key in self.STRUCTURAL and value != self.values.get(key):
                self._fail(key, "cannot change while running (it fixes where the fault "
                           "acts); remove the fault and make a new one")
        values = self._validate({**{k: v for k, v in self.values.items() if v is not None},
                                 **kw})
        params = self._pack(self._model, values)[2]
        self.values = values
        self.params[:] = params
        self.active = active

    def describe(self) -> dict[str, Any]:
        """Plain-data summary (for logs, CLI JSON and ROS messages)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "active": self.active,
            "rotor": self.rotor,
            "dofs": [self._model.dof_names[d] for d in self.dofs],
            "replaces_bearing": self.replaces_bearing,
            "params": {k: v for k, v in self.values.items() if v is not None},
        }

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, active={self.active})"

    # --- evaluation -------------------------------------------------------
    @property
    def n_local(self) -> int:
        return len(self.dofs)

    def evaluate(
        self, q: np.ndarray, qd: np.ndarray, theta: np.ndarray, speed: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Force and Jacobians on N instants.

        ``q, qd`` [N, n_local] (the fault's local DOFs, i.e. ``q_global[:, dofs]``),
        ``theta, speed`` [N] (or scalars). Returns ``f`` [N, n_local],
        ``∂f/∂q`` and ``∂f/∂q'`` [N, n_local, n_local]; zeros when inactive.
        """
        # fresh writable C arrays: one compiled signature whatever the caller passes
        q = np.array(q, dtype=np.float64, order="C", ndmin=2)
        qd = np.array(qd, dtype=np.float64, order="C", ndmin=2)
        n_inst, n = q.shape
        if n != self.n_local or qd.shape != q.shape:
            raise ValueError(f"fault {self.name}: q and qd must be [N, {self.n_local}], "
                             f"got {q.shape} and {qd.shape}")
        theta = np.array(np.broadcast_to(theta, (n_inst,)), dtype=np.float64)
        speed = np.array(np.broadcast_to(speed, (n_inst,)), dtype=np.float64)
        f, J, Jd = kernels.empty_outputs(n_inst, n)
        if self.active:
            kernels.fault_eval_many(self.kind_code, self.params, q, qd, theta, speed, f, J, Jd)
        return f, J, Jd

    def global_force(self, q: np.ndarray, qd: np.ndarray, theta: float,
                     speed: float) -> np.ndarray:
        """Force on the full DOF vector at one instant (convenience, allocates)."""
        f, _, _ = self.evaluate(q[self.dofs], qd[self.dofs], theta, speed)
        out = np.zeros(len(q))
        out[self.dofs] = f[0]
        return out
