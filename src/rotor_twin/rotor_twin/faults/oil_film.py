"""Short-bearing (Ocvirk) oil film replacing a linear bearing.

Half-Sommerfeld (Gümbel) π-film whose boundary moves with the squeeze velocity,
closed-form forces; the journal is the bearing's rotor node, the bearing shell is
ground. Equations: docs/faults.md.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from rotor_twin.faults import kernels
from rotor_twin.faults.base import REQUIRED, Fault, Param, number, text
from rotor_twin.model.fluid_film import (  # noqa: F401 - the closed forms, re-exported
    attitude_angle,
    journal_position,
    ocvirk_load,
    static_eccentricity,
)


class OilFilm(Fault):
    """Ocvirk short-bearing oil film at a linear bearing's node (replacing it)."""

    kind = "oil_film"
    kind_code = kernels.KIND_OIL_FILM
    STRUCTURAL = ("bearing",)
    SPEC: ClassVar[dict[str, Param]] = {
        "bearing": Param(REQUIRED, text, "name of the linear bearing it replaces"),
        "radius_m": Param(REQUIRED, number(positive=True), "journal radius R (m)"),
        "length_m": Param(REQUIRED, number(positive=True), "bearing length L (m)"),
        "clearance_m": Param(REQUIRED, number(positive=True), "radial clearance C (m)"),
        "viscosity_pa_s": Param(REQUIRED, number(positive=True), "dynamic viscosity μ (Pa·s)"),
        "load_n": Param(None, number(nonnegative=True),
                        "static load the journal carries (N); default: the bearing's "
                        "reaction in the static analysis under gravity"),
        "load_direction_deg": Param(None, number(),
                                    "direction of that load (deg from x toward y; default: "
                                    "gravity's, 270 = −y)"),
    }

    def _check_together(self, values: dict[str, Any]) -> None:
        if values["load_n"] is None and values["load_direction_deg"] is not None:
            self._fail("load_direction_deg", "give load_n with it (without load_n the load "
                       "and its direction come from the static analysis)")

    def load_vector(self) -> np.ndarray:
        """The static load on the journal (N, x and y) the film carries."""
        return np.array([self.params[kernels.OIL_FX], self.params[kernels.OIL_FY]])

    def _pack(self, model: Any, values: dict[str, Any]) -> tuple:
        try:
            b = model.bearing(values["bearing"])
        except KeyError as e:
            self._fail("bearing", str(e.args[0]))
        if b.node_j is not None:
            self._fail("bearing", f"bearing {b.name!r} joins two shafts; the oil film "
                       "supports journals on ground bearings only")
        R, L, C = values["radius_m"], values["length_m"], values["clearance_m"]
        if C >= R:
            self._fail("clearance_m", f"clearance {C} m is not smaller than the journal "
                       f"radius {R} m")
        p = np.zeros(kernels.OIL_NPARAMS)
        p[kernels.OIL_K] = values["viscosity_pa_s"] * R * L**3 / (4 * C * C)
        p[kernels.OIL_C] = C
        if values["load_n"] is None:  # the bearing's share of the weight
            p[kernels.OIL_FX:kernels.OIL_FY + 1] = _static_load(model, b.name)
        else:
            d = values["load_direction_deg"]
            if d is None:
                g = getattr(model, "gravity_m_s2", None)
                a = (math.atan2(g[1], g[0]) if g is not None and np.any(g)
                     else math.radians(270.0))
            else:
                a = math.radians(d)
            p[kernels.OIL_FX] = values["load_n"] * math.cos(a)
            p[kernels.OIL_FY] = values["load_n"] * math.sin(a)
        return [4 * b.node_i, 4 * b.node_i + 1], int(model.node_rotor[b.node_i]), p, b.name

    def static_position(self, speed: float) -> np.ndarray:
        """Journal centre (x, y) in m where the film carries its load at ``speed``."""
        v = self.values
        return journal_position(self.load_vector(), v["viscosity_pa_s"], v["radius_m"],
                                v["length_m"], v["clearance_m"], speed)

    def linearised(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and damping (2x2, N/m and N·s/m) about the static position."""
        q = self.static_position(speed)[None]
        _, J, Jd = self.evaluate(q, np.zeros_like(q), 0.0, speed)
        return J[0], Jd[0]


def _static_load(model: Any, bearing: str) -> np.ndarray:
    """Load (N, x and y) on the journal of ``bearing``: minus the bearing's reaction in the
    rotor's static deflection under gravity (the bearing as the file gives it)."""
    q = model.static_deflection()
    return -model.bearing_reactions(q)[bearing]
