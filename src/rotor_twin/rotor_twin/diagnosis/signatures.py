"""Fault signatures from the model: what each candidate fault would add to the probes.

A fault acts on a few DOFs of an otherwise linear rotor, so the change it makes to the
order-k content at the planes is exactly ``ΔX_k = −H(kΩ) F_k`` (``F_k``: the k-th
harmonic of the fault's restoring force, ``H``: the healthy receptance). The bank turns
each candidate into the columns that span its ``ΔX_k`` (as forward/backward circles per
plane, see :func:`rotor_twin.diagnosis.reference.to_circles`):

- **unbalance change at node n** (the ``sync_change`` explanation): a forward 1× force,
  one complex amplitude;
- **rub at node p**: the contact force on the node's x, y. At 1× a full annular contact
  pushes the journal back along its own displacement with friction at right angles,
  ``f = c z_p``, ``c = F_n/r (1 + iμ)`` (Re c > 0, 0 ≤ Im c ≤ μ_max Re c): two real
  numbers times the measured (or healthy) 1× orbit there. Each other order (½×, 2×,
  3×, 4–10×: intermittent contact) is a free force circle pair at p;
- **breathing crack at element e**: ``f = ΔK(θ) q_e``. The crack kernel's stiffness
  change is linear in its two losses, ``ΔK = β_ξ A(θ) + β_η B(θ)`` (weak direction, along
  the crack front); with their Fourier series ``A_n``, ``B_n`` (computed once per element)
  and the healthy 1× motion ``X_e`` of the element, the k-th force harmonic is
  ``F_k = ΔK_{k−1} X_e + ΔK_{k+1} X̄_e``; the crack's unknown angle on the shaft φ turns
  ``ΔK_n`` into ``ΔK_n e^{inφ}``. Three real numbers (β_ξ, β_η, φ) tie all orders
  together — the first-order (linearised about the healthy periodic solution)
  harmonic-balance response of a crack at that element.

The fitted β_ξ gives the depth through the crack model's section loss
(:func:`crack_depth_from_scale`); first order underestimates the response of a deep crack
(its own flexibility), so the depth read this way is an upper bound.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from rotor_twin.diagnosis.candidates import Candidates, CrackCandidate
from rotor_twin.diagnosis.reference import HealthyReference, to_circles
from rotor_twin.model.assembly import RotorModel

#: crack depth (a/D) at which the signatures are computed; fits scale it
REFERENCE_DEPTH = 0.3
#: orders whose crack harmonics the signature includes
CRACK_ORDERS = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
_N_THETA = 64


def crack_stiffness_harmonics(model: RotorModel, cand: CrackCandidate, n_max: int = 8
                              ) -> np.ndarray:
    """Fourier coefficients ``[2, n_max+1, 8, 8]`` (two-sided, n = 0..n_max) of the breathing
    crack's stiffness change per unit loss — ``[0]``: β_ξ = 1, β_η = 0; ``[1]``: the
    reverse — at ``cand`` (angle offset 0), from the fault kernel at 64 shaft angles."""
    from rotor_twin.faults import kernels, registry

    el = model.elements[cand.element]
    crack = registry.make_fault(model, f"diagnosis_crack_{cand.element}", "crack", {
        "nodes": [int(model.node_labels[el.node_i]), int(model.node_labels[el.node_j])],
        "depth_ratio": REFERENCE_DEPTH, "active": True})
    # sample half-way between the switching instants (the cut at cos = 0 is then clean)
    th = 2.0 * np.pi * (np.arange(_N_THETA) + 0.5) / _N_THETA
    z = np.zeros((_N_THETA, crack.n_local))
    out = []
    for bx, be in ((1.0, 0.0), (0.0, 1.0)):
        crack.params[kernels.CRACK_BXI] = bx
        crack.params[kernels.CRACK_BETA] = be
        _, J, _ = crack.evaluate(z, z, th, np.ones(_N_THETA))
        # numpy's fft sums e^{-inθ}: J(θ) = Σ_n c_n e^{inθ} has c_n = fft(J)[n] / N,
        # referred to θ = 0 (the samples start half a step later)
        c = np.fft.fft(J, axis=0) / _N_THETA
        n = np.arange(_N_THETA)
        c = c * np.exp(-1j * np.where(n <= _N_THETA // 2, n, n - _N_THETA)
                       * np.pi / _N_THETA)[:, None, None]
        out.append(c[: n_max + 1])
    return np.array(out)


@dataclass
class SpeedSignatures:
    """Circle-space columns of every candidate at one speed, ``[n_obs]`` per order.

    ``orders``: the tracked orders (rows of every array here follow the observation
    layout of :class:`rotor_twin.diagnosis.residuals.Residual`: plane-major, forward then
    backward circle)."""

    speed_rad_s: float
    orders: tuple[float, ...]
    unbalance: np.ndarray  # [2P, n_nodes] complex: 1× forward unit force at each node
    force_f: dict[float, np.ndarray]  # order -> [2P, n_nodes]: forward force circle at node
    force_b: dict[float, np.ndarray]  # order -> [2P, n_nodes]: backward force circle
    crack_a: np.ndarray  # [n_cracks, 2 (β_ξ, β_η), n_crack_orders, 2P]: ΔK_{k−1} X_e term
    crack_b: np.ndarray  # same: ΔK_{k+1} conj(X_e) term
    healthy_nodes: np.ndarray  # [n_nodes, 2] complex: healthy 1× circles (f, b) per node


class SignatureBank:
    """Candidates' signature columns per speed (cached per 0.25 % of speed)."""

    def __init__(self, model: RotorModel, reference: HealthyReference, candidates: Candidates,
                 orders: tuple[float, ...], cache_size: int = 32) -> None:
        self.model = model
        self.reference = reference
        self.candidates = candidates
        self.orders = tuple(float(o) for o in orders)
        self._dk: np.ndarray | None = None  # the cracks' stiffness series, on first use
        self._crack_dofs = np.array([c.dofs for c in candidates.cracks], dtype=int
                                    ).reshape(len(candidates.cracks), 8)
        self._cache: OrderedDict[int, SpeedSignatures] = OrderedDict()
        self._cache_size = int(cache_size)

    def at(self, speed: float) -> SpeedSignatures:
        """The signatures at ``speed`` (rad/s), computed at the speed rounded to 0.1 %."""
        key = round(math.log(max(float(speed), 1e-3)) / 0.001)
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        sig = self._compute(math.exp(key * 0.001))
        self._cache[key] = sig
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return sig

    def _compute(self, speed: float) -> SpeedSignatures:
        m, ref = self.model, self.reference
        nn = m.n_nodes
        force_f, force_b = {}, {}
        rec: dict[float, np.ndarray] = {}
        for k in sorted(set(self.orders) | set(CRACK_ORDERS)):
            H = ref.receptance(speed, k)  # [2P_xy, n_dof]
            rec[k] = H
            hx, hy = H[:, 0::4][:, :nn], H[:, 1::4][:, :nn]
            force_f[k] = to_circles((hx - 1j * hy).T).T  # response circles per unit Ff
            force_b[k] = to_circles((hx + 1j * hy).T).T
        unb = force_f[1.0]
        x1 = ref.unbalance_response(speed, np.arange(m.n_dof))[0]  # [n_rot, n_dof]
        x1 = x1[[j for j, r in enumerate(ref.rotor_orders) if abs(r - 1.0) < 1e-12]].sum(0) \
            if ref.rotor_orders else np.zeros(m.n_dof, complex)
        hn = np.stack([x1[0::4][:nn], x1[1::4][:nn]], axis=1)  # x, y per node
        healthy_nodes = to_circles(hn.reshape(-1)).reshape(nn, 2)
        nc = len(self.candidates.cracks)
        if self._dk is None:
            self._dk = np.array([crack_stiffness_harmonics(m, c)
                                 for c in self.candidates.cracks]).reshape(nc, 2, -1, 8, 8)
        n_obs = ref.rows.size
        ca = np.zeros((nc, 2, len(CRACK_ORDERS), n_obs), complex)
        cb = np.zeros_like(ca)
        if nc:
            xe = x1[self._crack_dofs]  # [n_c, 8]
            for j, k in enumerate(CRACK_ORDERS):
                kk = int(k)
                fa = np.einsum("cdij,cj->cdi", self._dk[:, :, kk - 1], xe)
                fb = np.einsum("cdij,cj->cdi", self._dk[:, :, kk + 1], np.conj(xe))
                Hk = rec[k][:, self._crack_dofs]  # [2P, n_c, 8]
                ca[:, :, j] = -to_circles(np.einsum("rci,cdi->cdr", Hk, fa))
                cb[:, :, j] = -to_circles(np.einsum("rci,cdi->cdr", Hk, fb))
        return SpeedSignatures(speed, self.orders, unb, force_f, force_b, ca, cb,
                               healthy_nodes)


def crack_depth_from_scale(beta_xi: float, zone_ratio: float = 1.0) -> float:
    """Depth a/D whose weak-direction stiffness loss is ``beta_xi``; 0.5 at most.
    ``zone_ratio``: weakened zone over element length (the crack model's default)."""
    from rotor_twin.faults.crack import stiffness_reduction

    target = beta_xi
    if target <= 0:
        return 0.0
    lo, hi = 0.0, 0.5
    if stiffness_reduction(hi, zone_ratio)[0] <= target:
        return hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if stiffness_reduction(mid, zone_ratio)[0] < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
