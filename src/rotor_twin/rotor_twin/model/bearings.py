"""Bearing and seal coefficients that depend on speed.

A :class:`CoefficientTable` holds the eight coefficients ``kxx kxy kyx kyy`` (N/m) and
``cxx cxy cyx cyy`` (N·s/m) at a list of journal speeds (rad/s: the spin speed of the
rotor that owns the bearing's node) and interpolates between them:

- ``pchip`` (default): monotone piecewise-cubic Hermite interpolation (Fritsch–Carlson,
  as ROSS 3 and most rotordynamics codes): continuous slope, and between two table values
  it never leaves their range, so a coefficient that changes sign or levels off is not
  made to overshoot;
- ``linear``: straight lines between the points.

Outside the table's speed range the coefficients are not extrapolated: ``outside:
refuse`` (default) raises :class:`SpeedOutOfRangeError` naming the bearing and its range,
``outside: hold`` keeps the end values (a bearing that is known to level off).

:class:`SpeedDependentSupports` is what the solvers use: on the few DOFs of the table
bearings, ``K(Ω) = K_ref + P ΔK(Ω) Pᵀ`` and ``C(Ω) = C_ref + P ΔC(Ω) Pᵀ`` relative to the
model's matrices (evaluated at ``RotorModel.bearing_speed_rad_s``), so a speed change
updates a small block (exactly) instead of rebuilding the model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from rotor_twin.errors import UserError

COEFFICIENT_NAMES = ("kxx", "kxy", "kyx", "kyy", "cxx", "cxy", "cyx", "cyy")
INTERPOLATIONS = ("pchip", "linear")
OUTSIDE_POLICIES = ("refuse", "hold")


class SpeedOutOfRangeError(UserError, ValueError):
    """A speed outside a bearing table's range (with ``outside: refuse``)."""


@dataclass(frozen=True, eq=False)
class CoefficientTable:
    """Eight bearing coefficients over journal speed (rad/s), interpolated."""

    bearing: str  # name, for messages
    speeds_rad_s: np.ndarray  # (n,) strictly increasing
    values: np.ndarray  # (n, 8) in COEFFICIENT_NAMES order
    interpolation: str = "pchip"
    outside: str = "refuse"
    origin: str = "table"  # "table" (typed in) or "fluid_film" (generated)
    info: dict = field(default_factory=dict)  # e.g. eccentricity per speed of a film table

    def __post_init__(self):
        s = np.asarray(self.speeds_rad_s, dtype=float)
        v = np.asarray(self.values, dtype=float).reshape(len(s), 8)
        if s.size < 2 or np.any(np.diff(s) <= 0):
            raise ValueError("a coefficient table needs two or more increasing speeds")
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation must be one of {INTERPOLATIONS}")
        if self.outside not in OUTSIDE_POLICIES:
            raise ValueError(f"outside must be one of {OUTSIDE_POLICIES}")
        object.__setattr__(self, "speeds_rad_s", s)
        object.__setattr__(self, "values", v)
        s.setflags(write=False)
        v.setflags(write=False)
        if self.interpolation == "pchip":
            object.__setattr__(self, "_pchip", PchipInterpolator(s, v, axis=0,
                                                                  extrapolate=False))
            object.__setattr__(self, "_dpchip", self._pchip.derivative())
            object.__setattr__(self, "_pc", np.ascontiguousarray(self._pchip.c))

    @property
    def speed_range(self) -> tuple[float, float]:
        return float(self.speeds_rad_s[0]), float(self.speeds_rad_s[-1])

    def _inside(self, speed: np.ndarray) -> np.ndarray:
        lo, hi = self.speed_range
        tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
        out = (speed < lo - tol) | (speed > hi + tol)
        if np.any(out) and self.outside == "refuse":
            bad = float(np.asarray(speed)[out].flat[0])
            raise SpeedOutOfRangeError(
                f"bearing {self.bearing!r}: journal speed {bad:g} rad/s is outside its "
                f"coefficient table ({lo:g}..{hi:g} rad/s); analyse within the table's "
                "range, extend the table, or set outside: hold to keep the end values")
        return np.clip(speed, lo, hi)

    def coefficients(self, speed: float | np.ndarray) -> np.ndarray:
        """The 8 coefficients at ``speed`` (rad/s): (8,) for a scalar, (N, 8) for N speeds."""
        w = np.asarray(speed, dtype=float)
        if w.ndim == 0:
            return self._one(float(w))
        s = self._inside(np.atleast_1d(w))
        if self.interpolation == "pchip":
            out = self._pchip(s)
        else:
            out = np.stack([np.interp(s, self.speeds_rad_s, self.values[:, k])
                            for k in range(8)], axis=-1)
        return out[0] if w.ndim == 0 else out

    def _one(self, speed: float) -> np.ndarray:
        """:meth:`coefficients` at one speed without the array machinery (solvers call
        it per condensation)."""
        sp = self.speeds_rad_s
        lo, hi = sp[0], sp[-1]
        if not lo <= speed <= hi:
            speed = float(self._inside(np.array([speed]))[0])
        i = min(max(int(np.searchsorted(sp, speed, side="right")) - 1, 0), len(sp) - 2)
        t = speed - sp[i]
        if self.interpolation == "pchip":
            c = self._pc[:, i, :]  # (4, 8), highest power first
            return ((c[0] * t + c[1]) * t + c[2]) * t + c[3]
        return self.values[i] + (self.values[i + 1] - self.values[i]) * (t / (sp[i + 1] - sp[i]))

    def derivative(self, speed: float) -> np.ndarray:
        """d(coefficients)/d(journal speed) (8,) at ``speed``; 0 where held constant."""
        lo, hi = self.speed_range
        w = float(self._inside(np.atleast_1d(float(speed)))[0])
        if float(speed) < lo or float(speed) > hi:  # held at an end value
            return np.zeros(8)
        if self.interpolation == "pchip":
            return np.asarray(self._dpchip(w), dtype=float).reshape(8)
        s = self.speeds_rad_s
        i = int(np.clip(np.searchsorted(s, w, side="right") - 1, 0, len(s) - 2))
        return (self.values[i + 1] - self.values[i]) / (s[i + 1] - s[i])

    def matrices(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """(K, C) 2x2 on (x, y) at ``speed``."""
        v = self.coefficients(float(speed))
        return v[:4].reshape(2, 2).copy(), v[4:].reshape(2, 2).copy()

    def to_dict(self) -> dict:
        out = {"bearing": self.bearing, "origin": self.origin,
               "interpolation": self.interpolation, "outside": self.outside,
               "speeds_rad_s": self.speeds_rad_s.tolist()}
        for k, name in enumerate(COEFFICIENT_NAMES):
            out[name] = self.values[:, k].tolist()
        out.update({k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v)
                    for k, v in self.info.items()})
        return out


def bearing_block(K2: np.ndarray, two_nodes: bool) -> np.ndarray:
    """2x2 coefficients as the block on the bearing's DOFs (4x4 between two nodes)."""
    return np.block([[K2, -K2], [-K2, K2]]) if two_nodes else K2


@dataclass
class SpeedDependentSupports:
    """The table bearings of a model as a small block on their DOFs.

    ``dofs`` (global, sorted) are the x, y DOFs of the table bearings' nodes;
    :meth:`blocks` gives ``ΔK, ΔC`` (r×r) with ``K(Ω) = K_ref + ΔK`` on those DOFs
    (C includes β0·ΔK when the Rayleigh damping takes in the bearings).
    """

    dofs: np.ndarray
    # (table, local indices, joins two nodes, |speed ratio| of its rotor)
    tables: list[tuple[CoefficientTable, np.ndarray, bool, float]]
    K_ref: np.ndarray  # (r, r) table-bearing stiffness at the reference speed
    C_ref: np.ndarray
    beta0: float  # Rayleigh share added to C (0 unless damping.include_bearings)
    reference_speed_rad_s: float

    def __post_init__(self):
        # per table: flat positions in the r×r block, which of its 4 coefficients each
        # entry takes and with which sign (a bearing between two nodes: [[k, −k], [−k, k]])
        r = len(self.dofs)
        self._scatter = []
        for _, loc, two, _ in self.tables:
            n = 4 if two else 2
            a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
            flat = (np.asarray(loc)[a] * r + np.asarray(loc)[b]).ravel()
            pick = (2 * (a % 2) + (b % 2)).ravel()
            sign = np.where((a // 2) == (b // 2), 1.0, -1.0).ravel()
            self._scatter.append((flat, pick, sign))

    @property
    def size(self) -> int:
        return len(self.dofs)

    def absolute(self, speed_ref: float) -> tuple[np.ndarray, np.ndarray]:
        """Table-bearing K and C (r×r) at reference speed ``speed_ref``."""
        r = self.size
        K, C = np.zeros(r * r), np.zeros(r * r)
        for (tab, _, _, ratio), (flat, pick, sign) in zip(self.tables, self._scatter,
                                                          strict=True):
            v = tab.coefficients(ratio * float(speed_ref))
            K[flat] += sign * v[pick]
            C[flat] += sign * v[4 + pick]
        K, C = K.reshape(r, r), C.reshape(r, r)
        return K, C + self.beta0 * K

    def blocks(self, speed_ref: float) -> tuple[np.ndarray, np.ndarray]:
        """(ΔK, ΔC) relative to the model's matrices, at reference speed ``speed_ref``."""
        K, C = self.absolute(speed_ref)
        return K - self.K_ref, C - self.C_ref

    def blocks_many(self, speeds_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ΔK, ΔC) for N reference speeds at once, (N, r, r) each."""
        w = np.asarray(speeds_ref, dtype=float)
        r = self.size
        K = np.zeros((len(w), r, r))
        C = np.zeros((len(w), r, r))
        for tab, loc, two, ratio in self.tables:
            v = tab.coefficients(ratio * w)  # (N, 8)
            Kb, Cb = v[:, :4].reshape(-1, 2, 2), v[:, 4:].reshape(-1, 2, 2)
            if two:
                Kb = np.block([[Kb, -Kb], [-Kb, Kb]])
                Cb = np.block([[Cb, -Cb], [-Cb, Cb]])
            K[:, loc[:, None], loc[None, :]] += Kb
            C[:, loc[:, None], loc[None, :]] += Cb
        C = C + self.beta0 * K
        return K - self.K_ref[None], C - self.C_ref[None]

    def blocks_dspeed(self, speed_ref: float) -> tuple[np.ndarray, np.ndarray]:
        """∂(ΔK, ΔC)/∂Ω_ref."""
        r = self.size
        dK, dC = np.zeros((r, r)), np.zeros((r, r))
        for tab, loc, two, ratio in self.tables:
            d = tab.derivative(ratio * speed_ref) * ratio
            dK[np.ix_(loc, loc)] += bearing_block(d[:4].reshape(2, 2), two)
            dC[np.ix_(loc, loc)] += bearing_block(d[4:].reshape(2, 2), two)
        return dK, dC + self.beta0 * dK

    def check(self, speeds_ref) -> None:
        """Raise :class:`SpeedOutOfRangeError` if a reference speed leaves a table
        that refuses it."""
        s = np.atleast_1d(np.asarray(speeds_ref, dtype=float))
        for tab, _, _, ratio in self.tables:
            tab.coefficients(ratio * s)


#: How far (relative) the speed may move before a time-domain solver takes the table
#: bearings' coefficients at the new speed (:class:`SpeedFollower`). The coefficients then
#: lag the speed by at most 0.5 % of it: well inside a table's own accuracy, and at a
#: 50 rad/s² ramp an update every few hundred steps.
FOLLOW_BAND = 5e-3


class SpeedFollower:
    """The table bearings on a reduced model ``q = Ψ u``, followed through a speed
    history by a time-domain solver.

    ``K_r(Ω) = K_r + Tᵀ ΔK(Ω) T`` and ``C_r(Ω) = C_r + Tᵀ ΔC(Ω) T`` with ``T = Ψ[dofs, :]``:
    exact for the basis. With the bearings' DOFs in the Craig–Bampton interface the basis
    itself does not depend on their coefficients (they load the interface block only), so
    this is the reduction of the model at Ω. :meth:`outside_band` says at which step of a
    speed history the coefficients are taken anew (the speed has left a band of
    :data:`FOLLOW_BAND` around the speed they were taken at, or has settled at another
    one): a function of the history only, so any split of it into blocks gives the same
    updates.
    """

    def __init__(self, supports: SpeedDependentSupports, Psi: np.ndarray, Kr: np.ndarray,
                 Cr: np.ndarray, band: float = FOLLOW_BAND) -> None:
        self.supports = supports
        self.T = np.ascontiguousarray(np.asarray(Psi)[np.asarray(supports.dofs, int), :])
        self.Kr, self.Cr = np.array(Kr, dtype=float), np.array(Cr, dtype=float)
        self.band = float(band)

    def matrices(self, speed_ref: float) -> tuple[np.ndarray, np.ndarray]:
        """Reduced (K, C) with the table bearings at reference speed ``speed_ref`` (new
        arrays). Raises :class:`SpeedOutOfRangeError` outside a table that refuses it."""
        dK, dC = self.supports.blocks(float(speed_ref))
        T = self.T
        return self.Kr + T.T @ dK @ T, self.Cr + T.T @ dC @ T

    def outside_band(self, speeds: np.ndarray, held: float, previous: float) -> int:
        """Index of the first step whose speed leaves the band around ``held``, or that
        settles (equals the step before it, ``previous`` before the first) at a speed
        other than ``held``: after a ramp the bearings are taken at the speed it ends
        at, not left up to a band behind. ``len(speeds)`` if none."""
        w = np.asarray(speeds, dtype=float)
        if not w.size:
            return 0
        before = np.empty_like(w)
        before[0], before[1:] = previous, w[:-1]
        out = (np.abs(w - held) > self.band * max(abs(held), 1.0)) | (
            (w == before) & (w != held))
        k = int(np.argmax(out))
        return k if out[k] else w.size
