"""``rotor-twin analyze``: bags from this project and from an independent writer (rosbags),
cut-off bags, and things that are not bags."""

from __future__ import annotations

import numpy as np
from rotor_twin.analysis.recording import load_recording
from rotor_twin.analysis.report import write_report
from rotor_twin.cli.main import main as cli
from synthetic_bags import FS, probe_blocks, run, write_bag

ROOT_MSG = "src/rotor_twin_msgs/msg"


def _rosbags_write(path, msgs, topic="/rotor/probes"):
    """Write ProbeBlocks with rosbags (its own CDR serialiser and type store)."""
    from pathlib import Path

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    here = Path(__file__).resolve().parents[2]
    text = (here / ROOT_MSG / "ProbeBlock.msg").read_text()
    store.register(get_types_from_msg(text, "rotor_twin_msgs/msg/ProbeBlock"))
    PB = store.types["rotor_twin_msgs/msg/ProbeBlock"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection(topic, "rotor_twin_msgs/msg/ProbeBlock", typestore=store)
        for m in msgs:
            ours = PB(
                header=Header(stamp=Time(sec=m.header.stamp.sec, nanosec=m.header.stamp.nanosec),
                              frame_id=""), machine="rotor",
                sample_rate_hz=m.sample_rate_hz, probe_names=list(m.probe_names),
                samples_per_probe=m.samples_per_probe, data=np.array(m.data),
                speed_rad_s=np.array(m.speed_rad_s), shaft_angle_rad=np.array(m.shaft_angle_rad),
                keyphasor_times=np.array(m.keyphasor_times), sequence=m.sequence,
                target_speed_rad_s=m.target_speed_rad_s)
            ns = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            w.write(conn, ns, store.serialize_cdr(ours, "rotor_twin_msgs/msg/ProbeBlock"))


def test_a_bag_from_another_writer_loads_sample_exact(tmp_path):
    msgs, (t, speed, angle, data) = probe_blocks(duration_s=2.0, speed0=150.0, speed1=150.0)
    bag = tmp_path / "other_tool"
    _rosbags_write(bag, msgs)
    rec = load_recording(bag)
    assert rec.probes is not None and not rec.truncated
    assert rec.probes.names == ["n1_x", "n1_y"]
    np.testing.assert_allclose(rec.probes.t, t, atol=1e-9)
    np.testing.assert_array_equal(rec.probes.data, data)
    np.testing.assert_array_equal(rec.probes.speed_rad_s, speed)
    assert rec.probes.missing_blocks == []


def test_report_of_a_run_up_finds_the_orders_and_renders(tmp_path):
    # 1x forward circle of 50 um and 2x of 10 um on x (synthetic.signal), speed 100 -> 300 rad/s
    msgs, _ = probe_blocks(duration_s=6.0, speed0=100.0, speed1=300.0)
    bag = tmp_path / "runup"
    write_bag(bag, msgs)
    rec = load_recording(bag)
    report = write_report(rec, tmp_path / "report")
    html = report.html_path.read_text()
    names = {p.name for p in report.figures}
    assert {"trace_n1.png", "orbit_n1.png", "spectrum_n1.png", "waterfall_n1.png",
            "bode_n1.png"} <= names
    for f in report.figures:
        assert f.stat().st_size > 5000  # a real rendered figure, not an empty canvas
        assert f.name in html
    # The Bode data comes from order tracking: constant 50 um 1x and 10 um 2x throughout.
    from rotor_twin.signals.order_tracking import waterfall

    p = rec.probes
    wf = waterfall(p.data, p.sample_rate_hz, shaft_angle_rad=p.shaft_angle_rad, n_revs=8)
    _, a1, _ = wf.bode(1.0, 0)
    _, a2, _ = wf.bode(2.0, 0)
    np.testing.assert_allclose(a1, 50e-6, rtol=0.02)
    np.testing.assert_allclose(a2, 10e-6, rtol=0.05)


def test_cut_off_bag_is_analysed_up_to_its_last_chunk(tmp_path):
    msgs, _ = probe_blocks(duration_s=4.0)
    bag = tmp_path / "cut"
    from rclpy.serialization import serialize_message
    from rotor_twin.io.bag_writer import BagWriter

    w = BagWriter(bag, chunk_size=20_000)
    w.add_topic("/rotor/probes", "rotor_twin_msgs/msg/ProbeBlock")
    for m in msgs:
        w.write("/rotor/probes", serialize_message(m),
                m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
    w.flush()
    f = w.current_file
    # simulate a crash: the file ends in the middle of the data (no summary, no footer)
    raw = open(f, "rb").read()
    w.close()
    open(f, "wb").write(raw[: int(len(raw) * 0.6)])
    (bag / "metadata.yaml").unlink()
    rec = load_recording(bag)
    assert rec.truncated
    assert rec.probes is not None and 0 < rec.probes.blocks < len(msgs)
    assert rec.probes.missing_blocks == []  # a prefix: no holes
    rc = cli(["analyze", str(bag), "--out", str(tmp_path / "r")])
    assert rc == 0
    assert (tmp_path / "r" / "index.html").exists()


def test_not_a_bag_gets_a_clear_message(tmp_path, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_text("not a bag at all")
    assert cli(["analyze", str(junk), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "junk.mcap" in err and "Traceback" not in err


def test_unknown_topics_are_named_not_fatal(tmp_path):
    from rclpy.serialization import serialize_message
    from rotor_twin.io.bag_writer import BagWriter
    from std_msgs.msg import String

    msgs, _ = probe_blocks(duration_s=1.0)
    bag = tmp_path / "mixed"
    with BagWriter(bag) as w:
        w.add_topic("/rotor/probes", "rotor_twin_msgs/msg/ProbeBlock")
        w.add_topic("/chatter", "std_msgs/msg/String")
        for m in msgs:
            ns = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            w.write("/rotor/probes", serialize_message(m), ns)
            w.write("/chatter", serialize_message(String(data="hi")), ns)
    rec = load_recording(bag)
    assert rec.unknown_topics == ["/chatter"]
    report = write_report(rec, tmp_path / "r")
    assert any("/chatter" in n for n in report.notes)


def test_synthetic_run_matches_its_definition():
    # guard for the fixture itself: the ramp integrates to the angle it claims
    t, speed, angle, _ = run(2.0, 100.0, 200.0)
    np.testing.assert_allclose(np.gradient(angle, 1 / FS)[1:-1], speed[1:-1], rtol=1e-6)
