"""The healthy rotor as the comparator sees it: what the probes should read, per speed.

Two things come from the healthy (linear) model at the current speed:

- the **unbalance response** of every rotor at any speed, from a pole–residue form of
  the synchronous problem. With ``Ω_j = r_j Ω`` the steady 1× of rotor j solves
  ``Z_j(Ω) X = Ω_j² U_j``, ``Z_j(Ω) = K + iΩ r_j C − Ω² (r_j² M − i r_j G̃)`` with
  ``Σ_i Ω_i G_i = Ω G̃``: a quadratic matrix polynomial in Ω. Its companion pencil
  ``A − ΩB`` is diagonalised once (``A V = B V Λ``), so ``X(Ω) = Ω² r_j² V_top
  (Λ − Ω)⁻¹ g`` costs one small product per speed — exact at any speed, which a ramp
  needs (every window has other speeds);
- the **receptance** ``H(ω; Ω) = (K − ω²M + iω(C + G(Ω)))⁻¹`` at the orders ``ω = kΩ``
  seen from the planes (rows: the planes' x and y DOFs, columns: every DOF), for the
  fault signatures: a fault localised on some DOFs changes the probes' order-k content by
  exactly ``−H(kΩ) F_k`` with ``F_k`` the fault force's k-th harmonic, because the rest of
  the rotor is linear.

:meth:`HealthyReference.window_spectrum` synthesises the healthy orbit over a window's
own angle grid and speed profile (quasi-steady 1× at each instant's speed) and takes the
same spectrum as the measurement: during a ramp the 1× changes within the window, and
its spectral leakage into the other orders is then predicted instead of read as a fault.

**Nonlinear elements of the healthy machine** (``model_faults``, e.g. an oil-film bearing
that *is* the machine's bearing): the healthy response is then the library's harmonic
balance (harmonics 0..H, all DOFs) on a grid of speeds 0.5 % apart, interpolated, and the
receptances are those of the rotor with the element linearised about its static position
(an oil film's stiffness and damping at the speed) — what a small fault force sees.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla

from rotor_twin.model.assembly import RotorModel

#: circle transform of an x/y pair: [X_f, X_b] = T [X, Y]
T_CIRCLE = 0.5 * np.array([[1.0, 1.0j], [1.0, -1.0j]])
T_CIRCLE_INV = np.array([[1.0, 1.0], [-1.0j, 1.0j]])


def to_circles(xy: np.ndarray) -> np.ndarray:
    """x/y amplitude pairs ``[..., 2P]`` (x0, y0, x1, y1, ...) → circles (f0, b0, f1, b1...)."""
    s = xy.shape
    pairs = xy.reshape(s[:-1] + (s[-1] // 2, 2))
    return np.einsum("ij,...pj->...pi", T_CIRCLE, pairs).reshape(s)


class _Pencil:
    """Pole–residue form of one rotor's synchronous unbalance response."""

    def __init__(self, model: RotorModel, j: int) -> None:
        n = model.n_dof
        r = float(model.speed_ratios[j])
        gt = np.tensordot(model.speed_ratios, model.G, axes=1)  # G(Ω) = Ω G̃
        c1 = 1j * r * model.C
        c2 = -(r * r * model.M - 1j * r * gt)
        z = np.zeros((n, n))
        eye = np.eye(n)
        a = np.block([[-model.K, z], [z, eye]]).astype(complex)
        b = np.block([[c1, c2], [eye, z]])
        lam, v = sla.eig(a, b)
        rhs = np.concatenate([-model.unbalance_vectors()[j], np.zeros(n)])
        self.g = np.linalg.solve(b @ v, rhs)
        self.lam = lam
        self.v_top = v[:n]
        self.ratio = r

    def response(self, speeds: np.ndarray, dofs: np.ndarray) -> np.ndarray:
        """Complex 0-peak amplitudes ``[n_speeds, len(dofs)]`` at this rotor's order."""
        w = np.asarray(speeds, dtype=float)
        res = self.v_top[dofs] * self.g[None, :]  # [n_dofs, 2n]
        inv = 1.0 / (self.lam[None, :] - w[:, None])  # [n_speeds, 2n]
        return (self.ratio * w)[:, None] ** 2 * (inv @ res.T)


class _DirectSync:
    """One rotor's synchronous unbalance response by a direct solve at each speed, for a
    rotor whose bearings' coefficients depend on speed (tables: no constant pencil)."""

    def __init__(self, model: RotorModel, j: int) -> None:
        self.model = model
        self.ratio = float(model.speed_ratios[j])
        self.u = model.unbalance_vectors()[j]
        self.gt = np.tensordot(model.speed_ratios, model.G, axes=1)
        self._cache: OrderedDict[float, np.ndarray] = OrderedDict()

    def response(self, speeds: np.ndarray, dofs: np.ndarray) -> np.ndarray:
        out = []
        r = self.ratio
        for w in np.atleast_1d(np.asarray(speeds, dtype=float)):
            key = float(w)
            x = self._cache.get(key)
            if x is None:
                m = self.model.at_speed(key)
                Z = m.K + 1j * key * r * m.C - key ** 2 * (r * r * m.M - 1j * r * self.gt)
                x = np.linalg.solve(Z, (r * key) ** 2 * self.u)
                self._cache[key] = x
                if len(self._cache) > 512:
                    self._cache.popitem(last=False)
            out.append(x[dofs])
        return np.array(out).reshape(-1, len(dofs))


class _HarmonicBalanceGrid:
    """Healthy periodic response with nonlinear model elements, by harmonic balance on a
    log-spaced speed grid (0.5 %), solved on demand and interpolated linearly."""

    STEP = 0.005

    def __init__(self, model: RotorModel, faults: list, harmonics: int) -> None:
        self.model, self.faults, self.harmonics = model, list(faults), int(harmonics)
        self._sol: dict[int, np.ndarray] = {}
        self.orders: list[float] = []

    def _at_grid(self, i: int) -> np.ndarray:
        hit = self._sol.get(i)
        if hit is None:
            from rotor_twin.solvers.harmonic_balance.api import steady_state

            speed = math.exp(i * self.STEP)
            sol = steady_state(self.model, speed, faults=self.faults, harmonics=self.harmonics,
                               stability=False)
            self.orders = [float(o) for o in np.asarray(sol.frequencies) / speed]
            hit = sol.harmonics()  # [n_h, n_dof]
            self._sol[i] = hit
        return hit

    def response(self, speeds: np.ndarray) -> np.ndarray:
        """Harmonics ``[n_speeds, n_h, n_dof]`` (k = 0..H)."""
        out = []
        for s in np.atleast_1d(speeds):
            u = math.log(max(float(s), 1e-3)) / self.STEP
            i = math.floor(u)
            f = u - i
            out.append((1.0 - f) * self._at_grid(i) + f * self._at_grid(i + 1))
        return np.array(out)


class HealthyReference:
    """Healthy-model responses and receptances at a set of measurement nodes.

    ``plane_nodes``: the model's node index of each measurement plane (x and y there).
    ``model_faults``: nonlinear elements of the healthy machine (fault objects or rotor
    file names, switched on); then the healthy response is harmonic balance with
    ``harmonics`` harmonics.
    """

    def __init__(self, model: RotorModel, plane_nodes: Sequence[int],
                 model_faults: Sequence | None = None, harmonics: int = 4,
                 cache_size: int = 256) -> None:
        self.model = model
        self.plane_nodes = [int(n) for n in plane_nodes]
        if not self.plane_nodes:
            raise ValueError("HealthyReference needs at least one measurement plane")
        self.rows = np.array([4 * n + d for n in self.plane_nodes for d in (0, 1)])
        self._gt = np.tensordot(model.speed_ratios, model.G, axes=1)
        self._hb: _HarmonicBalanceGrid | None = None
        self._linearised: list = []
        self._lin_model = model
        if model_faults:
            from rotor_twin.solvers.harmonic_balance.api import resolve_faults

            self._lin_model, objs = resolve_faults(model, list(model_faults))
            self._linearised = [f for f in objs if hasattr(f, "linearised")]
            self._hb = _HarmonicBalanceGrid(model, objs, harmonics)
            self._pencils = []
        else:
            U = model.unbalance_vectors()
            sync = _DirectSync if model.speed_dependent else _Pencil
            self._pencils = [sync(model, j) for j in range(model.n_rotors) if np.any(U[j])]
        self._receptance: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self._modes: OrderedDict[float, tuple[np.ndarray, np.ndarray]] = OrderedDict()
        self._cache_size = int(cache_size)

    # ------------------------------------------------------------------ responses
    @property
    def rotor_orders(self) -> list[float]:
        """Order (of the reference rotor's speed) of each line :meth:`lines` returns
        that :meth:`unbalance_response` gives (each unbalanced rotor's 1×)."""
        if self._hb is not None:
            return [1.0]
        return [p.ratio for p in self._pencils]

    def lines(self, speeds: np.ndarray, dofs: np.ndarray | None = None
              ) -> list[tuple[float, np.ndarray]]:
        """Every line of the healthy response: (order, amplitudes ``[n_speeds, n_dofs]``)."""
        w = np.atleast_1d(np.asarray(speeds, dtype=float))
        d = self.rows if dofs is None else np.asarray(dofs, dtype=int)
        if self._hb is not None:
            H = self._hb.response(w)[:, :, d]
            return [(o, H[:, k]) for k, o in enumerate(self._hb.orders)]
        return [(p.ratio, p.response(w, d)) for p in self._pencils]

    def unbalance_response(self, speeds: np.ndarray | float,
                           dofs: np.ndarray | None = None) -> np.ndarray:
        """Steady unbalance response ``[n_speeds, n_unbalanced_rotors, n_dofs]`` (m, 0-peak)
        at ``dofs`` (default: the planes' x, y), each rotor at its own order (with model
        faults: the harmonic-balance 1×)."""
        w = np.atleast_1d(np.asarray(speeds, dtype=float))
        d = self.rows if dofs is None else np.asarray(dofs, dtype=int)
        if self._hb is not None:
            ls = self.lines(w, d)
            one = [a for o, a in ls if abs(o - 1.0) < 1e-9]
            return (one[0] if one else np.zeros((w.size, d.size), complex))[:, None, :]
        if not self._pencils:
            return np.zeros((w.size, 0, d.size), complex)
        return np.stack([p.response(w, d) for p in self._pencils], axis=1)

    def sync_xy(self, speed: float) -> np.ndarray:
        """Healthy 1× of the reference rotor at the planes, x/y pairs ``[2P]``."""
        for o, a in self.lines(np.array([speed])):
            if abs(o - 1.0) < 1e-12:
                return a[0]
        return np.zeros(self.rows.size, complex)

    def _matrices(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """K and C of the healthy rotor with its model elements linearised at ``speed``."""
        m = self._lin_model.at_speed(float(speed))  # (itself unless bearings are tables)
        K, C = m.K, m.C
        if self._linearised:
            K, C = K.copy(), C.copy()
            for f in self._linearised:
                k, c = f.linearised(float(speed))
                d = np.asarray(f.dofs)
                K[np.ix_(d, d)] += k
                C[np.ix_(d, d)] += c
        return K, C

    # ------------------------------------------------------------------ receptances
    def receptance(self, speed: float, order: float) -> np.ndarray:
        """Rows of ``H(order·Ω; Ω)`` at the planes' x/y DOFs, ``[2P, n_dof]`` (m/N), cached."""
        key = (round(float(speed), 3), float(order))
        hit = self._receptance.get(key)
        if hit is not None:
            self._receptance.move_to_end(key)
            return hit
        m = self.model
        w = float(order) * float(speed)
        K, C = self._matrices(speed)
        Z = K - w * w * m.M + 1j * w * (C + float(speed) * self._gt)
        E = np.zeros((m.n_dof, self.rows.size))
        E[self.rows, np.arange(self.rows.size)] = 1.0
        H = np.linalg.solve(Z.T, E).T
        self._receptance[key] = H
        if len(self._receptance) > self._cache_size:
            self._receptance.popitem(last=False)
        return H

    def modes(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Damped natural frequencies (rad/s, ascending) and decay rates (1/s) of the
        healthy model at ``speed`` (cached per 0.5 % of speed)."""
        key = round(math.log(max(float(speed), 1.0)) / 0.005)
        hit = self._modes.get(key)
        if hit is not None:
            return hit
        m = self.model
        n = m.n_dof
        s = math.exp(key * 0.005)
        K, C = self._matrices(s)
        D = C + s * self._gt
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.linalg.solve(m.M, K), -np.linalg.solve(m.M, D)]])
        lam = np.linalg.eigvals(A)
        lam = lam[lam.imag > 1e-6]
        order = np.argsort(lam.imag)
        out = (lam.imag[order], -lam.real[order])
        self._modes[key] = out
        if len(self._modes) > 64:
            self._modes.popitem(last=False)
        return out

    # ------------------------------------------------------------------ windows
    def window_spectrum(self, rev_times_s: np.ndarray, theta_start_rad: float,
                        samples_per_rev: int, spectrum_orders: np.ndarray) -> np.ndarray:
        """Healthy orbit's full spectrum over one window, per plane ``[P, n_bins]``.

        The quasi-steady response at each revolution boundary's speed is interpolated
        linearly in angle over the window's own grid (the measured one: ``n_revs``
        revolutions from ``theta_start_rad``) and transformed like the measurement
        (rectangular window, phases referred to θ = 0), so 1× and its leakage into
        every other bin are predicted."""
        rt = np.asarray(rev_times_s, dtype=float)
        n_revs = rt.size - 1
        w_rev = 2.0 * np.pi / np.diff(rt)
        w_b = np.concatenate([[w_rev[0]], 0.5 * (w_rev[1:] + w_rev[:-1]), [w_rev[-1]]])
        spr = int(samples_per_rev)
        n = n_revs * spr
        frac = (np.arange(n) % spr) / spr
        k = np.arange(n) // spr
        theta = theta_start_rad + 2.0 * np.pi * np.arange(n) / spr
        P = len(self.plane_nodes)
        z = np.zeros((P, n), complex)
        for r, a in self.lines(w_b):  # a: [R+1, 2P]
            a_t = a[k] * (1.0 - frac)[:, None] + a[k + 1] * frac[:, None]  # [n, 2P]
            e = np.exp(1j * r * theta)[:, None]
            xy = np.real(a_t * e)
            z += (xy[:, 0::2] + 1j * xy[:, 1::2]).T
        Z = np.fft.fftshift(np.fft.fft(z, axis=-1) / n, axes=-1)
        orders = np.fft.fftshift(np.fft.fftfreq(n, d=1.0 / n)) / n_revs
        Z = Z * np.exp(-1j * orders[None, :] * theta_start_rad)
        idx = np.searchsorted(orders, np.asarray(spectrum_orders) - 0.25 / n_revs)
        return Z[:, idx]
