"""Synthetic twin recordings for replay/analysis tests: known orders, known speeds."""

from __future__ import annotations

from array import array
from pathlib import Path

import numpy as np

FS = 2000.0
BLOCK = 100


def signal(t: np.ndarray, speed: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """x/y probe pair at one node: 1x forward circle 50 um, 2x 10 um (x only)."""
    x = 50e-6 * np.cos(angle) + 10e-6 * np.cos(2 * angle + 0.3)
    y = 50e-6 * np.sin(angle)
    return np.vstack([x, y])


def run(duration_s: float, speed0: float, speed1: float):
    """Samples of a linear speed ramp (rad/s) over ``duration_s``."""
    n = int(duration_s * FS) // BLOCK * BLOCK
    t = np.arange(n) / FS
    speed = speed0 + (speed1 - speed0) * t / duration_s
    angle = speed0 * t + 0.5 * (speed1 - speed0) / duration_s * t**2
    return t, speed, angle, signal(t, speed, angle)


def probe_blocks(duration_s: float = 2.0, speed0: float = 100.0, speed1: float = 100.0):
    """ProbeBlock messages (rclpy objects) and the arrays they hold."""
    from rotor_twin_msgs.msg import ProbeBlock

    t, speed, angle, data = run(duration_s, speed0, speed1)
    msgs = []
    rev = np.floor(angle / (2 * np.pi))
    marks = np.nonzero(np.diff(rev) > 0)[0] + 1
    for b, k0 in enumerate(range(0, len(t), BLOCK)):
        sl = slice(k0, k0 + BLOCK)
        m = ProbeBlock()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(round(t[k0] * 1e9)), 10**9)
        m.machine = "rotor"
        m.sample_rate_hz = FS
        m.probe_names = ["n1_x", "n1_y"]
        m.samples_per_probe = BLOCK
        m.data = array("d", data[:, sl].ravel())
        m.speed_rad_s = array("d", speed[sl])
        m.shaft_angle_rad = array("d", angle[sl])
        m.keyphasor_times = array("d", t[[i for i in marks if k0 <= i < k0 + BLOCK]])
        m.sequence = b
        msgs.append(m)
    return msgs, (t, speed, angle, data)


def write_bag(path: Path, msgs, topic: str = "/rotor/probes") -> None:
    """Write with this project's BagWriter, log time = stamp."""
    from rclpy.serialization import serialize_message
    from rotor_twin.io.bag_writer import BagWriter

    with BagWriter(path) as w:
        w.add_topic(topic, "rotor_twin_msgs/msg/ProbeBlock",
                    [{"reliability": "reliable", "durability": "volatile"}])
        for m in msgs:
            ns = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            w.write(topic, serialize_message(m), ns + 10**9)
