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
        "load_n": Param(0.0, number(nonnegative=True),
                        "static load the journal carries (N), e.g. its share of the weight"),
        "load_direction_deg": Param(270.0, number(), "direction of that load (deg; 270 = −y)"),
    }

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
        a = math.radians(values["load_direction_deg"])
        p[kernels.OIL_FX] = values["load_n"] * math.cos(a)
        p[kernels.OIL_FY] = values["load_n"] * math.sin(a)
        return [4 * b.node_i, 4 * b.node_i + 1], int(model.node_rotor[b.node_i]), p, b.name

    def static_position(self, speed: float) -> np.ndarray:
        """Journal centre (x, y) in m where the film carries ``load_n`` at ``speed``."""
        v = self.values
        a = math.radians(v["load_direction_deg"])
        load = v["load_n"] * np.array([math.cos(a), math.sin(a)])
        return journal_position(load, v["viscosity_pa_s"], v["radius_m"], v["length_m"],
                                v["clearance_m"], speed)

    def linearised(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and damping (2x2, N/m and N·s/m) about the static position."""
        q = self.static_position(speed)[None]
        _, J, Jd = self.evaluate(q, np.zeros_like(q), 0.0, speed)
        return J[0], Jd[0]
