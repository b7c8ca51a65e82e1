"""Rotor–stator rub at a node: full annular and partial (stator arc)."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from rotor_twin.faults import kernels
from rotor_twin.faults.base import REQUIRED, Fault, Param, integer, number


def node_dofs(fault: Fault, model: Any, key: str = "node") -> tuple[int, int]:
    """(0-based node index, rotor index) of a user node, or a clear error."""
    try:
        i = model.node_index(fault.values.get(key, key))
    except KeyError as e:
        fault._fail(key, str(e.args[0]))
    return i, int(model.node_rotor[i])


def shaft_radius_at(model: Any, node: int) -> float:
    """Largest outer radius of the shaft elements meeting at node ``node`` (0-based)."""
    r = [e.od_m / 2 for e in model.elements if node in (e.node_i, e.node_j)]
    return max(r) if r else 0.0


ARC_EDGE_DEG = 5.0  # default smoothing of a partial rub's arc edges (deg)


class Rub(Fault):
    """Full annular rub: penalty contact kc(r − δ) with Coulomb friction μ Fn
    opposing the relative surface velocity R Ω + whirl (docs/faults.md)."""

    kind = "rub"
    kind_code = kernels.KIND_RUB
    STRUCTURAL = ("node",)
    SPEC: ClassVar[dict[str, Param]] = {
        "node": Param(REQUIRED, integer, "user node number of the rub"),
        "clearance_m": Param(REQUIRED, number(nonnegative=True), "radial clearance δ (m)"),
        "contact_stiffness_n_per_m": Param(REQUIRED, number(positive=True),
                                           "penalty contact stiffness kc (N/m)"),
        "friction": Param(0.0, number(nonnegative=True), "Coulomb friction coefficient μ"),
        "radius_m": Param(None, number(positive=True),
                          "shaft radius at the contact (m); default: the shaft's there"),
        "contact_damping_n_s_per_m": Param(0.0, number(nonnegative=True),
                                           "contact damping on the normal velocity (N·s/m)"),
        "friction_velocity_scale_m_per_s": Param(
            0.0, number(nonnegative=True),
            "tanh regularisation of sign(v) with this velocity scale; 0: sharp sign"),
    }

    def _arc(self, values: dict[str, Any]) -> tuple[float, float, float]:
        return 0.0, 2.0 * math.pi, 0.0

    def contact_margin(self, q: np.ndarray) -> np.ndarray:
        """Signed distance (m) of states ``q`` [N, 2] from the contact onset: > 0 where
        the contact law acts (r > δ), < 0 with the gap. A continuation locates the
        onset (grazing) where the largest margin over a period crosses zero."""
        q = np.atleast_2d(q)
        return np.hypot(q[:, 0], q[:, 1]) - self.params[kernels.RUB_DELTA]

    def _pack(self, model: Any, values: dict[str, Any]) -> tuple:
        i, rotor = node_dofs(self, model)
        radius = values["radius_m"]
        if radius is None:
            radius = shaft_radius_at(model, i)
            if radius <= 0:
                self._fail("radius_m", "no shaft element at this node: give radius_m")
        p = np.zeros(kernels.RUB_NPARAMS)
        p[kernels.RUB_KC] = values["contact_stiffness_n_per_m"]
        p[kernels.RUB_DELTA] = values["clearance_m"]
        p[kernels.RUB_MU] = values["friction"]
        p[kernels.RUB_RADIUS] = radius
        p[kernels.RUB_CC] = values["contact_damping_n_s_per_m"]
        p[kernels.RUB_VEPS] = values["friction_velocity_scale_m_per_s"]
        p[kernels.RUB_ARC0], p[kernels.RUB_ARCW], p[kernels.RUB_EDGE] = self._arc(values)
        return [4 * i, 4 * i + 1], rotor, p, None


class PartialRub(Rub):
    """Partial rub: the rub law active only while the whirl angle
    φ = atan2(y, x) lies in the stator arc [arc_start_deg, arc_end_deg]
    (degrees from x toward y; an arc with end < start wraps through 0).

    The arc edges are smoothed over ``arc_edge_deg`` (cubic smoothstep centred
    on each edge): the force is then continuous in φ, so the implicit step has a
    solution when the orbit crosses an edge; 0 gives the sharp indicator."""

    kind = "partial_rub"
    kind_code = kernels.KIND_PARTIAL_RUB
    SPEC: ClassVar[dict[str, Param]] = {
        **Rub.SPEC,
        "arc_start_deg": Param(REQUIRED, number(lo=0.0, hi=360.0), "arc start (deg)"),
        "arc_end_deg": Param(REQUIRED, number(lo=0.0, hi=360.0), "arc end (deg)"),
        "arc_edge_deg": Param(ARC_EDGE_DEG, number(nonnegative=True),
                              "angular width over which each arc edge is smoothed (deg); "
                              "0: sharp edges"),
    }

    def _check_together(self, values: dict[str, Any]) -> None:
        if values["arc_start_deg"] % 360.0 == values["arc_end_deg"] % 360.0 and not (
            values["arc_start_deg"] == 0.0 and values["arc_end_deg"] == 360.0
        ):
            self._fail("arc_end_deg", "the arc is empty (start == end); use 0 and 360 for a "
                       "full ring, or kind rub")
        width = self._width(values)
        limit = min(width, 360.0 - width)
        if width < 360.0 and values["arc_edge_deg"] > limit:
            self._fail("arc_edge_deg", f"must be at most {limit:g} deg for an arc of "
                       f"{width:g} deg (the smoothed edges would overlap)")

    @staticmethod
    def _width(values: dict[str, Any]) -> float:
        a0, a1 = values["arc_start_deg"], values["arc_end_deg"]
        return a1 - a0 if a1 > a0 else a1 - a0 + 360.0

    def _arc(self, values: dict[str, Any]) -> tuple[float, float, float]:
        return (math.radians(values["arc_start_deg"] % 360.0),
                math.radians(self._width(values)), math.radians(values["arc_edge_deg"]))

    def contact_margin(self, q: np.ndarray) -> np.ndarray:
        """As :meth:`Rub.contact_margin`, inside the (smoothed) arc only: the smaller of
        the radial margin and the arc length (m) into the arc's window."""
        q = np.atleast_2d(q)
        r = np.hypot(q[:, 0], q[:, 1])
        p = self.params
        a0, width, edge = p[kernels.RUB_ARC0], p[kernels.RUB_ARCW], p[kernels.RUB_EDGE]
        radial = r - p[kernels.RUB_DELTA]
        if width >= 2 * math.pi:
            return radial
        span = width + edge  # where the window is > 0
        d = np.mod(np.arctan2(q[:, 1], q[:, 0]) - a0 + 0.5 * edge, 2 * math.pi)
        inside = np.where(d < span, np.minimum(d, span - d),
                          -np.minimum(d - span, 2 * math.pi - d))
        return np.minimum(radial, r * inside)
