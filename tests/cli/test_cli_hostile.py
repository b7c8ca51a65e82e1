"""Every failure a user can cause is one line on stderr and exit status 2, from every verb:
unreadable rotor files (binary, not UTF-8), outputs that cannot be written, bags that are
not bags (text, empty, truncated), scenario files with bad steps, absurd arguments.

In-process (``rotor_twin.cli.main.main``) with a time bound per case; nothing here runs a
solver for long: every case is refused before the work.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fuzz"))

from cli_runner import run_cli  # noqa: E402

CONFIG = Path(__file__).resolve().parents[2] / "config"
TWO_SPAN = str(CONFIG / "two_span.yaml")


@pytest.fixture
def files(tmp_path):
    """Hostile files of each kind, by name."""
    f = {}
    f["binary"] = tmp_path / "binary.yaml"
    f["binary"].write_bytes(bytes(range(256)) * 8)
    f["latin1"] = tmp_path / "latin1.yaml"
    f["latin1"].write_bytes((CONFIG / "two_span.yaml").read_bytes().replace(
        b"Two-span", b"Zwei-Feld \xe4", 1))
    f["empty"] = tmp_path / "empty.yaml"
    f["empty"].write_bytes(b"")
    f["textbag"] = tmp_path / "textbag.mcap"
    f["textbag"].write_text("this is not a bag\n")
    f["emptybag"] = tmp_path / "emptybag"
    f["emptybag"].mkdir()
    f["cutbag"] = tmp_path / "cut.mcap"
    f["cutbag"].write_bytes(b"\x89MCAP0\r\n" + b"\x01" * 7)
    f["readonly"] = tmp_path / "readonly"
    f["readonly"].mkdir()
    f["readonly"].chmod(0o500)
    f["afile"] = tmp_path / "afile"
    f["afile"].write_text("x")
    yield f
    f["readonly"].chmod(0o700)


def _bad_scenarios(tmp_path) -> list[tuple[str, str]]:
    cases = {
        "step_time_text": ("steps:\n  - {at_s: soon, stop: true}\n", "at_s"),
        "step_hex": ("steps:\n  - {at_s: 0x10, stop: true}\n", "hexadecimal"),
        "negative_time": ("steps:\n  - {at_s: -1, stop: true}\n", "must be between 0"),
        "nan_speed": ("steps:\n  - {at_s: 1, set_speed: {target_rad_s: .nan}}\n", "finite"),
        "two_actions": ("steps:\n  - {at_s: 1, stop: true, set_speed: {target_rad_s: 3}}\n",
                        "exactly one of"),
        "bad_param": ("steps:\n  - {at_s: 1, fault: {name: rub, action: change, parameters:"
                      " {clearance_m: 0x10}}}\n", "hexadecimal"),
        "unknown_key": ("stepz: []\n", "unknown key 'stepz'"),
        "dup_key": ("mode: fast\nmode: realtime\nsteps: []\n", "duplicate key 'mode' at lines "
                    "1 and 2"),
        "binary": ("\x00\x01\x02", "binary"),
    }
    out = []
    for name, (text, word) in cases.items():
        p = tmp_path / f"scenario_{name}.yaml"
        p.write_text(text)
        out.append((str(p), word))
    return out


def _cases(f, tmp_path):
    ro = f["readonly"]
    return [
        # unreadable rotor files, every verb that takes one
        (["modes", str(f["binary"])], "is a binary file"),
        (["campbell", str(f["latin1"]), "--speeds", "0:100:3"], "is not UTF-8 text"),
        (["unbalance", str(f["empty"]), "--speeds", "0:100:3"], "is empty"),
        (["steady", str(f["binary"]), "--speed", "100"], "is a binary file"),
        (["simulate", str(f["latin1"]), "--speed", "100"], "is not UTF-8"),
        (["sweep", str(f["empty"]), "--from", "10", "--to", "20"], "is empty"),
        (["linear", "--case", str(f["binary"]), "--out", str(tmp_path / "lin")], "binary"),
        # outputs that cannot be written (checked before the work)
        (["modes", TWO_SPAN, "--plot", str(ro / "m.png")], "no permission"),
        (["modes", TWO_SPAN, "--plot", str(tmp_path)], "is a folder"),
        (["modes", TWO_SPAN, "--plot", str(f["afile"] / "m.png")], "cannot write"),
        (["modes", TWO_SPAN, "--plot", str(tmp_path / "m.docx")], "a figure is written as"),
        (["campbell", TWO_SPAN, "--speeds", "0:100:3", "--json", str(ro / "c.json")],
         "no permission"),
        (["simulate", TWO_SPAN, "--speed", "100", "--json", str(ro / "s.json")],
         "no permission"),
        (["linear", "--out", str(f["afile"])], "is a file, not a folder"),
        (["analyze", str(f["textbag"]), "--out", str(ro / "rep")], "permission"),
        # bags that are not bags
        (["analyze", str(f["textbag"]), "--out", str(tmp_path / "rep")], ""),
        (["analyze", str(f["emptybag"]), "--out", str(tmp_path / "rep2")], ""),
        (["replay", str(f["textbag"])], ""),
        (["replay", str(f["emptybag"])], ""),
        (["reindex", str(f["textbag"])], ""),
        (["export", str(f["textbag"]), "--out", str(tmp_path / "x.npz")], ""),
        # absurd arguments
        (["modes", TWO_SPAN, "--speed", "nan"], ""),
        (["modes", TWO_SPAN, "--speed", "-5"], ""),
        (["modes", TWO_SPAN, "--speed", "1e300"], ""),
        (["modes", TWO_SPAN, "--count", "0"], "--count"),
        (["campbell", TWO_SPAN, "--speeds", "0:1e9:100000000"], ""),
        (["campbell", TWO_SPAN, "--speeds", "a:b:c"], ""),
        (["unbalance", TWO_SPAN, "--speeds", "0:100:3", "--nodes", "999"], "999"),
        (["simulate", TWO_SPAN, "--speed", "100", "--duration", "1e12"],
         "ROTOR_TWIN_MAX_TIME_STEPS"),
        (["simulate", TWO_SPAN, "--speed", "100", "--fault", "nope"], "nope"),
        (["steady", TWO_SPAN, "--speed", "100", "--harmonics", "100000"], ""),
        (["launch", str(f["binary"])], "is a binary file"),
        (["launch", TWO_SPAN], "not a ROS 2 params file"),
        (["launch", "--duration", "-1"], "--duration"),
        (["launch", "--scenario", str(tmp_path / "missing.yaml")], ""),
    ]


def _problem(argv, word, bound=60.0) -> str:
    """'' if ``argv`` is refused with one error line containing ``word``, else why not."""
    try:
        _check(argv, word, bound)
    except AssertionError as exc:
        return f"{argv[:2]}...: {str(exc)[:600]}"
    return ""


def _check(argv, word, bound=60.0):
    run = run_cli(argv, bound)
    assert not run.hung, f"{argv}: no answer within {bound:g} s"
    lines = [ln for ln in run.stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ": error: " in ln]
    assert run.rc == 2, (argv, run.rc, run.stderr[-1500:])
    assert "Traceback" not in run.stderr, run.stderr[-1500:]
    assert len(errors) == 1 and len(errors[0]) < 1000, (argv, run.stderr[-1500:])
    assert word in errors[0], (argv, errors[0])


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_every_verb_refuses_with_one_line(files, tmp_path):
    problems = [_problem(argv, word) for argv, word in _cases(files, tmp_path)]
    assert not [p for p in problems if p], "\n".join(p for p in problems if p)


def test_every_verb_refuses_with_one_line_as_root_too(files, tmp_path):
    """The cases that do not depend on file permissions (so they also run as root)."""
    problems = []
    for argv, word in _cases(files, tmp_path):
        if any(str(files["readonly"]) in a for a in argv):
            continue
        problems.append(_problem(argv, word))
    assert not [p for p in problems if p], "\n".join(p for p in problems if p)


def test_bad_scenario_files(tmp_path):
    problems = [_problem(["launch", "--scenario", path], word)
                for path, word in _bad_scenarios(tmp_path)]
    assert not [p for p in problems if p], "\n".join(p for p in problems if p)


def _chatter_bag(folder: Path, n: int = 2000) -> tuple[Path, list[tuple[int, int]]]:
    """A complete one-file bag of ``n`` String messages ``seq i``, in small chunks; its
    file and the (offset, length) of each chunk, from the file's own summary."""
    from mcap.reader import SeekingReader
    from rclpy.serialization import serialize_message
    from rotor_twin.io.bag_writer import BagWriter
    from std_msgs.msg import String

    with BagWriter(folder, chunk_size=2048) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        for i in range(n):
            w.write("/chatter", serialize_message(String(data=f"seq {i}")), 1_000 + i)
    mcap = next(folder.glob("*.mcap"))
    with open(mcap, "rb") as fh:
        chunks = SeekingReader(fh).get_summary().chunk_indexes
    return mcap, sorted((c.chunk_start_offset, c.chunk_length) for c in chunks)


def _messages_in_chunk(data: bytes, offset: int, length: int) -> int:
    """Messages in the chunk record at ``offset``, decoded by the mcap library itself."""
    import io

    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk

    chunk = Chunk.read(ReadDataStream(io.BytesIO(data[offset + 9:offset + length])))
    return sum(isinstance(r, Message) for r in breakup_chunk(chunk))


def test_truncated_bags_nothing_recoverable_is_refused_the_first_chunk_recovered(tmp_path):
    """A bag cut off before its first message was whole (0 bytes, inside the magic, 15
    bytes, inside the header record, just before the end of the first chunk) is not a
    recording: analyze, reindex and replay refuse it with one line (exit 2) and leave the
    file as it was; cut just after its first chunk, the chunk's messages are recovered."""
    from rotor_twin.io.bag_reader import open_bag

    data_mcap, chunks = _chatter_bag(tmp_path / "full")
    data = data_mcap.read_bytes()
    first_end = sum(chunks[0])
    header_len = 8 + 9 + int.from_bytes(data[9:17], "little")  # magic + Header record
    cuts = {"empty": 0, "in_magic": 5, "15_bytes": 15, "in_header": header_len - 3,
            "in_first_chunk": first_end - 1}
    problems = []
    for name, cut in cuts.items():
        for layout in ("file", "folder"):
            where = tmp_path / f"{name}_{layout}"
            where.mkdir()
            target = where / "bag_0.mcap"
            target.write_bytes(data[:cut])
            bag = target if layout == "file" else where
            if layout == "file" and cut < 8:  # not even the magic: not an MCAP file
                word = "not an MCAP file"
            else:
                word = "not a bag, nothing recoverable"
            for argv in (["analyze", str(bag), "--out", str(where / "report")],
                         ["replay", str(bag)]):
                problems.append(_problem(argv, word))
            problems.append(_problem(["reindex", str(bag), "--force"],
                                     "not a bag, nothing recoverable"))
            assert target.read_bytes() == data[:cut], (name, layout)  # untouched
            assert sorted(p.name for p in where.iterdir()) == ["bag_0.mcap"], (name, layout)
    assert not [p for p in problems if p], "\n".join(p for p in problems if p)

    # cut just after the first chunk: its messages, in order, and reindex makes it whole
    in_first = _messages_in_chunk(data, *chunks[0])
    cut_dir = tmp_path / "after_first_chunk"
    cut_dir.mkdir()
    (cut_dir / "bag_0.mcap").write_bytes(data[:first_end])
    run = run_cli(["reindex", str(cut_dir), "--force"], 60.0)
    assert run.rc == 0, run.stderr
    with open_bag(cut_dir) as bag:
        assert not bag.truncated
        seqs = [int(bag.decode(r).data.split()[1]) for r in bag.records()]
    assert seqs == list(range(in_first)) and in_first > 0
