"""ROS-free core of the integrator node: speed commands, fault commands, block stepping.

The integrator node only moves messages; what a command means (is it valid, how the speed
ramps, which fault changes, what happens when the solver fails) is decided here, so it is
tested without DDS. The time stepping itself is the library's block stepper
(:mod:`rotor_twin.solvers.time_response`, Craig–Bampton + compiled Newmark kernel); while that
module is not available a small modal Newmark stepper (linear, no faults) stands in.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from rotor_twin.model.assembly import RotorModel

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class CommandResult:
    """Outcome of a speed or fault command: accepted, or refused with a reason."""

    accepted: bool
    reason: str = ""


@dataclass
class ProbeBlockData:
    """One block of simulated probe samples (SI units)."""

    sequence: int
    t0_s: float
    sample_rate_hz: float
    probe_names: list[str]
    probes: np.ndarray  # [n_probes, n] displacement (m)
    speed_rad_s: np.ndarray  # [n] reference rotor spin speed
    shaft_angle_rad: np.ndarray  # [n] reference rotor angle (unwrapped)
    keyphasor_times: np.ndarray  # once-per-rev marks inside the block (s)
    contact: np.ndarray | None = None  # [n] any fault contact, when the stepper reports it


def check_speed_command(target_rad_s: float, ramp_rad_s2: float, max_rad_s: float) -> str:
    """Why a speed command is refused ('' when it is valid)."""
    if not math.isfinite(target_rad_s):
        return f"target speed must be a finite number, got {target_rad_s}"
    if target_rad_s < 0.0:
        return f"target speed must be >= 0 rad/s, got {target_rad_s:g}"
    if target_rad_s > max_rad_s:
        return (f"target speed {target_rad_s:g} rad/s is above the rotor file's maximum "
                f"speed.max_rad_s = {max_rad_s:g} rad/s")
    if not math.isfinite(ramp_rad_s2) or ramp_rad_s2 < 0.0:
        return f"ramp must be a finite number >= 0 rad/s^2 (0 = default), got {ramp_rad_s2}"
    return ""


class SpeedRamp:
    """Reference spin speed moving toward a setpoint at a constant rate (rad/s, rad/s²)."""

    def __init__(self, speed_rad_s: float, ramp_rad_s2: float) -> None:
        self.speed = float(speed_rad_s)
        self.target = float(speed_rad_s)
        self.ramp = float(ramp_rad_s2)

    def command(self, target_rad_s: float, ramp_rad_s2: float) -> None:
        self.target = float(target_rad_s)
        self.ramp = float(ramp_rad_s2)

    def advance(self, n: int, dt: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Speeds at the next ``n`` samples (the first is the current speed), their
        accelerations, and the speed at the sample after them (the new current speed)."""
        k = np.arange(n + 1) * dt
        gap = self.target - self.speed
        if gap == 0.0:
            s = np.full(n + 1, self.speed)
        else:
            s = self.speed + np.sign(gap) * np.minimum(self.ramp * k, abs(gap))
        accel = np.diff(s) / dt
        self.speed = float(s[-1])
        return s[:-1], accel, float(s[-1])


def parse_value(text: str) -> object:
    """A parameter value given as text: YAML scalar (number, bool, string)."""
    import yaml

    try:
        v = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"cannot read parameter value {text!r}: {exc}") from None
    if isinstance(v, (dict, list)):
        raise ValueError(f"parameter value {text!r} must be a single number, bool or word")
    return v


def keyphasor_times(t: np.ndarray, angle: np.ndarray, angle_before: float) -> np.ndarray:
    """Times at which the unwrapped shaft angle crosses a multiple of 2π (linear interp.)."""
    a = np.concatenate(([angle_before], angle))
    dt = t[1] - t[0] if len(t) > 1 else 0.0
    tt = np.concatenate(([t[0] - dt], t))
    rev = np.floor(a / TWO_PI)
    idx = np.nonzero(rev[1:] > rev[:-1])[0]
    mark = (rev[idx] + 1.0) * TWO_PI
    frac = (mark - a[idx]) / (a[idx + 1] - a[idx])
    return tt[idx] + frac * (tt[idx + 1] - tt[idx])


class _ModalNewmarkStepper:
    """Stand-in block stepper: linear, ``n_modes`` undamped modes, Newmark average
    acceleration with speed-dependent gyroscopics (held constant over a block)."""

    note = "linear modal stand-in without faults (rotor_twin.solvers.stepper not available)"

    def __init__(self, model: RotorModel, n_modes: int, dt: float) -> None:
        import scipy.linalg as sla

        w2, phi = sla.eigh(model.K, model.M, subset_by_index=[0, n_modes - 1])
        self.model, self.phi, self.w2, self.dt = model, phi, w2, dt
        self.C = phi.T @ model.C @ phi
        self.G = np.stack([phi.T @ g @ phi for g in model.G])
        self.P = model.probe_matrix() @ phi
        self.faults: list = []
        self.reset()

    def set_faults(self, faults: list) -> None:
        if any(f.active for f in faults):
            raise ValueError("the stand-in modal stepper has no fault forces (needs "
                             "rotor_twin.solvers.time_response)")
        self.faults = faults

    def reset(self) -> None:
        n = len(self.w2)
        self.q, self.qd, self.qdd = np.zeros(n), np.zeros(n), np.zeros(n)

    def advance(self, w: np.ndarray, theta0: float, speed0: float):
        """Step to the step-end speeds ``w``; (angles, probes [n_probes, n], contact)."""
        m, h = self.model, self.dt
        ratios = m.speed_ratios
        prev = np.concatenate(([speed0], w[:-1]))
        theta = theta0 + np.cumsum(0.5 * (prev + w)) * h
        accel = (w - prev) / h
        Ceff = self.C + np.tensordot(ratios * w.mean(), self.G, axes=1)
        K = np.diag(self.w2)
        Sinv = np.linalg.inv(np.eye(len(self.w2)) + 0.5 * h * Ceff + 0.25 * h * h * K)
        out = np.empty((self.P.shape[0], len(w)))
        q, qd, qdd = self.q, self.qd, self.qdd
        for k in range(len(w)):
            f = self.phi.T @ m.unbalance_force(ratios * theta[k], ratios * w[k], ratios * accel[k])
            qp = q + h * qd + 0.25 * h * h * qdd
            qdp = qd + 0.5 * h * qdd
            qdd = Sinv @ (f - Ceff @ qdp - K @ qp)
            q, qd = qp + 0.25 * h * h * qdd, qdp + 0.5 * h * qdd
            out[:, k] = self.P @ q
        self.q, self.qd, self.qdd = q, qd, qdd
        return theta, out, None


class _CraigBamptonStepper:
    """The library's block stepper: Craig–Bampton reduction (fault DOFs kept physical) and
    the compiled Newmark kernel with interface Newton on the fault forces."""

    note = "Craig-Bampton + compiled Newmark kernel (rotor_twin.solvers.stepper)"

    def __init__(self, model: RotorModel, n_modes: int, dt: float, speed: float,
                 interface_dofs: np.ndarray) -> None:
        self.model, self.n_modes, self.dt = model, int(n_modes), dt
        self.P = model.probe_matrix()
        self.names = [p.name for p in model.probes]
        self.faults: list = []
        self.speed, self.theta = float(speed), 0.0
        self._reduce(np.asarray(interface_dofs, dtype=int))
        self.reset()

    def _reduce(self, dofs: np.ndarray) -> None:
        from rotor_twin.reduction.craig_bampton import craig_bampton

        self.interface = np.unique(dofs)
        self.reduced = craig_bampton(self.model, self.interface, self.n_modes)

    def _integrator(self, u0=None, ud0=None):
        from rotor_twin.solvers.stepper import NewmarkIntegrator

        return NewmarkIntegrator(self.reduced, self.dt, speed=self.speed, faults=self.faults,
                                 output_matrix=self.P, output_names=self.names,
                                 theta0=self.theta, u0=u0, ud0=ud0)

    def reset(self) -> None:
        self.integ = self._integrator()

    def set_faults(self, faults: list) -> None:
        dofs = np.unique(np.concatenate([np.asarray(f.dofs, int) for f in faults] or [[]]))
        self.faults = list(faults)
        self.speed, self.theta = self.integ.omega, self.integ.theta
        if np.setdiff1d(dofs, self.interface).size:  # new location: new reduction, from rest
            self._reduce(np.union1d(self.interface, dofs).astype(int))
            self.reset()
        else:
            self.integ = self._integrator(self.integ.q, self.integ.qd)

    def advance(self, w: np.ndarray, theta0: float, speed0: float):
        self.integ.omega, self.integ.theta = float(speed0), float(theta0)
        b = self.integ.step_block(len(w), speed=w)
        self.speed, self.theta = self.integ.omega, self.integ.theta
        return b.theta[:, 0] / self.model.speed_ratios[0], b.outputs.T, \
            b.contact.any(axis=1) if b.contact.size else None


def make_stepper(model: RotorModel, n_modes: int, dt: float, speed: float):
    """The library stepper when available, else the linear stand-in."""
    try:
        import rotor_twin.solvers.stepper  # noqa: F401
    except ImportError:
        return _ModalNewmarkStepper(model, n_modes, dt)
    dofs: list[int] = []
    try:
        from rotor_twin.faults import registry

        for f in registry.build_faults(model):
            dofs.extend(int(d) for d in f.dofs)
    except Exception:  # noqa: BLE001 (faults of unknown kinds: no interface for them)
        pass
    cb = _CraigBamptonStepper(model, n_modes, dt, speed, np.array(dofs, dtype=int))
    try:  # dry run (compiles the kernel): a broken library build falls back, with a note
        cb.advance(np.full(2, speed), 0.0, speed)
        cb.reset()
    except Exception as exc:  # noqa: BLE001
        stand_in = _ModalNewmarkStepper(model, n_modes, dt)
        stand_in.note = (f"library stepper unusable ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0]}); linear modal stand-in without faults")
        return stand_in
    cb.theta = 0.0
    return cb


class TwinSimulation:
    """The running twin: a rotor model stepped block by block at a fixed sample rate.

    Commands (:meth:`command_speed`, :meth:`command_fault`) are validated and either
    applied between blocks or refused with a reason, leaving everything as it was.
    :meth:`step_block` never raises for a solver failure: the state is reset, the failure
    is kept in :attr:`last_failure` and counted, and the next block starts from rest.
    """

    def __init__(
        self,
        model: RotorModel,
        *,
        n_modes: int = 20,
        sample_rate_hz: float = 10_000.0,
        initial_speed_rad_s: float | None = None,
        default_ramp_rad_s2: float = 50.0,
        faults_active: Iterable[str] = (),
    ) -> None:
        if sample_rate_hz <= 0 or not math.isfinite(sample_rate_hz):
            raise ValueError(f"sample_rate_hz must be positive, got {sample_rate_hz}")
        if default_ramp_rad_s2 <= 0 or not math.isfinite(default_ramp_rad_s2):
            raise ValueError(f"default_ramp_rad_s2 must be positive, got {default_ramp_rad_s2}")
        speed0 = model.default_speed_rad_s if initial_speed_rad_s is None else initial_speed_rad_s
        reason = check_speed_command(speed0, 0.0, model.max_speed_rad_s)
        if reason:
            raise ValueError(f"initial_speed_rad_s: {reason}")
        self.model = model
        self.max_speed_rad_s = float(model.max_speed_rad_s)
        self.sample_rate_hz = float(sample_rate_hz)
        self.dt = 1.0 / self.sample_rate_hz
        self.default_ramp_rad_s2 = float(default_ramp_rad_s2)
        self.probe_names = [p.name for p in model.probes]
        self.ramp = SpeedRamp(speed0, self.default_ramp_rad_s2)
        self.theta = 0.0
        self.samples_done = 0
        self.sequence = 0
        self.failures = 0
        self.last_failure = ""
        self.last_failure_time_s = -math.inf
        self.stepper = make_stepper(model, n_modes, self.dt, speed0)
        self.fault_kinds = {f.name: f.kind for f in model.fault_specs}
        self.faults: dict = {}  # name -> rotor_twin.faults Fault
        self.active_faults: set[str] = set()
        for name in faults_active:
            res = self.command_fault(name, "", "inject", {})
            if not res.accepted:
                raise ValueError(f"faults_active: {res.reason}")

    # ------------------------------------------------------------------ state
    @property
    def time_s(self) -> float:
        """Simulated time of the next sample (s)."""
        return self.samples_done * self.dt

    @property
    def speed_rad_s(self) -> float:
        return self.ramp.speed

    @property
    def target_rad_s(self) -> float:
        return self.ramp.target

    # ------------------------------------------------------------------ commands
    def command_speed(self, target_rad_s: float, ramp_rad_s2: float = 0.0) -> CommandResult:
        """Ramp the reference speed to ``target_rad_s`` (``ramp_rad_s2`` 0 = default)."""
        reason = check_speed_command(target_rad_s, ramp_rad_s2, self.max_speed_rad_s)
        if reason:
            return CommandResult(False, reason)
        self.ramp.command(target_rad_s, ramp_rad_s2 or self.default_ramp_rad_s2)
        return CommandResult(True)

    def command_fault(self, name: str, kind: str, action: str,
                      parameters: Mapping[str, str]) -> CommandResult:
        """Inject, change or clear a fault by name: one from the rotor file, or a new one
        (``kind`` + ``parameters``). Parameter values are YAML scalars given as text;
        the fault library validates them and its message is the refusal reason."""
        if action not in ("inject", "change", "clear"):
            return CommandResult(False, f"action must be inject, change or clear, got {action!r}")
        if not name:
            return CommandResult(False, "fault name is empty")
        try:
            values = {str(k): parse_value(v) for k, v in parameters.items()}
        except ValueError as exc:
            return CommandResult(False, str(exc))
        try:
            from rotor_twin.faults import registry
        except ImportError:
            return CommandResult(False, "fault commands need rotor_twin.faults, which is not "
                                 "available in this build")
        known = name in self.faults or name in self.fault_kinds
        if action != "inject" and not known:
            return CommandResult(False, f"no fault named {name!r} (rotor file faults: "
                                 f"{', '.join(self.fault_kinds) or 'none'}; injected: "
                                 f"{', '.join(sorted(self.faults)) or 'none'})")
        try:
            if action == "clear":
                if name in self.faults:
                    self.faults[name].set_params(active=False)
            elif name in self.faults:
                if kind and kind != self.faults[name].kind:
                    return CommandResult(False, f"fault {name!r} is a {self.faults[name].kind}"
                                         f", not a {kind}; choose another name")
                self.faults[name].set_params(**values, **({"active": True}
                                                          if action == "inject" else {}))
            elif name in self.fault_kinds:
                if kind and kind != self.fault_kinds[name]:
                    return CommandResult(False, f"fault {name!r} is a {self.fault_kinds[name]}"
                                         f" in the rotor file, not a {kind}")
                over = {**values, "active": action == "inject"}
                self.faults[name] = registry.build_faults(self.model, [name], {name: over})[0]
            else:
                if not kind:
                    return CommandResult(False, f"fault {name!r} is not in the rotor file: "
                                         "give its kind and parameters")
                self.faults[name] = registry.make_fault(self.model, name, kind,
                                                        {**values, "active": True})
            self.stepper.set_faults(list(self.faults.values()))
        except Exception as exc:  # the library's validation message is the reason
            return CommandResult(False, str(exc))
        self.active_faults = {n for n, f in self.faults.items() if f.active}
        return CommandResult(True)

    # ------------------------------------------------------------------ stepping
    def step_block(self, n: int) -> ProbeBlockData | None:
        """Advance ``n`` samples; the block, or None after a solver failure (state reset)."""
        t = self.time_s + np.arange(1, n + 1) * self.dt  # samples at the step ends
        speed0, theta0 = self.ramp.speed, self.theta
        s, _, s_next = self.ramp.advance(n, self.dt)
        w = np.concatenate((s[1:], [s_next]))
        try:
            with np.errstate(all="raise"):
                theta, probes, contact = self.stepper.advance(w, theta0, speed0)
            if not np.all(np.isfinite(probes)):
                raise FloatingPointError("non-finite probe displacement")
        except Exception as exc:  # noqa: BLE001 (any solver failure: report, reset, go on)
            self.failures += 1
            self.last_failure_time_s = float(t[0])
            self.last_failure = (f"solver failure at t = {t[0]:.4f} s "
                                 f"({type(exc).__name__}: {exc}); state reset to rest")
            theta = theta0 + np.cumsum(0.5 * (np.concatenate(([speed0], w[:-1])) + w)) * self.dt
            self.stepper.speed, self.stepper.theta = float(w[-1]), float(theta[-1])
            self.stepper.reset()
            self._advance(n, float(theta[-1]))
            return None
        block = ProbeBlockData(
            sequence=self.sequence,
            t0_s=float(t[0]),
            sample_rate_hz=self.sample_rate_hz,
            probe_names=self.probe_names,
            probes=probes,
            speed_rad_s=w,
            shaft_angle_rad=theta,
            keyphasor_times=keyphasor_times(t, theta, theta0),
            contact=contact,
        )
        self.sequence += 1
        self._advance(n, float(theta[-1]))
        return block

    def _advance(self, n: int, theta_next: float) -> None:
        self.samples_done += n
        self.theta = theta_next
