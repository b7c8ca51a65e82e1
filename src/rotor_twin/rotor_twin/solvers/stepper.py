"""Stateful Newmark integrator on a (reduced) model, stepped in blocks.

:class:`NewmarkIntegrator` keeps (u, u', u'', t, θ, Ω) between calls of
:meth:`step_block`, which runs the compiled kernel (``solvers.kernel``) for a
block of steps and returns the recorded outputs. Between blocks the speed
setpoint and ramp rate, the faults' ``active`` flags and ``params`` may change
(the integrator node of the ROS layer uses it this way).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from rotor_twin.errors import TimeStepConvergenceError, TimeStepWarning
from rotor_twin.reduction.craig_bampton import ReducedModel
from rotor_twin.solvers import kernel as kn
from rotor_twin.solvers import speed_profile


@dataclass
class Block:
    """Outputs of one block of steps (rows = recorded instants)."""

    t: np.ndarray  # [N] s
    speed: np.ndarray  # [N] reference speed, rad/s
    theta: np.ndarray  # [N, n_rotors] shaft angles, rad
    outputs: np.ndarray  # [N, n_out] physical outputs (m or rad)
    contact: np.ndarray  # [N, n_faults] bool: fault force non-zero
    output_names: list[str]
    fault_names: list[str]


@dataclass(frozen=True)
class IntegratorState:
    """A snapshot of :class:`NewmarkIntegrator`'s state (:meth:`~NewmarkIntegrator.snapshot`).

    Time (s), reference speed (rad/s), angle (rad), setpoint and ramp rate, the
    reduced displacement, velocity and acceleration, the interface fault force of
    the last step (the next step's Newton predictor) and the speed the step
    matrices were prepared for. The faults' ``active`` flags and parameters
    belong to the fault objects, not to this state."""

    t: float
    omega: float
    theta: float
    target: float
    ramp_rate: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    fault_force: np.ndarray
    prepared_speed: float


def _fault_name(f, i: int) -> str:
    return str(getattr(f, "name", None) or f"fault{i}")


class NewmarkIntegrator:
    """Newmark-β (average acceleration by default) with interface Newton on faults.

    ``output_matrix`` rows map physical displacements q (full model) to the
    recorded outputs (probe readings, chosen DOFs). The initial state is at
    rest (u = u' = 0) unless ``u0``/``ud0`` are given; u'' follows from the
    equation of motion. ``stats`` accumulates [Newton iterations, steps, substep
    retries, refactorisations of S]. :meth:`snapshot` and :meth:`restore` save and
    rewind the state (stepping on from a restored snapshot repeats the same steps).
    """

    def __init__(self, reduced: ReducedModel, dt: float, *, speed: float,
                 faults: list | None = None, output_matrix: np.ndarray | None = None,
                 output_names: list[str] | None = None, theta0: float = 0.0,
                 u0: np.ndarray | None = None, ud0: np.ndarray | None = None,
                 beta: float = 0.25, gamma: float = 0.5, rtol: float = 1e-10,
                 max_iter: int = 30, speed_tol: float = 0.01, record_every: int = 1):
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"time step must be positive, got {dt}")
        if not (gamma >= 0.5 and beta >= 0.25 * (gamma + 0.5) ** 2 - 1e-15):
            warnings.warn(f"Newmark beta={beta}, gamma={gamma} is not unconditionally stable",
                          TimeStepWarning, stacklevel=2)
        self.rm = reduced
        self.dt = float(dt)
        self.beta, self.gamma = float(beta), float(gamma)
        self.rtol, self.max_iter, self.speed_tol = float(rtol), int(max_iter), float(speed_tol)
        self.record_every = int(record_every)
        n = reduced.n
        self.faults = list(faults or [])
        self.fault_names = [_fault_name(f, i) for i, f in enumerate(self.faults)]

        # interface coordinates: all interface DOFs; each fault's local DOFs index into them
        b = np.asarray(reduced.interface_dofs, dtype=int)
        self.pos = np.asarray(reduced.interface_positions, dtype=np.int64)
        loc, off = [], [0]
        for name, f in zip(self.fault_names, self.faults, strict=True):
            d = np.asarray(f.dofs, dtype=int)
            if d.size > 8:
                raise ValueError(f"fault {name} acts on {d.size} DOFs; at most 8 are supported")
            idx = np.searchsorted(b, d)
            if np.any(idx >= b.size) or np.any(b[np.minimum(idx, b.size - 1)] != d):
                raise ValueError(f"fault {name} acts on DOFs {d.tolist()} that are not interface "
                                 f"DOFs of the reduced model ({b.tolist()})")
            loc.extend(idx.tolist())
            off.append(len(loc))
        self.loc = np.array(loc, dtype=np.int64)
        self.loc_off = np.array(off, dtype=np.int64)
        self.kinds = np.array([int(f.kind_code) for f in self.faults], dtype=np.int64)
        self.frotor = np.array([int(getattr(f, "rotor", 0)) for f in self.faults], dtype=np.int64)

        # matrices
        ratios = np.asarray(reduced.speed_ratios, dtype=float)
        self.matrices = kn.Matrices(
            M=np.ascontiguousarray(reduced.Mr), C=np.ascontiguousarray(reduced.Cr),
            Gs=np.ascontiguousarray(np.tensordot(ratios, reduced.Gr, axes=1)),
            K=np.ascontiguousarray(reduced.Kr), A=np.ascontiguousarray(reduced.Ur.real),
            B=np.ascontiguousarray(-reduced.Ur.imag), ratios=ratios, pos=self.pos)
        self.ratios = ratios
        if output_matrix is None:
            output_matrix = np.zeros((0, reduced.Psi.shape[0]))
        self.R = np.ascontiguousarray(np.atleast_2d(output_matrix) @ reduced.Psi)
        self.output_names = list(output_names or [f"out{i}" for i in range(self.R.shape[0])])

        m = self.pos.size
        self.prepared = kn.empty_prepared(n, m, ratios.size)
        self._RT = np.ascontiguousarray(self.R.T)
        self.stats = np.zeros(4, dtype=np.int64)
        self._Fprev = np.zeros(max(m, 1))
        self._diag = np.zeros(1 + 2 * max(m, 1))
        # the kernel's groups that stay between blocks, as the plain tuples it takes
        self._plain = (tuple(self.matrices), tuple(self.prepared))
        self._no_faults = tuple(kn.FaultData(
            kinds=self.kinds, params=np.zeros(0), par_off=np.zeros(1, dtype=np.int64),
            loc=self.loc, loc_off=self.loc_off, rotor=self.frotor,
            active=np.zeros(0, dtype=np.bool_)))

        # state
        self.t = 0.0
        self.theta = float(theta0)
        self.omega = float(speed)
        self.target = float(speed)
        self.ramp_rate = 0.0
        self.q = np.zeros(n) if u0 is None else np.array(u0, dtype=float)
        self.qd = np.zeros(n) if ud0 is None else np.array(ud0, dtype=float)
        self.qdd = self._initial_acceleration()

    # ------------------------------------------------------------------ state
    @property
    def M(self) -> np.ndarray:
        """Reduced mass matrix (kg)."""
        return self.matrices.M

    @property
    def C(self) -> np.ndarray:
        """Reduced damping matrix (N s/m), as of :meth:`set_matrices`."""
        return self.matrices.C

    @property
    def K(self) -> np.ndarray:
        """Reduced stiffness matrix (N/m), as of :meth:`set_matrices`."""
        return self.matrices.K

    @property
    def thetas(self) -> np.ndarray:
        """Shaft angle of every rotor (rad)."""
        return self.ratios * self.theta

    @property
    def speeds(self) -> np.ndarray:
        return self.ratios * self.omega

    def physical_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Physical displacements and velocities of the full model (Ψ u, Ψ u')."""
        return self.rm.recover(self.q), self.rm.recover(self.qd)

    def _unbalance(self, omega: float, theta: float, alpha: float) -> np.ndarray:
        w, th, al = self.ratios * omega, self.ratios * theta, self.ratios * alpha
        c, s = np.cos(th), np.sin(th)
        return (w**2 * c + al * s) @ self.matrices.A + (w**2 * s - al * c) @ self.matrices.B

    def _fault_force_reduced(self) -> np.ndarray:
        f = np.zeros(self.rm.n)
        z, zd = self.q[self.pos], self.qd[self.pos]
        for k, flt in enumerate(self.faults):
            if not flt.active:
                continue
            sel = self.loc[self.loc_off[k]:self.loc_off[k + 1]]
            r = self.ratios[self.frotor[k]]
            fl, _, _ = flt.evaluate(z[sel][None], zd[sel][None], np.array([r * self.theta]),
                                    np.array([r * self.omega]))
            f[self.pos[sel]] += fl[0]
        return f

    def _initial_acceleration(self) -> np.ndarray:
        mx = self.matrices
        rhs = (self._unbalance(self.omega, self.theta, 0.0)
               - (mx.C + self.omega * mx.Gs) @ self.qd - mx.K @ self.q
               - self._fault_force_reduced())
        return np.linalg.solve(mx.M, rhs)

    def snapshot(self) -> IntegratorState:
        """The state now (copies): :meth:`restore` returns to it."""
        return IntegratorState(self.t, self.omega, self.theta, self.target, self.ramp_rate,
                               self.q.copy(), self.qd.copy(), self.qdd.copy(),
                               self._Fprev.copy(), float(self.prepared.speed[0]))

    def restore(self, state: IntegratorState) -> None:
        """Back to a :meth:`snapshot` of this integrator: stepping on repeats the
        steps taken from it exactly (the step matrices are prepared again for the
        snapshot's speed if they changed since)."""
        if state.q.shape != self.q.shape or state.fault_force.shape != self._Fprev.shape:
            raise ValueError(f"state of a model with {state.q.size} coordinates and "
                             f"{state.fault_force.size} interface DOFs cannot restore an "
                             f"integrator with {self.q.size} and {self._Fprev.size}")
        self.t, self.omega, self.theta = state.t, state.omega, state.theta
        self.target, self.ramp_rate = state.target, state.ramp_rate
        self.q[:], self.qd[:], self.qdd[:] = state.q, state.qd, state.qdd
        self._Fprev[:] = state.fault_force
        w = state.prepared_speed
        speed = self.prepared.speed
        if not (w == speed[0] or (np.isnan(w) and np.isnan(speed[0]))):
            speed[0] = np.nan
            if not np.isnan(w):
                kn.prepare(self._plain[0], w, 1.0 / (self.beta * self.dt * self.dt),
                           self.gamma / (self.beta * self.dt), self._plain[1])
                speed[0] = w

    def set_matrices(self, K: np.ndarray, C: np.ndarray) -> None:
        """New reduced stiffness and damping (N/m, N s/m; e.g. speed-dependent bearings
        taken at another speed), kept as given when contiguous (a saved ``K`` stays
        its own); the step matrices are prepared again at the next step."""
        self.matrices = self.matrices._replace(K=np.ascontiguousarray(K, dtype=float),
                                               C=np.ascontiguousarray(C, dtype=float))
        self._plain = (tuple(self.matrices), self._plain[1])
        self.prepared.speed[0] = np.nan

    # --------------------------------------------------------------- controls
    def set_speed(self, target: float, ramp_rate: float | None = None) -> None:
        """New speed setpoint (rad/s), reached at ``ramp_rate`` rad/s² (None or 0:
        at once, without an acceleration impulse)."""
        if not np.isfinite(target) or target < 0:
            raise ValueError(f"speed setpoint must be a finite number >= 0, got {target}")
        self.target = float(target)
        self.ramp_rate = 0.0 if ramp_rate is None else abs(float(ramp_rate))
        if self.ramp_rate == 0.0:
            self.omega = self.target

    def fault(self, name: str):
        try:
            return self.faults[self.fault_names.index(name)]
        except ValueError:
            raise KeyError(f"no fault {name!r} (faults: {', '.join(self.fault_names)})") from None

    def set_fault_active(self, name: str, active: bool) -> None:
        self.fault(name).active = bool(active)

    # ---------------------------------------------------------------- stepping
    def speed_schedule(self, n_steps: int, speed: np.ndarray | None = None):
        """(Ω, θ, Ω') at the ends of the next ``n_steps`` steps."""
        if speed is not None:
            return speed_profile.from_samples(speed, self.omega, self.theta, self.dt)
        return speed_profile.ramp(self.omega, self.theta, self.target, self.ramp_rate,
                                  self.dt, n_steps)

    def step_block(self, n_steps: int, target: float | None = None,
                   ramp_rate: float | None = None, speed: np.ndarray | None = None) -> Block:
        """Advance ``n_steps`` steps; record every ``record_every``-th.

        Give ``target`` (and ``ramp_rate``) to change the setpoint first, or
        ``speed`` (array of reference speeds at the step ends) for an arbitrary
        profile. Raises :class:`TimeStepConvergenceError` if a step fails (the state is
        then that at the start of the failed step)."""
        if target is not None:
            self.set_speed(target, ramp_rate)
        elif ramp_rate is not None:
            self.ramp_rate = abs(float(ramp_rate))
        n_steps = int(n_steps)
        w, th, al = self.speed_schedule(n_steps, speed)
        n_rec = n_steps // self.record_every
        out = np.zeros((n_rec, self.R.shape[0]))
        contact = np.zeros((n_rec, len(self.faults)), dtype=np.uint8)
        if self.faults:
            params = [np.asarray(f.params, dtype=float).ravel() for f in self.faults]
            faults = (self.kinds, np.concatenate(params),
                      np.cumsum([0] + [p.size for p in params]).astype(np.int64), self.loc,
                      self.loc_off, self.frotor,
                      np.array([bool(f.active) for f in self.faults], dtype=np.bool_))
        else:
            faults = self._no_faults
        clock = np.array([self.t, self.omega, self.theta])
        t_start = self.t
        matrices, prepared = self._plain
        # the groups as plain tuples in the layouts of kn.Schedule, Matrices, Prepared,
        # StepState, FaultData, Outputs, Options (plain: typed in C, kernel module doc)
        status, k = kn.run_block(
            n_steps, (w, th, al), matrices, prepared,
            (clock, self.q, self.qd, self.qdd, self._Fprev), faults,
            (self._RT, out, contact, self._diag, self.stats),
            (self.dt, self.beta, self.gamma, self.rtol, self.max_iter, self.speed_tol,
             self.record_every))
        self.t, self.omega, self.theta = clock
        if status != kn.STATUS_OK:
            raise self._failure(k, w, status)
        idx = slice(self.record_every - 1, n_steps, self.record_every)
        return Block(t=t_start + self.dt * np.arange(self.record_every, n_steps + 1,
                                                     self.record_every)[:n_rec],
                     speed=w[idx], theta=th[idx, None] * self.ratios[None, :], outputs=out,
                     contact=contact.astype(bool), output_names=self.output_names,
                     fault_names=self.fault_names)

    def _failure(self, k: int, w: np.ndarray, status: int) -> TimeStepConvergenceError:
        m = self.pos.size
        z, zd = self._diag[1:1 + m], self._diag[1 + m:1 + 2 * m]
        states = {}
        for i, name in enumerate(self.fault_names):
            sel = self.loc[self.loc_off[i]:self.loc_off[i + 1]]
            states[name] = {"q": z[sel].tolist(), "qd": zd[sel].tolist()}
        reason = "Newton" if status == kn.STATUS_NEWTON else "speed-change iteration"
        return TimeStepConvergenceError(self.t + self.dt, float(w[k]), float(self._diag[0]), states,
                                reason)


def check_time_step(dt: float, max_excitation_rad_s: float,
                    max_mode_rad_s: float | None = None, *, min_steps_per_period: int = 20,
                    max_mode_phase: float = np.pi) -> list[str]:
    """Warnings (also issued as :class:`TimeStepWarning`) when ``dt`` is too coarse.

    The excitation (highest rotor speed) needs ``min_steps_per_period`` steps per
    period (average acceleration: period error ≈ (ω dt)²/12, 0.8 % at 20).
    A retained mode with ω dt > ``max_mode_phase`` (π: fewer than two steps
    per period) is not resolved — it costs work and adds nothing: keep fewer
    modes or take a smaller step.
    """
    msgs = []
    if max_excitation_rad_s > 0:
        spp = 2 * np.pi / (max_excitation_rad_s * dt)
        if spp < min_steps_per_period:
            msgs.append(f"time step {dt:.3g} s gives only {spp:.1f} steps per period of the "
                        f"excitation at {max_excitation_rad_s:.4g} rad/s (need >= "
                        f"{min_steps_per_period}); increase steps per revolution")
    if max_mode_rad_s is not None and max_mode_rad_s * dt > max_mode_phase:
        msgs.append(f"time step {dt:.3g} s does not resolve the highest retained mode "
                    f"({max_mode_rad_s:.4g} rad/s, ω·dt = {max_mode_rad_s * dt:.2f} > "
                    f"{max_mode_phase}); use fewer modes or more steps per revolution")
    for msg in msgs:
        warnings.warn(msg, TimeStepWarning, stacklevel=3)
    return msgs
