"""Test helper: publish rotor_twin_msgs/ProbeBlock messages from a separate process.

Usage: python probe_block_publisher.py TOPIC

Publishes one block every 50 ms (sequence 0, 1, 2, ...) on the domain given by ROS_DOMAIN_ID
until its stdin is closed (or after MAX_LIFETIME_S as a safety net). The block contents are a
deterministic function of the sequence number, see ``block_values``, so the receiving test can
check every value.
"""

from __future__ import annotations

import math
import sys
import threading
import time

PROBES = ["brg1:x", "brg1:y", "disc:x"]
SAMPLES = 1000
RATE_HZ = 5000.0
SPEED_RAD_S = 100.0
MAX_LIFETIME_S = 120.0


def block_values(seq: int):
    """(t0_s, data, speed_rad_s, shaft_angle_rad, keyphasor_times) of block ``seq``."""
    t0 = seq * SAMPLES / RATE_HZ
    n = len(PROBES) * SAMPLES
    data = [1e-5 * math.sin(0.013 * i + seq) + 1e-9 * i for i in range(n)]
    speed = [SPEED_RAD_S + 1e-3 * k for k in range(SAMPLES)]
    angle = [(SPEED_RAD_S * (t0 + k / RATE_HZ)) % (2 * math.pi) for k in range(SAMPLES)]
    period = 2 * math.pi / SPEED_RAD_S
    first = math.ceil(t0 / period)
    last = math.floor((t0 + (SAMPLES - 1) / RATE_HZ) / period)
    keyphasor = [j * period for j in range(first, last + 1)]
    return t0, data, speed, angle, keyphasor


def make_block(seq: int):
    from rotor_twin_msgs.msg import ProbeBlock

    t0, data, speed, angle, keyphasor = block_values(seq)
    msg = ProbeBlock()
    msg.header.stamp.sec = int(t0)
    msg.header.stamp.nanosec = int(round((t0 - int(t0)) * 1e9))
    msg.machine = "rotor"
    msg.sample_rate_hz = RATE_HZ
    msg.probe_names = list(PROBES)
    msg.samples_per_probe = SAMPLES
    msg.data = data
    msg.speed_rad_s = speed
    msg.shaft_angle_rad = angle
    msg.keyphasor_times = keyphasor
    msg.sequence = seq
    return msg


def main(argv: list[str]) -> int:
    import rclpy

    from rotor_twin_msgs.msg import ProbeBlock

    topic = argv[1]
    rclpy.init()  # domain from ROS_DOMAIN_ID, set by the test
    node = rclpy.create_node("probe_block_publisher")
    pub = node.create_publisher(ProbeBlock, topic, 10)
    stop = threading.Event()

    def wait_stdin():
        sys.stdin.read()
        stop.set()

    threading.Thread(target=wait_stdin, daemon=True).start()
    seq = 0

    def publish():
        nonlocal seq
        pub.publish(make_block(seq))
        seq += 1

    node.create_timer(0.05, publish)
    deadline = time.monotonic() + MAX_LIFETIME_S
    try:
        while not stop.is_set() and rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
