"""The twin's simulation: speed commands, fault commands, block stepping.

The ROS-free core of the integrator node, and the twin that the detection studies and
the estimation's twin recordings run without ROS. The integrator node only moves
messages; what a command means (is it valid, how the speed ramps, which fault changes,
what happens when the solver fails) is decided here, so it is tested without DDS. The
time stepping itself is the library's block stepper
(:class:`rotor_twin.solvers.stepper.NewmarkIntegrator`: Craig–Bampton reduction +
compiled Newmark kernel with the fault forces).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from rotor_twin.faults import registry
from rotor_twin.io.yaml_reader import clip, parse_parameter
from rotor_twin.model.assembly import RotorModel
from rotor_twin.model.bearings import SpeedFollower, SpeedOutOfRangeError
from rotor_twin.signals.order_tracking import keyphasor_marks
from rotor_twin.solvers.speed_profile import SpeedRamp


@dataclass(frozen=True)
class CommandResult:
    """Outcome of a speed or fault command: accepted, or refused with a reason (at most
    :data:`MAX_REASON_CHARS` characters: long inputs are not echoed in full)."""

    accepted: bool
    reason: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", clip(" ".join(str(self.reason).split()),
                                                MAX_REASON_CHARS))


MAX_REASON_CHARS = 300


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
    target_speed_rad_s: float = math.nan  # commanded (ramp target) speed at the block's end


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


def check_bearing_tables(model: RotorModel, target_rad_s: float) -> str:
    """Why a speed is refused by a bearing table that refuses speeds outside its range
    ('' when every table takes it). A ramp between two accepted speeds stays inside."""
    if model.supports is None or not math.isfinite(target_rad_s):
        return ""
    try:
        model.supports.check([target_rad_s])
    except SpeedOutOfRangeError as exc:
        return str(exc)
    return ""


def parse_value(text: str) -> object:
    """A parameter value given as text, read as a user writes it (``1e9``, ``1.0e-4``,
    ``true``, a name; hex and other surprises refused): :func:`parse_parameter`."""
    return parse_parameter(text)


class CraigBamptonStepper:
    """The library's block stepper: Craig–Bampton reduction (the active faults' DOFs kept
    physical) and the compiled Newmark kernel with interface Newton on the fault forces.

    Only the DOFs of *active* faults are interface DOFs: the kernel's Newton loop then
    works on exactly the coordinates that carry a force (a healthy run has none). When the
    active set changes its DOFs, or a fault replacing a bearing (oil film) is switched, the
    model is reduced again and the motion carried over by the mass-weighted projection
    ``u = Mr⁻¹ Ψᵀ M q`` of the physical displacement and velocity, so an injection does not
    restart the rotor from rest.
    """

    def __init__(self, model: RotorModel, n_modes: int, dt: float, speed: float) -> None:
        self.model, self.n_modes, self.dt = model, int(n_modes), dt
        self.P = model.probe_matrix()
        self.names = [p.name for p in model.probes]
        self.faults: list = []
        self.speed, self.theta = float(speed), 0.0
        self.bearing_speed = float(speed)  # table bearings' coefficients taken here
        self._key: tuple | None = None
        self._reductions: dict[tuple, tuple] = {}
        self._reduce((), ())
        self.reset()

    @property
    def note(self) -> str:
        return (f"Craig-Bampton ({self.n_modes} modes + {self.reduced.interface_dofs.size} "
                f"interface DOFs) + compiled Newmark kernel")

    def _reduce(self, dofs: tuple, replaced: tuple) -> None:
        from rotor_twin.reduction.craig_bampton import craig_bampton

        key = (dofs, replaced)
        if key not in self._reductions:
            m = self.model.without_bearings(list(replaced)) if replaced else self.model
            iface = np.array(dofs, dtype=int)
            sup = m.supports  # table bearings: their DOFs in the interface, followed
            if sup is not None:
                iface = np.union1d(iface, np.asarray(sup.dofs, dtype=int))
            rm = craig_bampton(m, iface, self.n_modes)
            follow = None if sup is None else SpeedFollower(sup, rm.Psi, rm.Kr, rm.Cr)
            Mphys = m.M
            self._reductions[key] = (rm, np.linalg.solve(rm.Mr, rm.Psi.T @ Mphys), follow)
        self._key = key
        self.reduced, self.projector, self.follow = self._reductions[key]
        self.interface = self.reduced.interface_dofs

    def _integrator(self, u0=None, ud0=None):
        from rotor_twin.solvers.stepper import NewmarkIntegrator

        active = [f for f in self.faults if f.active]
        rm = self.reduced
        if self.follow is not None:  # the table bearings at the speed they were taken at
            K, C = self.follow.matrices(self.bearing_speed)
            rm = dataclasses.replace(rm, Kr=K, Cr=C)
        return NewmarkIntegrator(rm, self.dt, speed=self.speed, faults=active,
                                 output_matrix=self.P, output_names=self.names,
                                 theta0=self.theta, u0=u0, ud0=ud0)

    def reset(self) -> None:
        """Back to rest (after a solver failure)."""
        self.integ = self._integrator()

    def set_faults(self, faults: list) -> None:
        active = [f for f in faults if f.active]
        dofs = tuple(np.unique(np.concatenate([np.asarray(f.dofs, int) for f in active]
                                              or [np.zeros(0, int)])).tolist())
        replaced = tuple(sorted({f.replaces_bearing for f in active if f.replaces_bearing}))
        q, qd = self.integ.physical_state()
        self.speed, self.theta = self.integ.omega, self.integ.theta
        self.faults = list(faults)
        if (dofs, replaced) != self._key:
            self._reduce(dofs, replaced)
        self.integ = self._integrator(self.projector @ q, self.projector @ qd)

    def save_state(self) -> tuple:
        """The integrator's state (to rewind: a multi-block call after a failure, blocks
        stepped ahead of a command); stepping on from it repeats the same steps bitwise
        (:meth:`NewmarkIntegrator.snapshot`; the table bearings' K, C are kept with it)."""
        g = self.integ
        return g, g.snapshot(), self.speed, self.theta, self.bearing_speed, g.K, g.C

    def restore_state(self, saved: tuple) -> None:
        g, snapshot, self.speed, self.theta, self.bearing_speed, K, C = saved
        self.integ = g
        if K is not g.K or C is not g.C:
            g.set_matrices(K, C)
        g.restore(snapshot)

    def advance(self, w: np.ndarray, theta0: float, speed0: float):
        """Step to the step-end speeds ``w``; (angles, probes [n_probes, n], contact).

        Table bearings follow the speed: where it leaves the band around the speed their
        coefficients were taken at (:class:`~rotor_twin.model.bearings.SpeedFollower`),
        the block is split and the reduced K, C are taken anew (the step matrices with
        them); at constant speed nothing changes."""
        self.integ.omega, self.integ.theta = float(speed0), float(theta0)
        w = np.asarray(w, dtype=float)
        if self.follow is None:
            blocks = [self.integ.step_block(len(w), speed=w)]
        else:
            blocks, start = [], 0
            while start < w.size:
                prev = float(speed0) if start == 0 else float(w[start - 1])
                k = start + self.follow.outside_band(w[start:], self.bearing_speed, prev)
                if k > start:
                    blocks.append(self.integ.step_block(k - start, speed=w[start:k]))
                if k < w.size:
                    self._take_bearings_at(float(w[k]))
                start = k
        self.speed, self.theta = self.integ.omega, self.integ.theta
        theta = np.concatenate([b.theta[:, 0] for b in blocks])
        outputs = np.concatenate([b.outputs for b in blocks], axis=0)
        contact = np.concatenate([b.contact for b in blocks], axis=0)
        return theta / self.model.speed_ratios[0], outputs.T, \
            contact.any(axis=1) if contact.size else None

    def _take_bearings_at(self, speed: float) -> None:
        """The integrator's reduced K, C with the table bearings at ``speed`` (new arrays,
        so a saved state keeps its own), its step matrices prepared again."""
        self.integ.set_matrices(*self.follow.matrices(speed))
        self.bearing_speed = speed


def make_stepper(model: RotorModel, n_modes: int, dt: float, speed: float,
                 progress: Callable[[str], None] | None = None) -> CraigBamptonStepper:
    """The Craig–Bampton stepper, compiled and checked by a two-step dry run, healthy and
    with each fault the rotor file declares active in turn, so a fault injected later
    never waits for a kernel variant to compile (nor for its reduction: it is kept).
    A broken library build fails here, at start-up, with the library's message.
    ``progress`` is told each phase ("compiling kernels: time stepping with rub (rub)")."""
    say = progress or (lambda _phase: None)
    say(f"reducing the model (Craig-Bampton, {n_modes} modes)")
    cb = CraigBamptonStepper(model, n_modes, dt, speed)
    say("compiling kernels: time stepping")
    cb.advance(np.full(2, speed), 0.0, speed)
    for spec in model.fault_specs:
        say(f"compiling kernels: time stepping with {spec.kind} ({spec.name})")
        try:
            fault = registry.build_faults(model, [spec.name], {spec.name: {"active": True}})[0]
            cb.set_faults([fault])
            cb.advance(np.full(2, speed), 0.0, speed)
        except Exception as exc:  # noqa: BLE001 (its injection will be refused with this)
            say(f"warning: fault {spec.name!r} not compiled ahead ({type(exc).__name__}: "
                f"{exc})")
    cb.faults = []
    cb._reduce((), ())
    cb.speed, cb.theta = float(speed), 0.0
    cb.reset()
    return cb


class TwinSimulation:
    """The running twin: a rotor model stepped block by block at a fixed sample rate.

    Commands (:meth:`command_speed`, :meth:`command_fault`) are validated and either
    applied between blocks or refused with a reason, leaving everything as it was.
    :meth:`step_block` never raises for a solver failure: the state is reset, the failure
    is kept in :attr:`last_failure` and counted, and the next block starts from rest.
    ``progress`` is told what start-up is doing (reducing, compiling each kernel variant).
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
        progress: Callable[[str], None] | None = None,
    ) -> None:
        if sample_rate_hz <= 0 or not math.isfinite(sample_rate_hz):
            raise ValueError(f"sample_rate_hz must be positive, got {sample_rate_hz}")
        if default_ramp_rad_s2 <= 0 or not math.isfinite(default_ramp_rad_s2):
            raise ValueError(f"default_ramp_rad_s2 must be positive, got {default_ramp_rad_s2}")
        speed0 = model.default_speed_rad_s if initial_speed_rad_s is None else initial_speed_rad_s
        reason = (check_speed_command(speed0, 0.0, model.max_speed_rad_s)
                  or check_bearing_tables(model, speed0))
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
        self.stepper = make_stepper(model, n_modes, self.dt, speed0, progress)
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
    def speed_command_problem(self, target_rad_s: float, ramp_rad_s2: float = 0.0) -> str:
        """Why :meth:`command_speed` refuses this command ('' = it accepts it); depends
        on the model only, not on the state, and changes nothing."""
        return (check_speed_command(target_rad_s, ramp_rad_s2, self.max_speed_rad_s)
                or check_bearing_tables(self.model, target_rad_s))

    def command_speed(self, target_rad_s: float, ramp_rad_s2: float = 0.0) -> CommandResult:
        """Ramp the reference speed to ``target_rad_s`` (``ramp_rad_s2`` 0 = default)."""
        reason = self.speed_command_problem(target_rad_s, ramp_rad_s2)
        if reason:
            return CommandResult(False, reason)
        self.ramp.command(target_rad_s, ramp_rad_s2 or self.default_ramp_rad_s2)
        return CommandResult(True)

    def fault_command_problem(self, name: str, kind: str, action: str,
                              parameters: Mapping[str, str]) -> str:
        """Why :meth:`command_fault` refuses this command before the fault library judges
        its values ('' = it goes on to the library): an unknown action or fault, a kind
        that is not the fault's, a value that is not a number or a name. Depends on the
        request and the faults known only, and changes nothing."""
        if action not in ("inject", "change", "clear"):
            return f"action must be inject, change or clear, got {action!r}"
        if not name:
            return "fault name is empty"
        try:
            for value in parameters.values():
                parse_value(value)
        except ValueError as exc:
            return str(exc)
        if name in self.faults:
            if action != "clear" and kind and kind != self.faults[name].kind:
                return (f"fault {name!r} is a {self.faults[name].kind}, not a {kind}; "
                        "choose another name")
        elif name in self.fault_kinds:
            if action != "clear" and kind and kind != self.fault_kinds[name]:
                return (f"fault {name!r} is a {self.fault_kinds[name]} in the rotor file, "
                        f"not a {kind}")
        elif action != "inject":
            return (f"no fault named {name!r} (rotor file faults: "
                    f"{', '.join(self.fault_kinds) or 'none'}; injected: "
                    f"{', '.join(sorted(self.faults)) or 'none'})")
        elif not kind:
            return f"fault {name!r} is not in the rotor file: give its kind and parameters"
        return ""

    def command_fault(self, name: str, kind: str, action: str,
                      parameters: Mapping[str, str]) -> CommandResult:
        """Inject, change or clear a fault by name: one from the rotor file, or a new one
        (``kind`` + ``parameters``). Parameter values are YAML scalars given as text;
        the fault library validates them and its message is the refusal reason."""
        reason = self.fault_command_problem(name, kind, action, parameters)
        if reason:
            return CommandResult(False, reason)
        values = {str(k): parse_value(v) for k, v in parameters.items()}
        try:
            if action == "clear":
                if name in self.faults:
                    self.faults[name].set_params(active=False)
            elif name in self.faults:
                self.faults[name].set_params(**values, **({"active": True}
                                                          if action == "inject" else {}))
            elif name in self.fault_kinds:
                over = {**values, "active": action == "inject"}
                self.faults[name] = registry.build_faults(self.model, [name], {name: over})[0]
            else:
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
        return self.step_blocks(n, 1)[0]

    def step_blocks(self, n: int, count: int = 1) -> list[ProbeBlockData | None]:
        """Advance ``count`` blocks of ``n`` samples in one stepper call (the per-call
        Python work is paid once); bitwise the same blocks as ``count`` calls of
        :meth:`step_block` (speeds, angles and times are functions of the sample index,
        the angle is accumulated step by step), so how the integrator batches its calls
        never changes the data. Commands apply between calls only.

        A solver failure inside a multi-block call rewinds to the call's start and
        steps block by block, so the blocks before the failing one are kept, the failing
        one is None and the rest start from rest, exactly as one block at a time."""
        n, count = int(n), max(int(count), 1)
        n_all = n * count
        speed0, theta0, ramp0 = self.ramp.speed, self.theta, self.ramp.state()
        saved = self.stepper.save_state() if count > 1 else None
        w = self.ramp.step_end_speeds(n_all, self.dt)
        try:
            with np.errstate(all="raise"):
                theta, probes, contact = self.stepper.advance(w, theta0, speed0)
            if not np.all(np.isfinite(probes)):
                raise FloatingPointError("non-finite probe displacement")
        except Exception as exc:  # noqa: BLE001 (any solver failure: report, reset, go on)
            if saved is not None:  # again one block at a time, from the call's start
                self.stepper.restore_state(saved)
                self.ramp.restore(ramp0)
                return [self.step_blocks(n, 1)[0] for _ in range(count)]
            t0 = self.time_s + self.dt
            self.failures += 1
            self.last_failure_time_s = float(t0)
            self.last_failure = (f"solver failure at t = {t0:.4f} s "
                                 f"({type(exc).__name__}: {exc}); state reset to rest")
            theta = theta0 + np.cumsum(0.5 * (np.concatenate(([speed0], w[:-1])) + w)) * self.dt
            self.stepper.speed, self.stepper.theta = float(w[-1]), float(theta[-1])
            self.stepper.reset()
            self._advance(n, float(theta[-1]))
            return [None]
        done = self.samples_done
        t = (done + np.arange(1, n_all + 1)) * self.dt  # samples at the step ends
        kp, kp_idx = keyphasor_marks(t, theta, theta0, self.dt)
        cuts = np.searchsorted(kp_idx, np.arange(count + 1) * n)
        blocks: list[ProbeBlockData | None] = []
        for j in range(count):
            sl = slice(j * n, (j + 1) * n)
            blocks.append(ProbeBlockData(
                sequence=self.sequence + j,
                t0_s=float(t[j * n]),
                sample_rate_hz=self.sample_rate_hz,
                probe_names=self.probe_names,
                probes=probes[:, sl],
                speed_rad_s=w[sl],
                shaft_angle_rad=theta[sl],
                keyphasor_times=kp[cuts[j]:cuts[j + 1]],
                contact=None if contact is None else contact[sl],
                target_speed_rad_s=self.ramp.target,
            ))
        self.sequence += count
        self._advance(n_all, float(theta[-1]))
        return blocks

    def checkpoint(self) -> tuple:
        """Everything stepping depends on, to go back to with :meth:`restore` (the
        integrator rewinds blocks stepped ahead but not yet published when a command
        comes in; the fault set must not change in between)."""
        return (self.stepper.save_state(), self.ramp.state(), self.theta, self.samples_done,
                self.sequence, self.failures, self.last_failure, self.last_failure_time_s)

    def restore(self, checkpoint: tuple) -> None:
        (saved, ramp, self.theta, self.samples_done, self.sequence, self.failures,
         self.last_failure, self.last_failure_time_s) = checkpoint
        self.stepper.restore_state(saved)
        self.ramp.restore(ramp)

    def _advance(self, n: int, theta_next: float) -> None:
        self.samples_done += n
        self.theta = theta_next
