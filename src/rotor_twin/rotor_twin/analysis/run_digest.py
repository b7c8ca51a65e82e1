"""What a recorded twin run produced, in a form two runs can be compared by (no ROS graph).

:func:`run_digest` reads a bag of the twin (``rotor-twin launch``'s ``<run>/bag``) and
keeps what must be the same run after run when fast mode is deterministic: a hash of
every probe block (the raw CDR bytes, in sequence order), every prediction (all fields
but ``solve_time_s``, a wall-clock measurement), every fault report (kind, plane, stamp,
onset, active, confidence, evidence) and every speed command with its log time.
:func:`log_time_offsets` measures, per topic, how far the bag's log time is from the
messages' own header stamps (both simulated time in a twin bag).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rotor_twin.io.bag_reader import open_bag
from rotor_twin.records import FaultFlag

#: The twin's topics by message type (their names depend on the twin's namespace).
PROBES = "rotor_twin_msgs/msg/ProbeBlock"
PREDICTION = "rotor_twin_msgs/msg/SteadyStatePrediction"
FAULT_REPORTS = "rotor_twin_msgs/msg/FaultReport"
SPEED_COMMAND = ("rotor_twin_msgs/msg/SpeedCommand", "std_msgs/msg/Float64")


def _s(stamp: Any) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


@dataclass
class RunDigest:
    """The deterministic content of one run."""

    probe_blocks: int = 0
    probe_sha256: str = ""
    predictions: list[tuple] = field(default_factory=list)
    fault_reports: list[tuple] = field(default_factory=list)
    speed_commands: list[tuple[float, float]] = field(default_factory=list)

    def differences(self, other: RunDigest) -> list[str]:
        """What differs from ``other`` (empty: the runs are the same)."""
        out = []
        if (self.probe_blocks, self.probe_sha256) != (other.probe_blocks, other.probe_sha256):
            out.append(f"probe data: {self.probe_blocks} blocks sha256 {self.probe_sha256[:16]}"
                       f" vs {other.probe_blocks} blocks sha256 {other.probe_sha256[:16]}")
        for name in ("predictions", "fault_reports", "speed_commands"):
            a, b = getattr(self, name), getattr(other, name)
            if a != b:
                first = next((i for i, (x, y) in enumerate(zip(a, b, strict=False))
                              if x != y), min(len(a), len(b)))
                out.append(f"{name}: {len(a)} vs {len(b)}, first difference at #{first}: "
                           f"{a[first] if first < len(a) else '-'} vs "
                           f"{b[first] if first < len(b) else '-'}")
        return out


def fault_report_key(msg: Any) -> tuple:
    """A FaultReport as a comparable tuple (all its fields, the severity last; the plane
    named as the live flag names it, :meth:`rotor_twin.records.FaultFlag.from_msg`: the
    frame id is derived from it)."""
    return (round(_s(msg.header.stamp), 9), msg.kind, FaultFlag.from_msg(msg).plane,
            bool(msg.active),
            float(msg.confidence), round(_s(msg.onset), 9),
            tuple((kv.key, kv.value) for kv in msg.evidence), _severity_key(msg))


def _severity_key(msg: Any) -> tuple:
    """A FaultReport's severity as a tuple (bags before the field: empty)."""
    s = getattr(msg, "severity", None)
    if s is None:
        return ()
    return (int(s.status), str(s.fault), tuple(s.names), tuple(s.units),
            tuple(float(v) for v in s.values), tuple(float(v) for v in s.lower),
            tuple(float(v) for v in s.upper), tuple(float(v) for v in s.speeds_rad_s),
            repr(float(s.chi2_reduced)), str(s.reason))


def _stability(msg: Any) -> int:
    """SteadyStatePrediction.stability (bags before it: the bool ``stable`` as 1 / 2)."""
    return int(msg.stability) if hasattr(msg, "stability") else (1 if msg.stable else 2)


def run_digest(bag_path: str | Path) -> RunDigest:
    """The digest of a recorded twin run."""
    d = RunDigest()
    blocks: list[tuple[int, bytes]] = []
    with open_bag(bag_path) as bag:
        kinds = {t: info.type_name for t, info in bag.topics().items()}
        kinds = {t: ("speed" if k in SPEED_COMMAND else k) for t, k in kinds.items()
                 if k in (PROBES, PREDICTION, FAULT_REPORTS) or k in SPEED_COMMAND}
        for rec in bag.records(list(kinds)):
            kind = kinds[rec.topic]
            if kind == PROBES:
                blocks.append((int(bag.decode(rec).sequence), bytes(rec.data)))
                continue
            msg = bag.decode(rec)
            if kind == PREDICTION:
                d.predictions.append((
                    round(_s(msg.header.stamp), 9), tuple(msg.speeds_rad_s),
                    tuple(msg.harmonic_frequencies_rad_s), tuple(msg.harmonic_indices),
                    tuple((p.probe_name, tuple(p.real), tuple(p.imag)) for p in msg.probes),
                    tuple(msg.orbit_x), tuple(msg.orbit_y), _stability(msg),
                    bool(msg.converged), msg.message))
            elif kind == FAULT_REPORTS:
                d.fault_reports.append(fault_report_key(msg))
            else:
                target = msg.target_rad_s if hasattr(msg, "target_rad_s") else msg.data
                d.speed_commands.append((rec.log_time_ns * 1e-9, float(target)))
    h = hashlib.sha256()
    for _, data in sorted(blocks, key=lambda b: b[0]):
        h.update(data)
    d.probe_blocks, d.probe_sha256 = len(blocks), h.hexdigest()
    return d


@dataclass
class LogTimeOffset:
    """|log time - header stamp| over one topic's messages (s)."""

    topic: str
    messages: int
    max_abs_s: float
    mean_s: float  # signed mean of log - stamp


def log_time_offsets(bag_path: str | Path) -> dict[str, LogTimeOffset]:
    """Per topic with a header: how far log times are from the header stamps."""
    out: dict[str, LogTimeOffset] = {}
    with open_bag(bag_path) as bag:
        acc: dict[str, list[float]] = {}
        for rec in bag.records():
            msg = bag.decode(rec)
            header = getattr(msg, "header", None)
            if header is None:
                continue
            acc.setdefault(rec.topic, []).append(rec.log_time_ns * 1e-9 - _s(header.stamp))
    for topic, diffs in acc.items():
        out[topic] = LogTimeOffset(topic, len(diffs), max(abs(x) for x in diffs),
                                   math.fsum(diffs) / len(diffs))
    return out
