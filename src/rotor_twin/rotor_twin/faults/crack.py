"""Breathing transverse crack in a shaft element.

Stiffness reduction (β) from the open crack's remaining cross-section
(centroidal second moments of a circle minus a circular segment, as in
Al-Shudeifat & Butcher, J. Sound Vib. 330 (2011) 526-544), applied over a
weakened zone of length ``zone_length_m`` in series with the sound rest of the
element (flexibility addition under a uniform moment). Equations: docs/faults.md.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from rotor_twin.faults import kernels
from rotor_twin.faults.base import REQUIRED, Fault, Param, choice, number, text

MAX_DEPTH_RATIO = 0.5


def cracked_section_moments(depth_ratio: float, radius: float = 1.0) -> tuple[float, float]:
    """Centroidal second moments of area (m⁴) of a solid circular section of
    radius ``radius`` with an open straight crack of depth ``a = depth_ratio·D``.

    Returns ``(I_xi, I_eta)``: ``I_xi`` for bending that moves the section along
    the crack's normal ξ (the weak direction), ``I_eta`` along the crack front.
    """
    R = radius
    d = R - 2.0 * R * depth_ratio  # the crack face lies at ξ = d
    alpha = math.acos(max(-1.0, min(1.0, d / R)))  # half-angle of the removed segment
    sa, ca = math.sin(alpha), math.cos(alpha)
    a_seg = R * R * (alpha - sa * ca)
    s_seg = 2.0 / 3.0 * R**3 * sa**3  # first moment of the segment about the η axis
    i_xx_seg = R**4 / 4.0 * (alpha - sa * ca + 2.0 * sa**3 * ca)  # ∫ξ² dA
    i_yy_seg = R**4 / 12.0 * (3.0 * alpha - 3.0 * sa * ca - 2.0 * sa**3 * ca)  # ∫η² dA
    i0 = math.pi * R**4 / 4.0
    area = math.pi * R * R - a_seg
    xi_c = -s_seg / area
    i_xi = i0 - i_xx_seg - area * xi_c * xi_c
    i_eta = i0 - i_yy_seg
    return i_xi, i_eta


def stiffness_reduction(depth_ratio: float, zone_ratio: float = 1.0) -> tuple[float, float]:
    """Fractions ``(β_ξ, β_η)`` by which the open crack lowers the element's
    bending stiffness, for a weakened zone of ``zone_ratio`` of the element:
    ``k/k0 = 1 / (1 + zone_ratio (I0/I_c − 1))``."""
    i0 = math.pi / 4.0
    i_xi, i_eta = cracked_section_moments(depth_ratio)
    out = []
    for ic in (i_xi, i_eta):
        out.append(1.0 - 1.0 / (1.0 + zone_ratio * (i0 / ic - 1.0)))
    return out[0], out[1]


class Crack(Fault):
    """Breathing crack: ``f = ΔK(θ) q_e`` on the cracked element's 8 DOFs."""

    kind = "crack"
    kind_code = kernels.KIND_CRACK
    STRUCTURAL = ("nodes", "element")
    SPEC: ClassVar[dict[str, Param]] = {
        "nodes": Param(None, lambda v: None if isinstance(v, list) and len(v) == 2
                       and all(isinstance(n, int) and not isinstance(n, bool) for n in v)
                       else f"expected two user node numbers [i, j], got {v!r}",
                       "user nodes [i, j] of the cracked element"),
        "element": Param(None, text, "segment label of the cracked element"),
        "depth_ratio": Param(REQUIRED, number(lo=0.0, hi=MAX_DEPTH_RATIO),
                             "crack depth over shaft diameter a/D"),
        "model": Param("switching", choice("switching", "cosine"), "breathing model"),
        "angle_offset_deg": Param(0.0, number(), "crack normal's angle on the shaft "
                                  "(deg from the shaft's θ = 0 reference)"),
        "open_direction_deg": Param(270.0, number(), "fixed-frame direction the crack "
                                    "normal faces when fully open (deg; 270 = −y, weight)"),
        "zone_length_m": Param(None, number(positive=True), "length of the weakened zone "
                               "(m); default min(D, element length)"),
    }

    def _check_together(self, values: dict[str, Any]) -> None:
        if (values["nodes"] is None) == (values["element"] is None):
            self._fail(None, "give the cracked element either as nodes: [i, j] or as "
                       "element: <segment label> (exactly one)")

    def _find_element(self, model: Any, values: dict[str, Any]) -> Any:
        if values["nodes"] is not None:
            try:
                i, j = (model.node_index(n) for n in values["nodes"])
            except KeyError as e:
                self._fail("nodes", str(e.args[0]))
            for el in model.elements:
                if {el.node_i, el.node_j} == {i, j}:
                    return el
            self._fail("nodes", f"no shaft element joins nodes {values['nodes'][0]} and "
                       f"{values['nodes'][1]}")
        found = [el for el in model.elements if el.label == values["element"]]
        if not found:
            labels = sorted({el.label for el in model.elements})
            self._fail("element", f"no shaft element labelled {values['element']!r} "
                       f"(labels: {', '.join(labels[:8])}{' ...' if len(labels) > 8 else ''})")
        if len(found) > 1:
            self._fail("element", f"segment {values['element']!r} is subdivided into "
                       f"{len(found)} elements; name one with nodes: [i, j]")
        return found[0]

    def _pack(self, model: Any, values: dict[str, Any]) -> tuple:
        el = self._find_element(model, values)
        self.element = el
        if el.id_m > 0:
            self._fail("nodes" if values["nodes"] is not None else "element",
                       "the crack model needs a solid section; this element is hollow "
                       f"(inner diameter {el.id_m} m)")
        zone = values["zone_length_m"]
        zone = min(el.od_m, el.length_m) if zone is None else zone
        if zone > el.length_m:
            self._fail("zone_length_m", f"{zone} m is longer than the element "
                       f"({el.length_m} m)")
        b_xi, b_eta = stiffness_reduction(values["depth_ratio"], zone / el.length_m)
        p = np.zeros(kernels.CRACK_NPARAMS)
        p[kernels.CRACK_MODEL] = (kernels.CRACK_SWITCHING if values["model"] == "switching"
                                  else kernels.CRACK_COSINE)
        p[kernels.CRACK_BXI] = b_xi
        p[kernels.CRACK_BETA] = b_eta
        p[kernels.CRACK_OFFSET] = math.radians(values["angle_offset_deg"])
        p[kernels.CRACK_OPEN] = math.radians(values["open_direction_deg"])
        p[kernels.CRACK_KPLANE:] = np.asarray(el.K_plane, dtype=float).ravel()
        return el.dofs, el.rotor, p, None

    def delta_stiffness(self, theta: float) -> np.ndarray:
        """ΔK(θ) (8x8) on ``dofs`` at shaft angle θ."""
        z = np.zeros((1, 8))
        return self.evaluate(z, z, theta, 0.0)[1][0]
