"""Undamped critical speed map: synchronous critical speeds against support stiffness.

Every bearing to ground (or the named ones) is replaced by an isotropic, undamped spring
of stiffness k; the other bearings keep their coefficients. A synchronous critical speed
is a whirl at the running speed, ``q = x e^{iΩt}`` with ω = Ω (rotor j spinning at
``r_j Ω``), so ``(K − Ω² M + iΩ² Σ r_j G_j) x = 0``: the generalised eigenproblem
``K x = Ω² (M − i Σ r_j G_j) x`` gives every synchronous critical speed at once (real,
positive Ω²), forward or backward by the whirl of x. Computed for k on a logarithmic
grid, plotted log-log (API 684's map) with the bearings' own stiffness over speed laid
over it: a speed-dependent bearing is the curve (k(Ω), Ω) of its direct terms, a
constant one a vertical line; where a bearing curve crosses a critical-speed line is
where the rotor on that bearing has that critical speed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from rotor_twin.analysis.modes import whirl_index
from rotor_twin.errors import UserError
from rotor_twin.model.assembly import RotorModel


@dataclass
class CriticalSpeedMap:
    """``critical_speeds_rad_s[i, m]``: the m-th forward synchronous critical speed at
    support stiffness ``stiffness_n_m[i]`` (NaN where fewer exist)."""

    model_name: str
    stiffness_n_m: np.ndarray
    critical_speeds_rad_s: np.ndarray
    backward_rad_s: np.ndarray
    bearings: list[str]
    bearing_curves: dict[str, dict] = field(default_factory=dict)
    crossings: list[dict] = field(default_factory=list)

    @property
    def n_modes(self) -> int:
        return self.critical_speeds_rad_s.shape[1]

    def to_dict(self) -> dict:
        return {"model": self.model_name, "bearings": self.bearings,
                "stiffness_n_m": self.stiffness_n_m,
                "forward_critical_speeds_rad_s": self.critical_speeds_rad_s,
                "backward_critical_speeds_rad_s": self.backward_rad_s,
                "bearing_curves": self.bearing_curves, "crossings": self.crossings}

    def plot(self, path: str | None = None, title: str | None = None):
        from rotor_twin.plots.linear import plot_critical_map

        return plot_critical_map(self, path=path, title=title)


def synchronous_critical_speeds(K: np.ndarray, M: np.ndarray, G_sum: np.ndarray
                                ) -> tuple[np.ndarray, np.ndarray]:
    """(forward, backward) synchronous critical speeds (rad/s, ascending) of
    ``K x = Ω² (M − i G) x`` with ``G = Σ r_j G_j`` per unit reference speed."""
    lam, X = sla.eig(K, M - 1j * G_sum)
    ok = np.isfinite(lam) & (lam.real > 0) & (np.abs(lam.imag) <= 1e-8 * np.abs(lam))
    w = np.sqrt(lam[ok].real)
    wi = whirl_index(X[:, ok])
    order = np.argsort(w)
    w, wi = w[order], wi[order]
    return w[wi > 0], w[wi <= 0]


def critical_speed_map(model: RotorModel, stiffness_n_m: np.ndarray | None = None, *,
                       count: int = 4, bearings: list[str] | None = None,
                       progress: bool = False) -> CriticalSpeedMap:
    """Forward synchronous critical speeds for support stiffness ``stiffness_n_m`` (N/m;
    default 61 values, two decades either side of the file's bearing stiffnesses) on the
    bearings to ground (or ``bearings``), with the bearing curves and their crossings."""
    if count < 1:
        raise UserError(f"count must be >= 1, got {count}")
    ground = [b for b in model.bearings if b.node_j is None]
    names = [b.name for b in ground] if bearings is None else list(bearings)
    for nm in names:
        b = model.bearing(nm)  # KeyError for an unknown name
        if b.node_j is not None:
            raise UserError(f"bearing {nm!r} joins two shafts; the map varies supports to "
                            "ground")
    if not names:
        raise UserError(f"{model.name} has no bearing to ground to vary")
    curves = {nm: _bearing_curve(model.bearing(nm)) for nm in names}
    if stiffness_n_m is None:
        ks = np.concatenate([np.r_[c["kxx"], c["kyy"]] for c in curves.values()])
        ks = ks[ks > 0]
        lo, hi = (ks.min(), ks.max()) if ks.size else (1e6, 1e9)
        stiffness_n_m = np.logspace(np.log10(lo) - 2, np.log10(hi) + 2, 61)
    k = np.asarray(stiffness_n_m, dtype=float)
    if k.ndim != 1 or k.size < 2 or np.any(k <= 0) or np.any(np.diff(k) <= 0):
        raise UserError("stiffness values must be positive and increasing (two at least)")
    varied = [model.bearing(nm) for nm in names]
    keep = [b for b in model.bearings if b.name not in names]
    base = model._with_bearings(keep, None)  # shaft + the other bearings (reference speed)
    dofs = np.concatenate([[4 * b.node_i, 4 * b.node_i + 1] for b in varied])
    Gs = np.tensordot(model.speed_ratios, model.G, axes=1)
    fw = np.full((k.size, count), np.nan)
    bw = np.full((k.size, count), np.nan)
    it = range(k.size)
    if progress:
        import sys

        from tqdm import tqdm

        it = tqdm(it, desc="critical-speed map", unit="k", file=sys.stderr)
    for i in it:
        K = base.K.copy()
        np.add.at(K, (dofs, dofs), k[i])
        f, b = synchronous_critical_speeds(K, model.M, Gs)
        fw[i, : min(count, f.size)] = f[:count]
        bw[i, : min(count, b.size)] = b[:count]
    out = CriticalSpeedMap(model.name, k, fw, bw, names, curves)
    out.crossings = _crossings(out)
    return out


def _bearing_curve(b) -> dict:
    """The bearing's direct stiffness over speed: its table, or its constants."""
    if b.table is None:
        return {"speed_dependent": False, "kxx": float(b.K[0, 0]), "kyy": float(b.K[1, 1])}
    t = b.table
    s = np.linspace(*t.speed_range, 101)
    v = t.coefficients(s)
    return {"speed_dependent": True, "speeds_rad_s": s, "kxx": v[:, 0], "kyy": v[:, 3]}


def _crossings(cm: CriticalSpeedMap) -> list[dict]:
    """Where a bearing's curve meets a critical-speed line (the line interpolated in
    log k): API 684's reading of the map, the critical speed of a rotor whose varied
    supports all had that bearing's stiffness (exact when they are alike)."""
    out = []
    lk = np.log(cm.stiffness_n_m)
    for name, c in cm.bearing_curves.items():
        dirs = ("kxx", "kyy")
        if not c["speed_dependent"] and c["kxx"] == c["kyy"]:
            dirs = ("kxx",)  # isotropic: one line
        for d in dirs:
            for m in range(cm.n_modes):
                line = cm.critical_speeds_rad_s[:, m]
                good = np.isfinite(line)
                if good.sum() < 2:
                    continue
                if not c["speed_dependent"]:
                    kv = c[d]
                    if not lk[good][0] <= np.log(kv) <= lk[good][-1]:
                        continue
                    w = float(np.exp(np.interp(np.log(kv), lk[good], np.log(line[good]))))
                    lab = d[1:] if len(dirs) > 1 else "xx=yy"
                    out.append({"bearing": name, "direction": lab,
                                "mode": m + 1, "speed_rad_s": w, "stiffness_n_m": float(kv)})
                    continue
                s, kv = c["speeds_rad_s"], c[d]
                inside = (kv > 0) & (np.log(np.maximum(kv, 1e-300)) >= lk[good][0]) & (
                    np.log(np.maximum(kv, 1e-300)) <= lk[good][-1])
                if inside.sum() < 2:
                    continue
                wl = np.exp(np.interp(np.log(kv[inside]), lk[good], np.log(line[good])))
                gap = wl - s[inside]
                for j in np.nonzero(np.sign(gap[:-1]) != np.sign(gap[1:]))[0]:
                    f = gap[j] / (gap[j] - gap[j + 1])
                    ss, kk = s[inside][j:j + 2], kv[inside][j:j + 2]
                    out.append({"bearing": name, "direction": d[1:], "mode": m + 1,
                                "speed_rad_s": float(ss[0] + f * (ss[1] - ss[0])),
                                "stiffness_n_m": float(kk[0] + f * (kk[1] - kk[0]))})
    return out
