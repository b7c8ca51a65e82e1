"""What to republish from a bag, and when (no ROS here).

:class:`ReplayPlan` selects the messages of a bag (topics, a start offset and
a duration, in seconds of the bag's log time from its first message, whichever
topics are chosen) and yields each with its wall offset from the start of the
replay, scaled by a rate. A twin's recorder logs every message at the simulated time
of its publication and the twin starts at 0, so for its bags ``start``, ``duration``
and ``rate`` act on simulated time: ``start_s=9.5, duration_s=2.5`` is the simulated
interval 9.5-12 s, and ``rate=2`` plays one simulated second in half a wall second.
The ROS replay node (:mod:`rotor_twin.nodes.replay`) only sleeps and publishes.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from rotor_twin.io.bag_reader import Bag, BagError, BagRecord, open_bag


@dataclass(frozen=True)
class ReplayItem:
    wall_offset_s: float  # when to publish, from the start of this pass
    record: BagRecord


class ReplayPlan:
    """Messages of ``bag`` to replay, with original timing scaled by ``rate``."""

    def __init__(
        self,
        bag: Bag,
        *,
        topics: list[str] | None = None,
        start_s: float = 0.0,
        duration_s: float | None = None,
        rate: float = 1.0,
    ) -> None:
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate must be a positive number, got {rate}")
        if not (math.isfinite(start_s) and start_s >= 0):
            raise ValueError(f"start must be >= 0 s, got {start_s}")
        if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
            raise ValueError(f"duration must be > 0 s, got {duration_s}")
        self.bag = bag
        summary = bag.topics()
        if topics:
            missing = [t for t in topics if t not in summary]
            if missing:
                raise BagError(f"{bag.path}: no topic {', '.join(missing)} in the bag "
                               f"(topics: {', '.join(sorted(summary))})")
        self.topics = {k: v for k, v in summary.items() if not topics or k in topics}
        self.start_s, self.duration_s, self.rate = start_s, duration_s, rate
        first = None
        for rec in bag.records(list(self.topics)):
            first = rec.log_time_ns
            break
        if first is None:
            raise BagError(f"{bag.path}: the bag holds no message on the chosen topics")
        for rec in bag.records():  # the bag's start: its first message on any topic
            first = min(first, rec.log_time_ns)
            break
        self.bag_start_ns = first

    @classmethod
    def open(cls, path: str | Path, **kw) -> ReplayPlan:
        return cls(open_bag(path), **kw)

    def __iter__(self) -> Iterator[ReplayItem]:
        t0 = self.bag_start_ns + int(self.start_s * 1e9)
        t1 = None if self.duration_s is None else t0 + int(self.duration_s * 1e9)
        for rec in self.bag.records(list(self.topics)):
            if rec.log_time_ns < t0:
                continue
            if t1 is not None and rec.log_time_ns > t1:
                break
            yield ReplayItem((rec.log_time_ns - t0) * 1e-9 / self.rate, rec)
