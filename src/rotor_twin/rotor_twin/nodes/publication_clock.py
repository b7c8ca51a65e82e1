"""The simulated time at which a message was published, from the ``/clock`` stream (no ROS).

Every DDS sample carries its writer's source timestamp (wall clock, ns; one clock for all
processes on a machine). The ``/clock`` messages pair such a timestamp with the
simulated time the clock was set to then, so the simulated time at any publication
instant is the value of the last clock published at or before it. A recorder that dates
its messages this way writes the simulated time of *publication*, whatever its own lag
or the order in which topics reach it — what rosbag2's receive time would be on an
infinitely fast recorder.

A publication instant is *decided* once a clock published after it has arrived (clocks
come in order from one reliable, keep-all writer, so none before it is still missing);
until then the message waits (:meth:`PublicationClock.decided`). While the simulation is
held the integrator repeats its clock, which decides the messages published meanwhile.
"""

from __future__ import annotations

import bisect
from collections import deque

#: Clocks older than this (source time, behind the newest) are forgotten.
KEEP_NS = 60_000_000_000


class PublicationClock:
    """Simulated time (ns) at source (wall) timestamps (ns), from (source, sim) pairs."""

    def __init__(self, keep_ns: int = KEEP_NS) -> None:
        self._source: deque[int] = deque()
        self._sim: deque[int] = deque()
        self.keep_ns = int(keep_ns)

    def __len__(self) -> int:
        return len(self._source)

    @property
    def latest_ns(self) -> int | None:
        """The simulated time of the newest clock (None before the first)."""
        return self._sim[-1] if self._sim else None

    def add(self, source_ns: int, sim_ns: int) -> None:
        """A /clock message published at ``source_ns`` set simulated time ``sim_ns``."""
        source_ns, sim_ns = int(source_ns), int(sim_ns)
        if self._source and source_ns < self._source[-1]:
            source_ns = self._source[-1]  # (a writer's timestamps never go back)
        self._source.append(source_ns)
        self._sim.append(sim_ns)
        while len(self._source) > 1 and self._source[1] < source_ns - self.keep_ns:
            self._source.popleft()
            self._sim.popleft()

    def decided(self, source_ns: int) -> bool:
        """Whether a clock published after ``source_ns`` has arrived."""
        return bool(self._source) and self._source[-1] > int(source_ns)

    def at(self, source_ns: int) -> int | None:
        """Simulated time (ns) at the source instant ``source_ns``: the last clock
        published at or before it (before the first clock: the first one's time, the
        simulation had not started); None before any clock arrived."""
        if not self._source:
            return None
        i = bisect.bisect_right(self._source, int(source_ns)) - 1
        return self._sim[max(i, 0)]
