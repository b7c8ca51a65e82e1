"""Harmonic index sets for single- and multi-frequency harmonic balance.

A response is written ``q(t) = Re Σ_l Q_l exp(i l·ω t)`` with base frequencies
``ω = base_ratios · Ω_ref`` and integer index vectors ``l``. Each rotor j turns
at ``rotor_index[j] · ω`` (an integer combination of the base frequencies), so
unbalance forces sit on the harmonics ``rotor_index[j]`` and a fault's shaft
angle on the torus is ``θ_j = rotor_index[j] · θ``.

Only one of ``l`` and ``−l`` is kept (the half-plane rule ``l·ω ≥ 0``; ties at
``l·ω = 0`` are broken by the sign of the first non-zero entry), and ``l = 0``
(the mean) is always the first harmonic.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

_TOL = 1e-9


def aft_samples(max_index: int, oversampling: int = 8, minimum: int = 16) -> int:
    """Samples per torus dimension: the AFT sampling rule.

    ``N = max(minimum, 2^ceil(log2(oversampling·R + 1)))`` with ``R`` the largest
    |index| in that dimension. A polynomial force of degree p is exact for
    ``N ≥ (p+1)R + 1``; the default (8R+1) covers p = 7 exactly and keeps the
    aliasing of non-smooth contact forces small (checked by
    :func:`aft.aliasing_error`).
    """
    n = max(int(minimum), int(oversampling) * int(max_index) + 1)
    return int(2 ** int(np.ceil(np.log2(n))))


@dataclass(frozen=True)
class HarmonicSet:
    """Harmonic index set on ``r`` base frequencies ``base_ratios · Ω_ref``."""

    base_ratios: np.ndarray  # (r,)
    indices: np.ndarray  # (n_h, r) int, indices[0] == 0
    rotor_index: np.ndarray  # (n_rotors, r) int
    grid: tuple[int, ...]  # AFT samples per dimension
    label: str = ""
    _key: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self) -> None:
        idx = np.asarray(self.indices, dtype=int).reshape(-1, len(self.base_ratios))
        if idx.shape[0] == 0 or np.any(idx[0] != 0):
            raise ValueError("a harmonic set starts with the mean term l = 0")
        rows = {tuple(r) for r in idx}
        if len(rows) != len(idx):
            raise ValueError("harmonic indices must be distinct")
        for r in idx[1:]:
            if tuple(-r) in rows:
                raise ValueError(f"harmonics {tuple(r)} and its negative both present")
        object.__setattr__(self, "indices", idx)
        object.__setattr__(self, "base_ratios", np.asarray(self.base_ratios, float))
        object.__setattr__(self, "rotor_index", np.asarray(self.rotor_index, int))
        for d, g in enumerate(self.grid):
            need = 2 * int(np.abs(idx[:, d]).max()) + 1
            if g < need:
                raise ValueError(f"AFT grid {g} in dimension {d} is too coarse for "
                                 f"index {need // 2} (need >= {need})")
        key = (tuple(self.base_ratios), idx.tobytes(), tuple(self.grid),
               self.rotor_index.tobytes())
        object.__setattr__(self, "_key", key)

    # --- sizes ------------------------------------------------------------
    @property
    def n_harmonics(self) -> int:
        """Number of terms including the mean (the paper's count, e.g. 25)."""
        return len(self.indices)

    @property
    def n_base(self) -> int:
        return len(self.base_ratios)

    @property
    def n_samples(self) -> int:
        return int(np.prod(self.grid))

    def frequency_ratios(self) -> np.ndarray:
        """ν_l / Ω_ref for every harmonic (n_h,)."""
        return self.indices @ self.base_ratios

    def frequencies(self, speed: float) -> np.ndarray:
        """Harmonic frequencies ν_l (rad/s) at reference speed ``speed``."""
        return self.frequency_ratios() * speed

    def position(self, index) -> int:
        """Row of an index vector in ``indices`` (KeyError if absent)."""
        target = np.atleast_1d(np.asarray(index, dtype=int))
        hit = np.flatnonzero(np.all(self.indices == target, axis=1))
        if not hit.size:
            raise KeyError(f"harmonic {tuple(target)} not in the set")
        return int(hit[0])

    def __hash__(self) -> int:
        return hash(self._key)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, HarmonicSet) and self._key == other._key


def _half_plane(indices: list[tuple[int, ...]], ratios: np.ndarray) -> list[tuple[int, ...]]:
    keep = []
    for li in indices:
        nu = float(np.dot(li, ratios))
        if nu > _TOL * max(1.0, np.abs(ratios).max()):
            keep.append(li)
        elif abs(nu) <= _TOL * max(1.0, np.abs(ratios).max()):
            nz = [v for v in li if v != 0]
            if nz and nz[0] > 0:
                keep.append(li)
    return keep


def single_frequency(n_harmonics: int, subharmonic: int = 1, *, speed_ratio: float = 1.0,
                     odd_only: bool = False, oversampling: int = 8) -> HarmonicSet:
    """Harmonics ``k·Ω/s``, k = 0..H, for one rotor (base Ω/s, s = ``subharmonic``).

    With s = 2 or 3 the set holds the sub-harmonics Ω/2, Ω/3 needed for
    sub-harmonic rub solutions; the rotor turns at index s.
    """
    if n_harmonics < 1 or subharmonic < 1:
        raise ValueError("need n_harmonics >= 1 and subharmonic >= 1")
    ks = [0] + [k for k in range(1, n_harmonics + 1) if not odd_only or k % 2]
    return HarmonicSet(
        base_ratios=np.array([speed_ratio / subharmonic]),
        indices=np.array(ks).reshape(-1, 1),
        rotor_index=np.array([[subharmonic]]),
        grid=(aft_samples(n_harmonics, oversampling),),
        label=f"H={n_harmonics}" + (f", base Ω/{subharmonic}" if subharmonic > 1 else ""),
    )


def box(limits: tuple[int, ...] | list[int], base_ratios, *, rotor_index=None,
        sum_limit: int | None = None, oversampling: int = 16) -> HarmonicSet:
    """Multi-frequency set ``{l : |l_i| ≤ R_i, l·ω ≥ 0}`` (optional ``Σ|l_i| ≤ S``).

    With ω = (1, 1.4) and R = (3, 3) this gives the paper's 25 terms. The torus
    grid is sampled twice as densely as the 1-D rule (16R+1 -> 64 x 64 for R = 3):
    a partial rub's smoothed arc edge (5°) is crossed in ~1/64 of a whirl
    period, and on the 32 x 32 grid Newton stalls on the under-resolved edge
    (measured at ω1 = 100 rad/s; docs/harmonic-balance.md).
    """
    ratios = np.asarray(base_ratios, float)
    R = [int(v) for v in limits]
    if len(R) != len(ratios):
        raise ValueError("one box limit per base frequency")
    allidx = [t for t in itertools.product(*[range(-r, r + 1) for r in R]) if any(t)]
    if sum_limit is not None:
        allidx = [t for t in allidx if sum(abs(v) for v in t) <= sum_limit]
    idx = [tuple([0] * len(R))] + sorted(_half_plane(allidx, ratios),
                                          key=lambda t: (float(np.dot(t, ratios)), t))
    if rotor_index is None:
        rotor_index = np.eye(len(R), dtype=int)
    lab = "box " + "x".join(str(r) for r in R) + (f", sum<={sum_limit}" if sum_limit else "")
    return HarmonicSet(ratios, np.array(idx), np.asarray(rotor_index),
                       tuple(aft_samples(r, oversampling) for r in R), label=lab)


def commensurate_base(ratios, max_denominator: int = 12) -> tuple[float, np.ndarray]:
    """Common base ``b`` with ``ratios = b · m`` (integers m), if the ratios are
    rational with small denominators (1 : 1.4 -> b = 0.2, m = (5, 7))."""
    b, m = _commensurate(tuple(float(r) for r in np.atleast_1d(ratios)), max_denominator)
    return b, np.array(m)


@functools.lru_cache(maxsize=256)
def _commensurate(ratios: tuple, max_denominator: int) -> tuple[float, tuple]:
    fr = [Fraction(float(r)).limit_denominator(max_denominator) for r in ratios]
    for f, r in zip(fr, ratios, strict=True):
        if abs(float(f) - r) > 1e-9 * max(1.0, abs(r)):
            raise ValueError(f"speed ratio {r} is not rational with denominator "
                             f"<= {max_denominator}")
    den = int(np.lcm.reduce([f.denominator for f in fr]))
    nums = [int(f * den) for f in fr]
    g = int(np.gcd.reduce(nums))
    return g / den, tuple(n // g for n in nums)


def collapse_to_one_frequency(hset: HarmonicSet, max_denominator: int = 12,
                              oversampling: int = 6) -> HarmonicSet:
    """The same response seen as periodic with base ω_b (commensurate ratios):
    index n = m·l for each l of ``hset``; coinciding frequencies merge. The
    default grid (6n+1 -> 256 samples for the 25-term dual-rotor set, n ≤ 36)
    relies on the AFT's cell-averaged arc window (``AFT.cell_time``): with it,
    256 samples give the harmonics of the dual rotor's partial rub to 7e-4 of
    a 16384-sample reference, where point samples needed 2048 (at 256–512 Newton
    stalled on the under-resolved 5° edges; docs/harmonic-balance.md)."""
    base, m = commensurate_base(hset.base_ratios, max_denominator)
    n = sorted({int(v) for v in hset.indices @ m})
    if n[0] != 0 or any(v < 0 for v in n):
        raise ValueError("collapsed indices must be >= 0")
    return HarmonicSet(np.array([base]), np.array(n).reshape(-1, 1),
                       (hset.rotor_index @ m).reshape(-1, 1),
                       (aft_samples(max(n), oversampling),),
                       label=f"{hset.label} as 1-D base {base:g}Ω")


def for_model(speed_ratios, n_harmonics: int = 3, subharmonic: int = 1,
              sum_limit: int | None = None, oversampling: int | None = None) -> HarmonicSet:
    """Default set for a model: 1-D if all rotors share one speed ratio, else a
    box on each rotor's speed."""
    ratios = np.asarray(speed_ratios, float)
    distinct = np.unique(np.round(ratios, 12))
    if len(distinct) == 1:
        hs = single_frequency(n_harmonics, subharmonic, speed_ratio=float(distinct[0]),
                              oversampling=oversampling or 8)
        return HarmonicSet(hs.base_ratios, hs.indices,
                           np.full((len(ratios), 1), subharmonic), hs.grid, hs.label)
    if subharmonic != 1:
        raise ValueError("sub-harmonic base is for single-frequency models")
    pos = {v: i for i, v in enumerate(distinct)}
    rot = np.zeros((len(ratios), len(distinct)), dtype=int)
    for j, r in enumerate(np.round(ratios, 12)):
        rot[j, pos[r]] = 1
    return box([n_harmonics] * len(distinct), distinct, rotor_index=rot,
               sum_limit=sum_limit, oversampling=oversampling or 16)
