"""Result objects of the harmonic-balance solver."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rotor_twin.solvers.harmonic_balance.harmonics import HarmonicSet, commensurate_base


@dataclass
class Stability:
    """Floquet multipliers of a periodic solution and the kind of instability."""

    multipliers: np.ndarray
    stable: bool | None
    kind: str  # "stable", "fold", "period_doubling", "neimark_sacker", "unknown"
    max_modulus: float
    period_s: float
    method: str = "monodromy (Craig-Bampton reduced, Cayley steps)"


@dataclass
class PeriodicSolution:
    """A converged harmonic-balance steady state at one reference speed."""

    speed: float
    hset: HarmonicSet
    nl_dofs: np.ndarray
    Q_nl: np.ndarray  # (n_h, n_N) one-sided amplitudes at the fault DOFs (m)
    F_nl: np.ndarray  # (n_h, n_N) fault-force amplitudes (N)
    linear: object  # CondensedLinearPart at this speed
    z: np.ndarray
    converged: bool
    residual: float
    iterations: int
    solve_time_s: float
    dof_names: list[str] | None = None
    stability: Stability | None = None
    extra: dict = field(default_factory=dict)

    # --- frequencies and periods -------------------------------------------------
    @property
    def frequencies(self) -> np.ndarray:
        """Harmonic frequencies ν_l (rad/s)."""
        return self.hset.frequencies(self.speed)

    @property
    def condensation(self) -> str:
        """"exact" (the full model) or "craig_bampton K" (HB on the CMS-K model)."""
        return getattr(self.linear, "condensation", "exact")

    @property
    def stable(self) -> bool | None:
        return None if self.stability is None else self.stability.stable

    def period(self) -> float | None:
        """Period (s) of the response, or None if the base frequencies are
        incommensurate (quasi-periodic)."""
        try:
            base, _ = commensurate_base(self.hset.base_ratios)
        except ValueError:
            return None
        return 2 * np.pi / (base * self.speed)

    # --- full-DOF recovery ---------------------------------------------------------
    def harmonics(self, dofs=None) -> np.ndarray:
        """Complex amplitudes of any DOFs (n_h, n_dofs), recovered by Eq. (26)."""
        return self.linear.recover(self.F_nl, None if dofs is None else np.asarray(dofs))

    def node_harmonics(self, node_index: int) -> tuple[np.ndarray, np.ndarray]:
        """(X, Y) amplitudes at a 0-based node."""
        H = self.harmonics([4 * node_index, 4 * node_index + 1])
        return H[:, 0], H[:, 1]

    def time_response(self, t: np.ndarray, dofs=None) -> tuple[np.ndarray, np.ndarray]:
        """q(t), q'(t) (len(t), n_dofs) from the harmonics."""
        Q = self.harmonics(dofs)
        E = np.exp(1j * np.outer(np.asarray(t, float), self.frequencies))
        q = (E @ Q).real
        qd = (E @ (1j * self.frequencies[:, None] * Q)).real
        return q, qd

    def sample_times(self, n_per_period: int = 256) -> np.ndarray:
        T = self.period()
        if T is None:  # quasi-periodic: a long window
            T = 50 * 2 * np.pi / (self.hset.base_ratios.min() * self.speed)
            n_per_period *= 50
        nmax = max(1, int(np.abs(self.hset.indices @ commensurate_or_ones(self.hset)).max()))
        n = max(n_per_period, 16 * nmax)
        return np.linspace(0.0, T, n, endpoint=False)

    def max_radius(self, node_index: int) -> float:
        """Largest orbit radius (m) at a 0-based node over a period."""
        q, _ = self.time_response(self.sample_times(), [4 * node_index, 4 * node_index + 1])
        return float(np.hypot(q[:, 0], q[:, 1]).max())

    def to_dict(self, model=None, nodes: list[str] | None = None) -> dict:
        """JSON-ready summary (the CLI ``steady`` format). ``harmonics[h]["index"]``
        is the multi-frequency index (l1, l2 on the rotor speeds for a dual rotor)
        whichever set was solved; a collapsed one-frequency set adds its
        ``base_index`` n (ν = n ω_b)."""
        out = {
            "speed": self.speed,
            "harmonic_set": self.hset.label,
            "harmonics": harmonics_json(self.hset, self.frequencies),
            "nodes": {},
            "stable": self.stable,
            "stability_kind": None if self.stability is None else self.stability.kind,
            "floquet_max_modulus": (None if self.stability is None
                                    else self.stability.max_modulus),
            "iterations": self.iterations,
            "residual": self.residual,
            "converged": self.converged,
            "solve_time_s": self.solve_time_s,
            "condensation": self.condensation,
        }
        if model is not None:
            for lab in nodes or []:
                i = model.node_index(lab)
                X, Y = self.node_harmonics(i)
                out["nodes"][str(lab)] = {
                    "x": [[float(v.real), float(v.imag)] for v in X],
                    "y": [[float(v.real), float(v.imag)] for v in Y],
                    "max_radius": self.max_radius(i),
                }
        return out


def harmonics_json(hset: HarmonicSet, frequencies: np.ndarray | None = None) -> list[dict]:
    """Per term: ``index`` (multi-frequency, :attr:`HarmonicSet.multi_indices`), the
    ``base_index`` of a collapsed set, and ``frequency_rad_s`` if given."""
    out = []
    for h, li in enumerate(hset.multi_indices):
        d = {} if frequencies is None else {"frequency_rad_s": float(frequencies[h])}
        d["index"] = [int(v) for v in li]
        if hset.is_collapsed:
            d["base_index"] = int(hset.indices[h, 0])
        out.append(d)
    return out


def commensurate_or_ones(hset: HarmonicSet) -> np.ndarray:
    try:
        return commensurate_base(hset.base_ratios)[1]
    except ValueError:
        return np.ones(hset.n_base, dtype=int)


def periodic_state(solution: PeriodicSolution, t0: float) -> tuple[np.ndarray, np.ndarray]:
    """Full-DOF displacement and velocity (n,) of a steady state at time t0
    (t = 0 is shaft angle 0), e.g. to start a Newmark run from it."""
    q, qd = solution.time_response(np.array([t0]))
    return q[0], qd[0]


@dataclass
class BranchPoint:
    speed: float
    solution: PeriodicSolution | None
    converged: bool
    residual: float
    stable: bool | None
    kind: str
    amplitude: float  # max radius at the output node (m)
    gap_before: bool = False  # the branch restarted here after unconverged speeds
    event: str | None = None  # e.g. "contact_onset:rub": located exactly on the branch


@dataclass
class Branch:
    """A continuation branch: points in arclength order plus folds."""

    points: list[BranchPoint]
    folds: list[dict]  # {"speed", "kind": "jump_up"/"jump_down", "amplitude"}
    failures: list[dict]  # {"speed", "residual", "message"}
    node_label: str
    contact_stiffness: float | None = None
    bifurcations: list[dict] = field(default_factory=list)
    time_s: float = 0.0
    events: list[dict] = field(default_factory=list)  # {"speed", "amplitude", "fault", ...}

    @property
    def speeds(self) -> np.ndarray:
        return np.array([p.speed for p in self.points if p.converged])

    @property
    def amplitudes(self) -> np.ndarray:
        return np.array([p.amplitude for p in self.points if p.converged])

    @property
    def stable_mask(self) -> np.ndarray:
        return np.array([bool(p.stable) for p in self.points if p.converged])

    @property
    def gap_mask(self) -> np.ndarray:
        """True where a point starts a new piece (after unconverged speeds)."""
        return np.array([p.gap_before for p in self.points if p.converged])

    def to_dict(self) -> dict:
        return {
            "node": self.node_label,
            "contact_stiffness": self.contact_stiffness,
            "points": [{"speed": p.speed, "amplitude_m": p.amplitude, "stable": p.stable,
                        "stability_kind": p.kind, "converged": p.converged,
                        "residual": p.residual, "gap_before": p.gap_before,
                        **({"event": p.event} if p.event else {})}
                       for p in self.points if p.converged],
            "folds": self.folds,
            "events": self.events,
            "bifurcations": self.bifurcations,
            "unconverged": self.failures,
            "time_s": self.time_s,
        }
