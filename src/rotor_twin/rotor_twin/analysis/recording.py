"""Load a recorded twin run (an MCAP bag) into arrays for analysis.

Probe blocks (``rotor_twin_msgs/msg/ProbeBlock``) are concatenated into one
time series per probe; predictions, fault reports and ``/diagnostics`` become
event lists. Works on bags this project writes and on bags of the same types
written by other tools (types decode from the embedded schema), and reads a
cut-off bag up to its last readable chunk.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rotor_twin.io.bag_reader import Bag, BagError, open_bag
from rotor_twin.records import FaultFlag, Prediction, time_s

PROBE_TYPE = "rotor_twin_msgs/msg/ProbeBlock"
PREDICTION_TYPE = "rotor_twin_msgs/msg/SteadyStatePrediction"
FAULT_TYPE = "rotor_twin_msgs/msg/FaultReport"
DIAGNOSTICS_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
SPEED_COMMAND_TYPE = "rotor_twin_msgs/msg/SpeedCommand"

_LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}

#: What each topic of the twin carries (topic -> (type, role)): the report names every one.
TWIN_TOPICS: dict[str, tuple[str, str]] = {
    "/rotor/probes": (PROBE_TYPE, "probe blocks: displacements, speed, shaft angle, "
                      "keyphasor (integrator)"),
    "/rotor/prediction": (PREDICTION_TYPE, "steady-state predictions per speed "
                          "(steady_state node, harmonic balance)"),
    "/rotor/speed_command": (SPEED_COMMAND_TYPE, "speed set points, rad/s (integrator)"),
    "/rotor/fault_reports": (FAULT_TYPE, "faults raised and cleared (comparator)"),
    "/diagnostics": (DIAGNOSTICS_TYPE, "node health and detector states (all nodes)"),
    "/clock": ("rosgraph_msgs/msg/Clock", "simulated time (integrator)"),
    "/rotor/clock": ("rosgraph_msgs/msg/Clock", "simulated time (integrator)"),
    "/rotor/progress": ("rotor_twin_msgs/msg/Progress", "how far each consumer has got "
                        "(pacing in fast mode)"),
    "/rotor/hold_until": ("rotor_twin_msgs/msg/HoldUntil", "simulated time the launcher lets the "
                          "integrator run to, s"),
    "/rosout": ("rcl_interfaces/msg/Log", "node log messages"),
    "/parameter_events": ("rcl_interfaces/msg/ParameterEvent", "parameter changes"),
}


def topic_role(topic: str, type_name: str) -> str | None:
    """What a recorded topic is, when it is one of the twin's (by name and type)."""
    known = TWIN_TOPICS.get(topic)
    if known and known[0] == type_name:
        return known[1]
    # a twin in another namespace (launch --namespace NAME): /NAME/probes, ...
    ns_known = TWIN_TOPICS.get("/rotor/" + topic.rsplit("/", 1)[-1])
    if ns_known and ns_known[0] == type_name:
        return ns_known[1]
    if type_name in (PROBE_TYPE, PREDICTION_TYPE, FAULT_TYPE, DIAGNOSTICS_TYPE):
        return next(r for t, r in TWIN_TOPICS.values() if t == type_name)
    return None


@dataclass
class ProbeSeries:
    """All probe samples of a run, concatenated in time order (SI units)."""

    topic: str
    names: list[str]
    sample_rate_hz: float
    t: np.ndarray  # (N,) simulated time of each sample, s
    data: np.ndarray  # (n_probes, N) displacement, m
    speed_rad_s: np.ndarray  # (N,)
    shaft_angle_rad: np.ndarray  # (N,)
    keyphasor_times: np.ndarray  # (K,) s
    blocks: int
    missing_blocks: list[tuple[int, int]] = field(default_factory=list)  # (after seq, next seq)

    def probe(self, name: str) -> np.ndarray:
        try:
            return self.data[self.names.index(name)]
        except ValueError:
            raise KeyError(f"no probe {name!r} (probes: {', '.join(self.names)})") from None

    def pairs(self) -> list[tuple[str, str, str]]:
        """(label, x-probe, y-probe) for probes named ``<label>_x``/``<label>_y``."""
        out = []
        for n in self.names:
            if n.endswith("_x") and f"{n[:-2]}_y" in self.names:
                out.append((n[:-2], n, f"{n[:-2]}_y"))
        return out


@dataclass
class DiagnosticEvent:
    time_s: float
    name: str
    level: int
    message: str
    values: dict[str, str]

    @property
    def level_name(self) -> str:
        return _LEVELS.get(self.level, str(self.level))


@dataclass
class Recording:
    path: Path
    topics: dict[str, tuple[str, int]]  # topic -> (type, count)
    probes: ProbeSeries | None
    predictions: list[Prediction]
    faults: list[FaultFlag]
    diagnostics: list[DiagnosticEvent]
    truncated: bool
    truncation_message: str | None
    unknown_topics: list[str]
    speed_commands: list[tuple[float, float]] = field(default_factory=list)  # (t s, rad/s)


def _level(value) -> int:
    if isinstance(value, (bytes, bytearray)):
        return int(value[0]) if value else 0
    return int(value)


def load_recording(
    path: str | Path,
    *,
    probe_topic: str | None = None,
    progress: bool = False,
) -> Recording:
    """Read a bag (directory or .mcap) into a :class:`Recording`.

    Raises :class:`BagError` for a path that is not a bag; a cut-off bag loads
    up to its last readable chunk with ``truncated`` set.
    """
    with open_bag(path) as bag:
        return _load(bag, probe_topic, progress)


def _load(bag: Bag, probe_topic: str | None, progress: bool) -> Recording:
    summary = bag.topics()
    topics = {k: (v.type_name, v.message_count) for k, v in summary.items()}
    known = {PROBE_TYPE, PREDICTION_TYPE, FAULT_TYPE, DIAGNOSTICS_TYPE}
    unknown = sorted(k for k, (t, _) in topics.items() if topic_role(k, t) is None)
    probe_topics = [k for k, (t, _) in topics.items() if t == PROBE_TYPE]
    if probe_topic is not None and probe_topic not in probe_topics:
        raise BagError(f"{bag.path}: no ProbeBlock topic {probe_topic!r} "
                       f"(ProbeBlock topics: {', '.join(probe_topics) or 'none'})")
    ptopic = probe_topic or (probe_topics[0] if probe_topics else None)
    wanted = [k for k, (t, _) in topics.items() if t in known and
              (t != PROBE_TYPE or k == ptopic)]
    speed_topics = [k for k, (t, _) in topics.items() if t == SPEED_COMMAND_TYPE]
    if ptopic and ptopic.rsplit("/", 1)[0] + "/speed_command" in speed_topics:
        speed_topics = [ptopic.rsplit("/", 1)[0] + "/speed_command"]  # the probes' twin
    wanted += speed_topics[:1]
    commands: list[tuple[float, float]] = []

    blocks: list = []
    predictions: list[Prediction] = []
    faults: list[FaultFlag] = []
    diags: list[DiagnosticEvent] = []
    total = sum(topics[k][1] for k in wanted)
    it: Iterable = bag.records(wanted)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, total=total, desc="reading bag", unit="msg", leave=False)
    for rec in it:
        msg = bag.decode(rec)
        tlog = rec.log_time_ns * 1e-9
        if rec.type_name == SPEED_COMMAND_TYPE:
            commands.append((tlog, float(msg.target_rad_s)))
        elif rec.type_name == PROBE_TYPE:
            blocks.append(msg)
        elif rec.type_name == PREDICTION_TYPE:
            predictions.append(Prediction.from_msg(msg))
        elif rec.type_name == FAULT_TYPE:
            faults.append(FaultFlag.from_msg(msg))
        elif rec.type_name == DIAGNOSTICS_TYPE:
            # The twin's nodes stamp /diagnostics with the simulated time of the data
            # they describe (as the fault reports); other publishers: the log time.
            t = time_s(msg.header.stamp) or tlog
            for st in msg.status:
                diags.append(DiagnosticEvent(t, str(st.name), _level(st.level), str(st.message),
                                             {kv.key: kv.value for kv in st.values}))
    return Recording(
        path=bag.path,
        topics=topics,
        probes=_concat_blocks(ptopic, blocks) if blocks else None,
        predictions=predictions,
        faults=faults,
        diagnostics=diags,
        truncated=bag.truncated,
        truncation_message=bag.truncation_message,
        unknown_topics=unknown,
        speed_commands=commands,
    )


def _concat_blocks(topic: str, blocks: list) -> ProbeSeries:
    blocks = sorted(blocks, key=lambda b: int(b.sequence))
    names = list(blocks[0].probe_names)
    fs = float(blocks[0].sample_rate_hz)
    ts, ds, sp, an, kp = [], [], [], [], []
    missing = []
    prev = None
    for b in blocks:
        seq = int(b.sequence)
        if prev is not None and seq != prev + 1:
            missing.append((prev, seq))
        prev = seq
        n = int(b.samples_per_probe)
        if list(b.probe_names) != names or n == 0:
            continue
        t0 = time_s(b.header.stamp)
        ts.append(t0 + np.arange(n) / fs)
        ds.append(np.asarray(b.data, float).reshape(len(names), n))
        sp.append(np.asarray(b.speed_rad_s, float))
        an.append(np.asarray(b.shaft_angle_rad, float))
        kp.append(np.asarray(b.keyphasor_times, float))
    return ProbeSeries(
        topic=topic,
        names=names,
        sample_rate_hz=fs,
        t=np.concatenate(ts),
        data=np.concatenate(ds, axis=1),
        speed_rad_s=np.concatenate(sp),
        shaft_angle_rad=np.concatenate(an),
        keyphasor_times=np.concatenate(kp) if kp else np.zeros(0),
        blocks=len(blocks),
        missing_blocks=missing,
    )
