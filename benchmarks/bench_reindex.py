"""Cost of repairing a bag cut off by SIGKILL, next to reading and copying the same file.

A BagWriter in a child process writes twin-sized ProbeBlocks (4 probes x 500 samples of
noise, ~16 kB; the twin writes 100 blocks per simulated second) until it is SIGKILLed after
N blocks. Then, in one run on the same file: the project's reader scanning it (what every
open of a cut-off bag costs), a plain copy of the file (the floor for a repair that writes a
new file), ``reindex`` (copy + atomic replace) and ``reindex --in-place`` on a second
killed bag. Prints figures only.

    .venv/bin/python benchmarks/bench_reindex.py [N_BLOCKS]
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from rotor_twin.io.bag_reader import open_bag
from rotor_twin.io.reindex import reindex_bag

WRITER = textwrap.dedent(
    """
    import sys
    import numpy as np
    from rclpy.serialization import serialize_message
    from rotor_twin.io.bag_writer import BagWriter
    from rotor_twin.nodes import common
    from rotor_twin_msgs.msg import ProbeBlock

    w = BagWriter(sys.argv[1])
    w.add_topic("/rotor/probes", "rotor_twin_msgs/msg/ProbeBlock")
    rng = np.random.default_rng(0)
    for seq in range(10**9):
        m = ProbeBlock(sample_rate_hz=10000.0, probe_names=["a_x", "a_y", "b_x", "b_y"],
                       samples_per_probe=500, sequence=seq)
        m.header.stamp = common.stamp(seq * 0.05)
        m.data = common.doubles(rng.normal(0.0, 1e-5, 2000))
        m.speed_rad_s = common.doubles(np.full(500, 300.0))
        w.write("/rotor/probes", serialize_message(m), 10**9 + seq * 50_000_000)
        if seq + 1 == int(sys.argv[2]):
            print("ready", flush=True)
    """
)


def killed_bag(where: Path, n: int) -> Path:
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(where), str(n)],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline() == "ready\n"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    return where


def timed(f):
    t = time.perf_counter()
    out = f()
    return time.perf_counter() - t, out


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 4000
    with tempfile.TemporaryDirectory() as tmp:
        a = killed_bag(Path(tmp) / "a", n)
        b = killed_bag(Path(tmp) / "b", n)
        mcap = a / "a_0.mcap"
        size_mb = mcap.stat().st_size / 1e6

        def read() -> int:
            with open_bag(a) as bag:
                return sum(1 for _ in bag.messages())

        t_read, n_read = timed(read)
        t_copy, _ = timed(lambda: shutil.copyfile(mcap, Path(tmp) / "copy.mcap"))
        t_re, report = timed(lambda: reindex_bag(a))
        t_inp, report_b = timed(lambda: reindex_bag(b, in_place=True))
        print(f"bag cut off by SIGKILL after {n} blocks: {size_mb:.1f} MB, "
              f"{n_read} blocks readable ({n - n_read} in the lost open chunk)")
        print(f"  scan-read (open_bag + iterate)   {t_read:6.2f} s   1.00")
        print(f"  plain file copy                  {t_copy:6.2f} s   {t_copy / t_read:.2f}")
        print(f"  reindex (copy + replace)         {t_re:6.2f} s   {t_re / t_read:.2f}   "
              f"{report.message_count} messages, {report.chunks} chunks")
        print(f"  reindex --in-place               {t_inp:6.2f} s   {t_inp / t_read:.2f}   "
              f"{report_b.message_count} messages, {report_b.chunks} chunks")


if __name__ == "__main__":
    main()
