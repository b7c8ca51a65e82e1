"""Test helper: a stand-in for the integrator that needs no compiled kernels.

Usage: python block_source.py TOPIC BLOCKS_PER_S

Waits until something subscribes to TOPIC, then publishes rotor_twin_msgs/ProbeBlock
messages (sequence 0, 1, 2, ...; 4 probes x 500 samples of seeded noise, which zstd cannot
shrink, so a disk fills at a known pace) with the integrator's QoS (reliable, keep all) at
BLOCKS_PER_S, until its stdin is closed (or after 10 minutes as a safety net). Prints
"publishing" when the first block goes out.
"""

from __future__ import annotations

import sys
import threading
import time

PROBES = ["n1_x", "n1_y", "n2_x", "n2_y"]
SAMPLES = 500
RATE_HZ = 10_000.0


def make_block(seq: int):
    import numpy as np
    from rotor_twin.nodes import common

    from rotor_twin_msgs.msg import ProbeBlock

    rng = np.random.default_rng(seq)
    msg = ProbeBlock()
    msg.header.stamp = common.stamp(seq * SAMPLES / RATE_HZ)
    msg.machine = "rotor"
    msg.sample_rate_hz = RATE_HZ
    msg.probe_names = list(PROBES)
    msg.samples_per_probe = SAMPLES
    msg.data = common.doubles(rng.normal(0.0, 1e-5, len(PROBES) * SAMPLES))
    msg.speed_rad_s = common.doubles(np.full(SAMPLES, 300.0))
    msg.shaft_angle_rad = common.doubles(300.0 * (seq * SAMPLES + np.arange(SAMPLES)) / RATE_HZ)
    msg.sequence = seq
    return msg


def main(argv: list[str]) -> int:
    import rclpy
    from rotor_twin.nodes import common
    from rotor_twin.nodes.loopback import apply_loopback_profile

    from rotor_twin_msgs.msg import ProbeBlock

    topic, rate = argv[1], float(argv[2])
    apply_loopback_profile()
    rclpy.init()  # domain from ROS_DOMAIN_ID, set by the test
    node = rclpy.create_node("block_source")
    pub = node.create_publisher(ProbeBlock, topic, common.PROBES_PUB_QOS)
    stop = threading.Event()

    def wait_stdin() -> None:
        sys.stdin.read()
        stop.set()

    threading.Thread(target=wait_stdin, daemon=True).start()
    deadline = time.monotonic() + 600.0
    try:
        while pub.get_subscription_count() == 0 and not stop.is_set():
            rclpy.spin_once(node, timeout_sec=0.05)
        print("publishing", flush=True)
        seq, t0 = 0, time.monotonic()
        while not stop.is_set() and rclpy.ok() and time.monotonic() < deadline:
            pub.publish(make_block(seq))
            seq += 1
            delay = t0 + seq / rate - time.monotonic()
            if delay > 0:
                stop.wait(delay)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
