"""Harmonic index sets for single- and multi-frequency harmonic balance.

A response is written ``q(t) = Re Σ_l Q_l exp(i l·ω t)`` with base frequencies
``ω = base_ratios · Ω_ref`` and integer index vectors ``l``. Each rotor j turns
at ``rotor_index[j] · ω`` (an integer combination of the base frequencies), so
unbalance forces sit on the harmonics ``rotor_index[j]`` and a fault's shaft
angle on the torus is ``θ_j = rotor_index[j] · θ``.

Only one of ``l`` and ``−l`` is kept (the half-plane rule ``l·ω ≥ 0``; ties at
``l·ω = 0`` are broken by the sign of the first non-zero entry), and ``l = 0``
(the mean) is always the first harmonic.

A multi-frequency set on commensurate rotor speeds can be solved as a periodic
one on a single base ω_b (:func:`collapse_to_one_frequency`; the dual rotor's
1 : 1.4 = 5 : 7 gives ω_b = ω1/5, term ``n = 5 l1 + 7 l2``). Such a set keeps,
per term, the multi-frequency label ``l`` it came from (``labels``, on the base of
``origin``), so results still read ω1, ω2, 2ω1 − ω2: :attr:`HarmonicSet.multi_indices`.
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
    """Harmonic index set on ``r`` base frequencies ``base_ratios · Ω_ref``.

    ``labels`` / ``origin`` (collapsed sets only): ``origin`` is the multi-frequency
    set this one was collapsed from and ``labels[h]`` the index vector of term h on
    ``origin``'s base (a row of ``origin.indices``); None for plain sets.
    """

    base_ratios: np.ndarray  # (r,)
    indices: np.ndarray  # (n_h, r) int, indices[0] == 0
    rotor_index: np.ndarray  # (n_rotors, r) int
    grid: tuple[int, ...]  # AFT samples per dimension
    label: str = ""
    labels: np.ndarray | None = None  # (n_h, r0) int on origin's base, or None
    origin: HarmonicSet | None = field(default=None, repr=False)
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
        self._check_labels()
        key = (tuple(self.base_ratios), idx.tobytes(), tuple(self.grid),
               self.rotor_index.tobytes(),
               None if self.labels is None else (self.labels.tobytes(), self.origin._key))
        object.__setattr__(self, "_key", key)

    def _check_labels(self) -> None:
        if (self.labels is None) != (self.origin is None):
            raise ValueError("labels and origin go together (both or neither)")
        if self.labels is None:
            return
        o = self.origin
        lab = np.asarray(self.labels, dtype=int).reshape(len(self.indices), o.n_base)
        object.__setattr__(self, "labels", lab)
        scale = max(1.0, float(np.abs(o.base_ratios).max()))
        if not np.allclose(lab @ o.base_ratios, self.frequency_ratios(), rtol=0,
                           atol=1e-9 * scale * max(1, int(np.abs(lab).max()))):
            raise ValueError("labels must give the same frequencies as the indices")
        if not np.allclose(o.rotor_index @ o.base_ratios,
                           self.rotor_index @ self.base_ratios, rtol=0, atol=1e-9 * scale):
            raise ValueError("origin and set disagree on the rotor speeds")
        known = {tuple(r) for r in o.indices}
        bad = [tuple(r) for r in lab if tuple(r) not in known]
        if bad:
            raise ValueError(f"labels {bad[:3]} are not terms of the origin set")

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

    @property
    def is_collapsed(self) -> bool:
        """True for a multi-frequency set solved on one common base (has labels)."""
        return self.labels is not None

    @property
    def n_merged(self) -> int:
        """Terms of ``origin`` that coincided in frequency with a kept one (0 if none)."""
        return 0 if self.origin is None else self.origin.n_harmonics - self.n_harmonics

    # --- multi-frequency view -------------------------------------------------
    @property
    def multi_indices(self) -> np.ndarray:
        """Multi-frequency index of every term (n_h, r0) on :attr:`multi_base_ratios`:
        ``labels`` for a collapsed set, else ``indices``. For :func:`for_model`'s sets
        these are the (l1, l2) on the rotor speeds (ω1, ω2) of a dual rotor."""
        return self.indices if self.labels is None else self.labels

    @property
    def multi_base_ratios(self) -> np.ndarray:
        """Base frequencies / Ω_ref of :attr:`multi_indices` (r0,)."""
        return self.base_ratios if self.origin is None else self.origin.base_ratios

    @property
    def multi_rotor_index(self) -> np.ndarray:
        """Each rotor's speed as a multi-frequency index (n_rotors, r0)."""
        return self.rotor_index if self.origin is None else self.origin.rotor_index

    def label_position(self, label) -> int:
        """Row of the term with multi-frequency index ``label`` (KeyError if absent)."""
        target = np.atleast_1d(np.asarray(label, dtype=int))
        ml = self.multi_indices
        if target.shape != (ml.shape[1],):
            raise KeyError(f"harmonic {tuple(target)}: need {ml.shape[1]} indices")
        hit = np.flatnonzero(np.all(ml == target, axis=1))
        if not hit.size:
            raise KeyError(f"harmonic {tuple(target)} not in the set")
        return int(hit[0])

    def rotor_lines(self) -> list[int]:
        """Row of each rotor's 1× line (its speed), or −1 if not in the set."""
        out = []
        for r in self.multi_rotor_index:
            try:
                out.append(self.label_position(r))
            except KeyError:
                out.append(-1)
        return out

    def term_names(self, symbols: list[str] | None = None) -> list[str]:
        """Readable name of every term: "0" (mean), "ω1", "2ω1−ω2" on several base
        frequencies (``symbols`` default ω1, ω2, ...); "Ω", "3Ω", "Ω/2" on one."""
        ml = self.multi_indices
        if ml.shape[1] == 1 and symbols is None:
            s = int(self.multi_rotor_index.max()) if self.multi_rotor_index.size else 1
            return [_fraction_name(int(k), max(s, 1)) for k in ml[:, 0]]
        sym = symbols or [f"ω{d + 1}" for d in range(ml.shape[1])]
        return [_combination_name(row, sym) for row in ml]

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


def _combination_name(row, symbols: list[str]) -> str:
    """``(−1, 2)`` -> "2ω2−ω1": positive terms first, so a name never starts with −."""
    pairs = [(int(k), sym) for k, sym in zip(row, symbols, strict=True) if k]
    parts = []
    for k, sym in sorted(pairs, key=lambda p: p[0] < 0):
        mag = "" if abs(k) == 1 else str(abs(k))
        sign = "−" if k < 0 else ("+" if parts else "")
        parts.append(f"{sign}{mag}{sym}")
    return "".join(parts) or "0"


def _fraction_name(k: int, s: int) -> str:
    f = Fraction(k, s)
    if f == 0:
        return "0"
    num = "" if f.numerator == 1 else str(f.numerator)
    return f"{num}Ω" + (f"/{f.denominator}" if f.denominator > 1 else "")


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
    index n = m·l for each l of ``hset``. The default grid (6n+1 -> 256 samples
    for the 25-term dual-rotor set, n ≤ 36) relies on the AFT's cell-averaged arc
    window (``AFT.cell_time``): with it, 256 samples give the harmonics of the dual
    rotor's partial rub to 7e-4 of a 16384-sample reference, where point samples
    needed 2048 (at 256–512 Newton stalled on the under-resolved 5° edges;
    docs/harmonic-balance.md).

    Each term keeps its multi-frequency label l (``labels``, ``origin = hset``).
    Terms of ``hset`` with the same frequency merge into one (R ≥ 5 for 1 : 1.4:
    l and l ± (7, −5)); the kept label is the lowest-order one (smallest Σ|l_i|,
    then the first in ``hset``), the count is :attr:`HarmonicSet.n_merged` and the
    set's label says so."""
    base, m = commensurate_base(hset.base_ratios, max_denominator)
    origin = hset.origin if hset.origin is not None else hset
    src = hset.multi_indices
    n_all = hset.indices @ m
    if np.any(n_all < 0):
        raise ValueError("collapsed indices must be >= 0")
    best: dict[int, int] = {}
    for h, n in enumerate(n_all):
        n = int(n)
        if n not in best or int(np.abs(src[h]).sum()) < int(np.abs(src[best[n]]).sum()):
            best[n] = h
    n = sorted(best)
    if n[0] != 0:
        raise ValueError("collapsed indices must start at the mean n = 0")
    merged = len(n_all) - len(n)
    lab = f"{hset.label} as 1-D base {base:g}Ω"
    if merged:
        lab += f" ({merged} coinciding terms merged)"
    return HarmonicSet(np.array([base]), np.array(n).reshape(-1, 1),
                       (hset.rotor_index @ m).reshape(-1, 1),
                       (aft_samples(max(n), oversampling),), label=lab,
                       labels=src[[best[k] for k in n]], origin=origin)


def for_model(speed_ratios, n_harmonics: int = 3, subharmonic: int = 1,
              sum_limit: int | None = None, oversampling: int | None = None,
              torus: bool = False) -> HarmonicSet:
    """Default set for a model.

    One speed ratio for all rotors: ``k·Ω/s``, k = 0..H. Several: the box
    ``|l_i| ≤ H`` on the rotor speeds. If those are commensurate (denominators ≤ 12,
    e.g. 1 : 1.4 = 5 : 7) the box is solved as the equivalent one-frequency set on
    the common base ω_b (:func:`collapse_to_one_frequency`: the same harmonics,
    labelled by their (l1, l2), about 3x cheaper for the dual rotor) unless
    ``torus`` is True or the 1-D AFT grid would be larger than the torus grid;
    incommensurate speeds always get the torus. ``oversampling``: AFT rule of the
    returned set (default 16 on the torus, 6 on the 1-D set, whose partial-rub arc
    windows are cell-averaged).
    """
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
    limits = [n_harmonics] * len(distinct)

    def on_torus(over: int | None) -> HarmonicSet:
        return box(limits, distinct, rotor_index=rot, sum_limit=sum_limit,
                   oversampling=over or 16)

    if torus:
        return on_torus(oversampling)
    full = on_torus(None)  # the collapsed set's origin keeps the torus' own grid rule
    try:
        one = collapse_to_one_frequency(full, oversampling=oversampling or 6)
    except ValueError:  # incommensurate (quasi-periodic): only the torus
        return on_torus(oversampling)
    return one if one.n_samples <= full.n_samples else on_torus(oversampling)
