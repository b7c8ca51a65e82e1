"""Integrator node: steps the rotor in blocks and publishes the simulated probe signals.

Names are relative to the node's namespace (the launcher's default: ``/rotor``).
Publishes ``probes`` (rotor_twin_msgs/ProbeBlock, stamped with simulated time,
with the commanded speed it runs toward), ``clock`` (simulated time, so other nodes run
with ``use_sim_time``; every 0.1 s of wall time while held), ``speed_command``
(rotor_twin_msgs/SpeedCommand, transient_local, on every change) and ``/diagnostics``
at 1 Hz ("integrator: pacing", "integrator: solver"; hardware_id: the machine).
Services ``set_speed`` (SetSpeed) and ``set_fault`` (SetFault).
With ``wait_for_start`` the integrator holds simulated time at 0 until a
``hold_until`` (rotor_twin_msgs/HoldUntil, latched) arrives, and never steps past the last
value received: a scenario runner (the launcher) releases it once every node listens and
holds it at each step's time, so steps act at exactly their simulated time.

Mode ``realtime`` keeps pace with the wall clock. Mode ``fast`` is deterministic and as
fast as its consumers allow: it steps ``blocks_per_call`` blocks per stepper call (never
past the hold; bitwise the same data as one block per call) and publishes them one by
one, each at most the second beyond the last block every consumer named in
``pace_with`` that reports on ``progress`` (the comparator, the recorder) has
taken; the clock stays at the block the slowest of them works on. So every node
publishes within one block of the simulated time of its data, whatever the CPU load
(a consumer silent for ``pace_timeout_s`` of wall time is no longer waited for until it
catches up). ``max_real_time_factor`` caps the pace. A command (service call) acts from
the first block not yet published: blocks stepped ahead are stepped again after it. All
decisions about the rotor are in :class:`rotor_twin.solvers.twin_simulation.TwinSimulation`.
"""

from __future__ import annotations

import math
import time
from collections import deque

from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from rotor_twin.io.rotor_file import load_model
from rotor_twin.io.yaml_reader import clip
from rotor_twin.nodes import common, status
from rotor_twin.solvers.twin_simulation import CommandResult, ProbeBlockData, TwinSimulation
from rotor_twin_msgs.msg import HoldUntil, ProbeBlock, Progress, SpeedCommand
from rotor_twin_msgs.srv import SetFault, SetSpeed

P = common.Param
PARAMETERS = {
    "rotor_file": P("two_span.yaml", "rotor YAML file (as given, else in config/)",
                    why="the model is assembled at start-up: restart the node"),
    "n_modes": P(20, "Craig-Bampton fixed-interface modes kept", range=(1, 10_000),
                 why="the reduced model is built at start-up: restart the node"),
    "sample_rate_hz": P(10_000.0, "probe sample rate", "Hz", (1.0, 1e7),
                        why="the time step is compiled into the stepper at start-up"),
    "block_size": P(100, "samples per probe block", range=(1, 1_000_000),
                    why="consumers window the blocks from the first one"),
    "mode": P("realtime", "realtime (paced to the wall clock) or fast (deterministic, "
              "paced by its consumers)", why="the pacing is set up at start-up"),
    "initial_speed_rad_s": P(Parameter.Type.DOUBLE, "speed at start; unset: the rotor "
                             "file's speed.default_rad_s", "rad/s", (0.0, 1e6),
                             why="only the start; command a new speed with set_speed"),
    "default_ramp_rad_s2": P(50.0, "ramp used when a SetSpeed request gives 0", "rad/s^2",
                             (1e-6, 1e9), live=True),
    "faults_active": P(Parameter.Type.STRING_ARRAY, "rotor-file faults active from the "
                       "start; unset: none", why="only the start; use the set_fault service"),
    "max_real_time_factor": P(0.0, "fast mode: cap on simulated/wall time; 0 = none", "-",
                              (0.0, 1e6), live=True),
    "blocks_per_call": P(10, "fast mode: blocks per stepper call (split when published)",
                         range=(1, 10_000), live=True),
    "wait_for_subscribers": P(0, "hold simulated time at 0 until probes has this many "
                              "subscribers", range=(0, 1000), why="a start-up gate"),
    "wait_for_start": P(False, "hold at 0 until hold_until says how far to step",
                        why="a start-up gate"),
    "pace_with": P(["comparator", "recorder"], "fast mode: consumers (node names) waited "
                   "for, if they run", live=True),
    "pace_timeout_s": P(30.0, "wall time without progress after which a paced consumer "
                        "is no longer waited for", "s", (0.0, 1e6), live=True),
}
#: SetSpeed.source is copied into the SpeedCommand (latched, recorded): at most this long
MAX_SOURCE_CHARS = 200
#: SetFault.action constants -> TwinSimulation.command_fault's action
FAULT_ACTIONS = {SetFault.Request.ACTION_INJECT: "inject", SetFault.Request.ACTION_CHANGE: "change",
                 SetFault.Request.ACTION_CLEAR: "clear"}
FAST_SLICE_S = 0.02  # fast mode: wall time spent publishing per callback, then services run
FAST_PERIOD_S = 5e-3  # fast mode timer (when paced, progress reports drive publishing)
HELD_CLOCK_PERIOD_S = 0.1  # while held: /clock repeated at this wall period
PUBLISH_WAIT_S = 5.0  # longest wait for a lagging reliable subscriber before giving up
GRAPH_PERIOD_S = 0.2  # how often the set of paced consumers is looked up in the graph
GATE_TIMEOUT_S = 5.0  # start-up: longest wait for a probe subscriber's progress publisher
#: fast mode: blocks published beyond the last one every paced consumer has taken (2: the
#: next block waits in a consumer's queue while it works, and the clock stays within a
#: block of every consumer's data; 1 would be strict lock-step)
BLOCKS_IN_FLIGHT = 2


class Integrator(Node):
    """ROS shell over :class:`TwinSimulation`."""

    def __init__(self, **kwargs) -> None:
        super().__init__("integrator", **kwargs)
        p = common.declare(self, PARAMETERS, self.apply_parameter)
        if p["mode"] not in ("realtime", "fast"):
            raise ValueError(f"parameter mode must be 'realtime' or 'fast', got {p['mode']!r}")
        if int(p["block_size"]) < 1:
            raise ValueError(f"parameter block_size must be >= 1, got {p['block_size']}")
        self.rotor_path = common.resolve_config(str(p["rotor_file"]), "two_span.yaml")
        status.report(f"loading model {self.rotor_path.name}")
        model = load_model(self.rotor_path)
        speed0 = p["initial_speed_rad_s"]
        self.sim = TwinSimulation(
            model,
            n_modes=int(p["n_modes"]),
            sample_rate_hz=float(p["sample_rate_hz"]),
            initial_speed_rad_s=None if speed0 is None else float(speed0),
            default_ramp_rad_s2=float(p["default_ramp_rad_s2"]),
            faults_active=[f for f in p["faults_active"] or [] if f],
            progress=status.report,
        )
        self.mode = str(p["mode"])
        self.block_size = int(p["block_size"])
        self.block_s = self.block_size / self.sim.sample_rate_hz
        self.max_rtf = float(p["max_real_time_factor"])
        self.blocks_per_call = int(p["blocks_per_call"])
        if self.blocks_per_call < 1:
            raise ValueError(f"parameter blocks_per_call must be >= 1, got {self.blocks_per_call}")
        self.wait_for = int(p["wait_for_subscribers"])
        self.hold_until = 0.0 if bool(p["wait_for_start"]) else math.inf
        self.held = False
        self.machine = common.machine_name(self, model.name)
        self.hardware_id = self.machine
        self.command_source = f"{self.get_fully_qualified_name()}: initial speed"

        # blocks stepped but not yet published (fast mode), and how to step them again
        self.pending: deque[tuple[ProbeBlockData | None, int]] = deque()  # (block, clock)
        self.batch_checkpoint: tuple | None = None
        self.batch_published = 0
        self.published_samples = 0  # samples published
        self.published_speed_rad_s = self.sim.speed_rad_s  # at the last sample published
        self.clock_samples = 0  # the simulated clock (samples): see update_clock
        self.last_sequence = -1  # sequence of the last block published
        # blocks published, not yet taken by the slowest paced consumer: (sequence or
        # None for a failed block, samples at its end)
        self.inflight: deque[tuple[int | None, int]] = deque()
        # pacing by consumers' progress (fast mode)
        self.pace_with = {n.strip("/") for n in p["pace_with"] if n}
        self.pace_timeout_s = float(p["pace_timeout_s"])
        self.paced: dict[str, int] = {}  # consumer -> first sequence it must have taken
        self.progress: dict[str, tuple[int, float]] = {}  # consumer -> (sequence, wall)
        self.stalled: set[str] = set()
        self.wait_since: float | None = None  # wall time the head block started waiting
        self.graph_checked = -math.inf
        self.gate_since: float | None = None

        self.probe_pub = self.create_publisher(ProbeBlock, common.PROBES_TOPIC,
                                               common.PROBES_PUB_QOS)
        self.clock_pub = self.create_publisher(Clock, common.CLOCK_TOPIC, common.CLOCK_QOS)
        self.speed_pub = self.create_publisher(SpeedCommand, common.SPEED_COMMAND_TOPIC,
                                               common.LATCHED_QOS)
        self.diag_pub = self.create_publisher(common.DiagnosticArray, common.DIAGNOSTICS_TOPIC,
                                              common.EVENTS_QOS)
        self.twin_services = [
            self.create_service(SetSpeed, common.SET_SPEED_SERVICE, self.on_set_speed,
                                qos_profile=common.SERVICES_QOS),
            self.create_service(SetFault, common.SET_FAULT_SERVICE, self.on_set_fault,
                                qos_profile=common.SERVICES_QOS),
        ]
        self.create_subscription(HoldUntil, common.HOLD_UNTIL_TOPIC, self.on_hold_until,
                                 common.LATCHED_SUB_QOS)
        self.create_subscription(Progress, common.PROGRESS_TOPIC, self.on_progress,
                                 common.PROGRESS_QOS)

        # pacing bookkeeping (wall clock)
        self.wall_start = time.monotonic()
        self.sim_start = self.sim.time_s
        self.overruns = 0
        self.window = (time.monotonic(), self.sim.time_s)
        self.rtf = 0.0
        self.step_wall_s = 0.0
        self.blocks_published = 0
        self.publish_retries = 0  # publishes that found a reliable subscriber lagging
        self.failure_reported = 0
        self.clock_wall = -math.inf  # wall time of the last /clock

        self.publish_clock()  # simulated time starts at 0, before anything else is said
        self.publish_speed_command()
        period = self.block_s if self.mode == "realtime" else FAST_PERIOD_S
        self.step_timer = self.create_timer(period, self.on_step)
        self.diag_timer = self.create_timer(1.0, self.publish_diagnostics)
        self.get_logger().info(
            f"{model.name} from {self.rotor_path}: {len(self.sim.probe_names)} probes at "
            f"{self.sim.sample_rate_hz:g} Hz, blocks of {self.block_size}, mode {self.mode}, "
            f"speed {self.sim.speed_rad_s:g} rad/s; stepper: {self.sim.stepper.note}")

    def apply_parameter(self, name: str, value) -> str:
        """Apply a live parameter change ('' = applied; else why it is refused)."""
        if not hasattr(self, "sim"):
            return ""  # start-up: declared values are read by __init__
        if name == "default_ramp_rad_s2":
            self.sim.default_ramp_rad_s2 = float(value)
        elif name == "max_real_time_factor":
            self.max_rtf = float(value)
            self.window = (time.monotonic(), self.time_s)
            self.wall_start, self.sim_start = time.monotonic(), self.time_s
        elif name == "blocks_per_call":
            self.blocks_per_call = int(value)
        elif name == "pace_with":
            self.pace_with = {n.strip("/") for n in value if n}
            self.graph_checked = -math.inf
        elif name == "pace_timeout_s":
            self.pace_timeout_s = float(value)
        self.get_logger().info(f"parameter {name} = {value!r} applied")
        return ""

    # ------------------------------------------------------------------ time
    @property
    def time_s(self) -> float:
        """The simulated clock (s): the last sample of the block the slowest paced
        consumer works on (of the last block published, when none lags)."""
        return self.clock_samples * self.sim.dt

    def publish_clock(self) -> None:
        self.publish_reliable(self.clock_pub, Clock(clock=common.stamp(self.time_s)))
        self.clock_wall = time.monotonic()

    # ------------------------------------------------------------------ stepping
    def on_hold_until(self, msg: HoldUntil) -> None:
        hold = float(msg.sim_time_s)
        last_start = (self.sim.samples_done - self.block_size) * self.sim.dt
        if self.pending and last_start >= hold - 0.5 * self.sim.dt:
            self.discard_pending()  # stepped ahead past a lowered hold
        self.hold_until = hold

    def may_step(self) -> bool:
        """Whether the next block is allowed: simulated time is below the hold."""
        return self.sim.time_s < self.hold_until - 0.5 * self.sim.dt

    def on_step(self) -> None:
        wall = time.monotonic()
        if not self.pending and not self.may_step():
            if not self.held:  # just reached the hold: report where it stands
                self.held = True
                self.publish_diagnostics()
            if wall - self.clock_wall >= HELD_CLOCK_PERIOD_S:
                self.publish_clock()  # late joiners and the recorder learn the time
            # realtime (and the fast mode's cap): the wall clock does not run ahead of a
            # held simulation
            rate = self.max_rtf if self.mode == "fast" and self.max_rtf > 0 else 1.0
            self.wall_start = wall - (self.time_s - self.sim_start) / rate
            return
        self.held = False
        if self.wait_for:  # start only when the consumers (recorder, comparator) listen
            if wall - self.wall_start < 0.05:
                return
            self.wall_start = wall
            if not self.consumers_listening():
                return
            self.get_logger().info(f"{self.wait_for} subscriber(s) on probes: starting")
            self.wait_for = 0
            self.window = (wall, self.time_s)
        if self.mode == "realtime":
            due = (wall - self.wall_start) - (self.time_s - self.sim_start)
            n_due = int(due / self.block_s) + 1 if due >= 0 else 0
            if n_due > 5:  # too far behind: count it and re-anchor instead of bursting
                self.overruns += 1
                self.wall_start = wall - (self.time_s - self.sim_start)
                n_due = 1
            elif n_due > 1:
                self.overruns += 1
            for _ in range(n_due):
                if not self.may_step():
                    break
                self.step_ahead(1)
                self.publish_next()
            return
        self.advance_fast()

    def consumers_listening(self) -> bool:
        """``wait_for_subscribers`` readers matched on probes, and every consumer
        to pace with among the graph's probe subscribers also seen reporting progress
        (so pacing holds from the first block)."""
        if self.probe_pub.get_subscription_count() < self.wait_for:
            self.gate_since = None
            return False
        if self.mode != "fast":
            return True
        wall = time.monotonic()
        self.gate_since = self.gate_since or wall
        infos = self.get_subscriptions_info_by_topic(common.PROBES_TOPIC)
        # a reader is matched (DDS discovery) before the graph knows its node's name (it
        # comes on ros_discovery_info): until then it may be a consumer to pace with
        unnamed = len(infos) < self.probe_pub.get_subscription_count() or any(
            i.node_name.startswith("_NODE_NAME_UNKNOWN") for i in infos)
        subscribers = {self.full_name(i) for i in infos}
        self.update_paced(force=True)
        missing = [n for n in subscribers if self.wants_pacing(n) and n not in self.paced]
        if unnamed:
            missing.append("an unnamed probe subscriber")
        if missing and wall - self.gate_since > GATE_TIMEOUT_S:
            self.get_logger().warning(f"{', '.join(missing)} subscribed to the probes but "
                                      f"report no progress: starting without pacing by them")
            return True
        return not missing

    def advance_fast(self) -> None:
        """Publish stepped blocks while the consumers and the real-time cap allow; step
        the next call's blocks when none are left (never past the hold)."""
        deadline = time.monotonic() + FAST_SLICE_S
        while time.monotonic() < deadline:
            if not self.pending:
                if not self.may_step():
                    return
                self.step_ahead(self.blocks_allowed(self.blocks_per_call))
            if not self.may_publish():
                return
            self.publish_next()

    def blocks_allowed(self, limit: int) -> int:
        """How many blocks (at most ``limit``) the next stepper call may take: each block
        must start below the hold, exactly as if :meth:`may_step` were asked before it."""
        n, start = self.block_size, self.sim.samples_done
        count = 1
        while count < limit and \
                (start + count * n) * self.sim.dt < self.hold_until - 0.5 * self.sim.dt:
            count += 1
        return count

    def step_ahead(self, count: int) -> None:
        """Step ``count`` blocks in one stepper call; queue them for publishing."""
        t = time.perf_counter()
        self.batch_checkpoint = self.sim.checkpoint() if self.mode == "fast" else None
        self.batch_published = 0
        start = self.sim.samples_done
        blocks = self.sim.step_blocks(self.block_size, count)
        per_block = (time.perf_counter() - t) / len(blocks)
        self.step_wall_s = 0.9 * self.step_wall_s + 0.1 * per_block
        for i, block in enumerate(blocks):
            self.pending.append((block, start + (i + 1) * self.block_size))

    def publish_next(self) -> None:
        """Publish the next stepped block: first the clock (at the block's last sample
        when no consumer lags: a block is out once its last sample is taken, as from a
        real acquisition), then the block."""
        block, samples = self.pending.popleft()
        self.batch_published += 1
        self.published_samples = samples
        self.inflight.append((None if block is None else block.sequence, samples))
        self.update_clock()
        if block is not None:
            self.published_speed_rad_s = float(block.speed_rad_s[-1])
            self.publish_block(self.to_msg(block))
            self.blocks_published += 1
            self.last_sequence = block.sequence
        self.wait_since = None
        if block is None and self.sim.failures != self.failure_reported:
            self.failure_reported = self.sim.failures
            self.get_logger().error(self.sim.last_failure)
            self.publish_diagnostics()

    def discard_pending(self) -> None:
        """Forget blocks stepped ahead of the clock (a command acts from the first block
        not yet published): back to the call's start, step the published ones again
        (bitwise the same blocks) and drop the rest."""
        if not self.pending:
            return
        self.sim.restore(self.batch_checkpoint)
        if self.batch_published:
            self.sim.step_blocks(self.block_size, self.batch_published)
        self.pending.clear()

    # ------------------------------------------------------------------ pacing
    @staticmethod
    def full_name(info) -> str:
        ns = info.node_namespace.rstrip("/")
        return f"{ns}/{info.node_name}"

    def wants_pacing(self, full_name: str) -> bool:
        return full_name.strip("/") in self.pace_with or \
            full_name.rsplit("/", 1)[-1] in self.pace_with

    def update_paced(self, force: bool = False) -> None:
        """The consumers to wait for: those named in ``pace_with`` that publish progress
        now (a consumer that appears must take the blocks from the next one on; one that
        leaves the graph is no longer waited for)."""
        wall = time.monotonic()
        if not force and wall - self.graph_checked < GRAPH_PERIOD_S:
            return
        self.graph_checked = wall
        live = {self.full_name(i) for i in
                self.get_publishers_info_by_topic(common.PROGRESS_TOPIC)}
        live = {n for n in live if self.wants_pacing(n)}
        for n in live - set(self.paced):
            self.paced[n] = self.last_sequence + 1
            self.get_logger().info(f"pacing with {n} from block {self.paced[n]}")
        for n in set(self.paced) - live:
            del self.paced[n]
            self.stalled.discard(n)
            self.get_logger().info(f"{n} left: no longer paced with")
            self.update_clock()

    def on_progress(self, msg: Progress) -> None:
        self.progress[msg.node] = (int(msg.sequence), time.monotonic())
        if msg.node in self.stalled and msg.sequence >= self.last_sequence - 1:
            self.stalled.discard(msg.node)
            self.get_logger().info(f"{msg.node} caught up: paced with again")
        self.update_clock()
        if self.mode == "fast" and self.pending and not self.wait_for:
            self.advance_fast()  # progress drives publishing; the timer is the fallback

    def taken(self, name: str) -> int:
        """The last block a paced consumer has taken (or need not take: it came later)."""
        return max(self.progress.get(name, (-1, 0.0))[0], self.paced[name] - 1)

    def slowest_taken(self) -> int | None:
        """The last block every paced consumer has taken; None: no consumer is paced."""
        due = [self.taken(n) for n in self.paced if n not in self.stalled]
        return min(due) if due else None

    def update_clock(self) -> None:
        """Set the simulated clock to the last sample of the block the slowest paced
        consumer works on, or of the last block published when none lags. With at most
        two blocks in flight (:meth:`may_publish`), a consumer works on block j while
        the clock is at the end of block j-1 or j: whatever it publishes about block j
        goes out within one block of the data's time."""
        s = self.slowest_taken()
        while self.inflight and (s is None or self.inflight[0][0] is None
                                 or self.inflight[0][0] <= s):
            self.inflight.popleft()
        clock = self.inflight[0][1] if self.inflight else self.published_samples
        if clock != self.clock_samples:
            self.clock_samples = clock
            self.publish_clock()

    def may_publish(self) -> bool:
        """The next block may go out: it is at most the second ahead of the slowest
        paced consumer (``BLOCKS_IN_FLIGHT``); and the real-time cap, if any, allows it."""
        if self.max_rtf > 0:
            ahead = self.max_rtf * (time.monotonic() - self.wall_start) - \
                (self.time_s - self.sim_start)
            if ahead < 0:
                return False
        head = self.pending[0][0]
        if head is None:
            return True
        self.update_paced()
        wall = time.monotonic()
        needed = head.sequence - BLOCKS_IN_FLIGHT  # what every consumer must have taken
        waiting = False
        for n in list(self.paced):
            if n in self.stalled or self.taken(n) >= needed:
                continue
            seq, seen = self.progress.get(n, (-1, -math.inf))
            self.wait_since = self.wait_since or wall
            if wall - max(seen, self.wait_since) > self.pace_timeout_s:
                self.stalled.add(n)
                self.get_logger().warning(
                    f"{n} took no block for {self.pace_timeout_s:g} s (at block {seq}, "
                    f"published {self.last_sequence}): not waited for until it catches up")
                self.update_clock()
                continue
            waiting = True
        return not waiting

    def publish_block(self, msg: ProbeBlock) -> None:
        self.publish_reliable(self.probe_pub, msg)

    def publish_reliable(self, pub, msg) -> None:
        """Publish on a keep-all writer (probes, clock); when a reliable subscriber (the
        recorder) lags so far that the writer's history is full, each try blocks until
        room is made or DDS gives up (0.1 s): try again, so the twin runs at the
        subscriber's pace instead of dropping messages or stopping; give up after
        ``PUBLISH_WAIT_S``."""
        give_up = time.monotonic() + PUBLISH_WAIT_S
        while True:
            try:
                pub.publish(msg)
                return
            except RuntimeError:  # rclpy's RCLError: the writer's history is full
                if common.stopping():  # a stop was asked for: do not hold it up
                    return
                if time.monotonic() > give_up:
                    raise
                self.publish_retries += 1

    def to_msg(self, b: ProbeBlockData) -> ProbeBlock:
        msg = ProbeBlock()
        msg.header.stamp = common.stamp(b.t0_s)
        msg.machine = self.machine
        msg.sample_rate_hz = b.sample_rate_hz
        msg.probe_names = list(b.probe_names)
        msg.samples_per_probe = b.probes.shape[1]
        msg.data = common.doubles(b.probes.ravel())
        msg.speed_rad_s = common.doubles(b.speed_rad_s)
        msg.shaft_angle_rad = common.doubles(b.shaft_angle_rad)
        msg.keyphasor_times = common.doubles(b.keyphasor_times)
        msg.sequence = b.sequence
        msg.target_speed_rad_s = float(b.target_speed_rad_s)
        return msg

    # ------------------------------------------------------------------ services
    def on_set_speed(self, request: SetSpeed.Request, response: SetSpeed.Response):
        reason = self.sim.speed_command_problem(request.target_rad_s, request.ramp_rad_s2)
        if reason:  # refused as it stands: blocks stepped ahead stay valid (a flood of
            # bad calls does not make the twin step the same blocks again and again)
            response.accepted, response.reason = False, CommandResult(False, reason).reason
            response.current_rad_s = (self.published_speed_rad_s if self.pending
                                      else self.sim.speed_rad_s)
            self.get_logger().warning(f"speed command refused: {response.reason}")
            return response
        self.discard_pending()  # the command acts from the first block not yet published
        response.current_rad_s = self.sim.speed_rad_s
        old_target = self.sim.target_rad_s
        result = self.sim.command_speed(request.target_rad_s, request.ramp_rad_s2)
        response.accepted, response.reason = result.accepted, result.reason
        if result.accepted:
            self.get_logger().info(f"speed command {request.target_rad_s:g} rad/s "
                                   f"(ramp {request.ramp_rad_s2 or self.sim.default_ramp_rad_s2:g}"
                                   " rad/s^2)")
            if self.sim.target_rad_s != old_target:
                self.command_source = clip(request.source, MAX_SOURCE_CHARS)
                self.publish_clock()  # the time it acts at, fresh for the steady-state node
                self.publish_speed_command()
        else:
            self.get_logger().warning(f"speed command refused: {result.reason}")
        return response

    def on_set_fault(self, request: SetFault.Request, response: SetFault.Response):
        params = {kv.key: kv.value for kv in request.parameters}
        action = FAULT_ACTIONS.get(int(request.action))
        if action is None:
            response.accepted = False
            response.reason = (f"action must be one of SetFault.ACTION_INJECT (1), "
                               f"ACTION_CHANGE (2), ACTION_CLEAR (3); got {request.action}")
            self.get_logger().warning(f"fault command refused: {response.reason}")
            return response
        reason = self.sim.fault_command_problem(request.name, request.kind, action, params)
        if reason:  # refused as it stands: blocks stepped ahead stay valid
            response.accepted, response.reason = False, CommandResult(False, reason).reason
            self.get_logger().warning(f"fault command refused: {response.reason}")
            return response
        self.discard_pending()  # the command acts from the first block not yet published
        result = self.sim.command_fault(request.name, request.kind, action, params)
        response.accepted, response.reason = result.accepted, result.reason
        if result.accepted:
            self.get_logger().info(f"fault {action} {request.name!r} at "
                                   f"t = {self.time_s:.3f} s")
        else:
            self.get_logger().warning(f"fault command refused: {result.reason}")
        return response

    def publish_speed_command(self) -> None:
        """The command acting from now (simulated time), with its ramp and its source."""
        msg = SpeedCommand(machine=self.machine, target_rad_s=float(self.sim.target_rad_s),
                           ramp_rad_s2=float(self.sim.ramp.ramp), source=self.command_source)
        msg.header.stamp = common.stamp(self.time_s)
        self.speed_pub.publish(msg)

    # ------------------------------------------------------------------ diagnostics
    def publish_diagnostics(self) -> None:
        wall, sim_t = time.monotonic(), self.time_s
        w0, s0 = self.window
        if wall - w0 > 0.5:
            self.rtf = (sim_t - s0) / (wall - w0)
            self.window = (wall, sim_t)
        pacing_level = "OK"
        if self.mode == "realtime" and self.rtf < 0.9 and sim_t > 2.0:
            pacing_level = "WARN"
        pacing = common.diagnostic_status(
            "integrator: pacing", pacing_level,
            f"{self.mode}, real-time factor {self.rtf:.2f}",
            {"mode": self.mode, "real_time_factor": self.rtf, "overruns": self.overruns,
             "sim_time_s": repr(float(sim_t)), "blocks_published": self.blocks_published,
             "publish_retries": self.publish_retries,
             "held": self.held, "hold_until_s": repr(float(self.hold_until)),
             "block_step_ms": 1e3 * self.step_wall_s, "speed_rad_s": self.sim.speed_rad_s,
             "target_rad_s": self.sim.target_rad_s,
             "paced_with": ",".join(sorted(self.paced)),
             "pacing_stalled": ",".join(sorted(self.stalled))},
            self.hardware_id)
        failed = self.sim.failures > 0 and \
            sim_t - getattr(self.sim, "last_failure_time_s", -math.inf) < 5.0
        solver = common.diagnostic_status(
            "integrator: solver", "ERROR" if failed else "OK",
            self.sim.last_failure if failed else "stepping",
            {"stepper": self.sim.stepper.note, "failures": self.sim.failures,
             "last_failure": self.sim.last_failure,
             "active_faults": ",".join(sorted(self.sim.active_faults))},
            self.hardware_id)
        self.diag_pub.publish(common.diagnostic_array(self, [pacing, solver], stamp_s=sim_t))


def main(args: list[str] | None = None) -> int:
    return common.run_node(Integrator, args, name="integrator")


if __name__ == "__main__":
    raise SystemExit(main())
