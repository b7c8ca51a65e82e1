"""The live twin under abuse: the integrator's services and parameters fed NaN, ±inf,
negative and above-limit speeds, unknown faults, unknown action codes and bad fault
parameters, then a burst of rapid calls (valid and invalid mixed, all in flight at once).

Each call gets an answer: a refusal that says what was wrong, or an acceptance that acts
(the expectation is built by the test from the request, not read from the twin: what a
refusal must name, which calls change the commanded speed). Afterwards every node still
runs; stopped with SIGINT, the set ends cleanly and the bag (read back with the library's
reader) holds every probe block without a gap in sequence or stamp, and exactly the speed
commands the accepted calls gave. The node set is the one a user starts (``rotor-twin
launch``, fast mode, capped at real time so it stays light on 2 cores); no waits on
wall-clock time, only on conditions.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import test_launcher
import yaml
from test_launcher import NODE_NAMES, LauncherProcess, _gone, _tracebacks, _wait

pytestmark = [pytest.mark.ros, pytest.mark.timeout(1500)]

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"
NS = "/rotor"
_SPEED = yaml.safe_load((ROOT / "config" / "two_span.yaml").read_text())["speed"]
MAX_SPEED, DEFAULT_SPEED = float(_SPEED["max_rad_s"]), float(_SPEED["default_rad_s"])
BURST = 1200  # calls in flight at once (half set_speed, half set_fault)
PREDICT_BURST = 100  # steady_state's ~/predict calls in flight with them


def _service_qos():
    """The test's clients keep every request and response (the default services QoS
    keeps 10): a request lost here would be the test's fault, not the twin's."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=BURST, history=HistoryPolicy.KEEP_ALL,
                      reliability=ReliabilityPolicy.RELIABLE)


def _speed_cases():
    """(target rad/s, ramp rad/s^2, None = accepted or the word a refusal must say)."""
    return [
        (math.nan, 0.0, "finite"), (math.inf, 0.0, "finite"), (-math.inf, 0.0, "finite"),
        (-5.0, 0.0, ">= 0"), (-0.001, 50.0, ">= 0"), (MAX_SPEED + 1.0, 0.0, "maximum"),
        (1e308, 0.0, "maximum"), (400.0, -1.0, "ramp"), (400.0, math.nan, "ramp"),
        (400.0, math.inf, "ramp"), (400.0, -math.inf, "ramp"),
        (400.0, 0.0, None),  # ramp 0 = the integrator's default ramp
        (410.0, 200.0, None), (MAX_SPEED, 1e6, None), (420.0, 1e6, None),
    ]


def _fault_cases(SetFault):
    """(name, kind, action, parameters, None = accepted or the word a refusal must say)."""
    inject, change, clear = (SetFault.Request.ACTION_INJECT, SetFault.Request.ACTION_CHANGE,
                             SetFault.Request.ACTION_CLEAR)
    return [
        ("rub", "", 0, {}, "action"), ("rub", "", 4, {}, "action"),
        ("rub", "", 255, {}, "action"),
        ("", "", inject, {}, "empty"),
        ("no_such_fault", "", clear, {}, "no_such_fault"),
        ("no_such_fault", "", change, {"clearance_m": "1e-4"}, "no_such_fault"),
        ("no_such_fault", "", inject, {}, "kind"),
        ("bogus", "banana", inject, {}, "banana"),
        ("rub", "crack", inject, {}, "crack"),
        ("rub", "", inject, {"clearance_m": "nan"}, "clearance_m"),
        ("rub", "", inject, {"clearance_m": "-8e-5"}, "clearance_m"),
        ("rub", "", inject, {"clearance_m": "inf"}, "clearance_m"),
        ("rub", "", inject, {"clearance_m": "1e400"}, "1e400"),
        ("rub", "", inject, {"clearance_m": "0x10"}, "hexadecimal"),
        ("rub", "", inject, {"clearance_m": "[1, 2]"}, "one number"),
        ("rub", "", inject, {"clearance_m": "banana"}, "clearance_m"),
        ("rub", "", inject, {"friction": "-0.15"}, "friction"),
        ("rub", "", inject, {"contact_stiffness_n_per_m": "1e308"}, "contact_stiffness"),
        ("rub", "", inject, {"no_such_key": "1.0"}, "no_such_key"),
        ("rub", "", inject, {"clearance_m": "8e-5" * 1000}, "too long"),
        ("rub", "", inject, {}, None),
        ("rub", "", change, {"node": "5"}, "node"),  # where it acts: fixed while running
        ("rub", "", change, {"clearance_m": "9e-5", "friction": "0.2"}, None),
        ("rub", "", change, {"clearance_m": "-1"}, "clearance_m"),
        ("rub", "", clear, {}, None),
        ("crack", "", inject, {"depth_ratio": "1.5"}, "depth_ratio"),
        ("crack", "", inject, {"depth_ratio": "nan"}, "depth_ratio"),
    ]


def _param_cases():
    """Live and read-only integrator parameters set to nonsense: each refused."""
    return [("default_ramp_rad_s2", math.nan), ("default_ramp_rad_s2", math.inf),
            ("default_ramp_rad_s2", -5.0), ("default_ramp_rad_s2", 0.0),
            ("default_ramp_rad_s2", "fast"), ("max_real_time_factor", math.nan),
            ("max_real_time_factor", -1.0), ("pace_timeout_s", -math.inf),
            ("blocks_per_call", 0), ("blocks_per_call", 10**12), ("blocks_per_call", 2.5),
            ("rotor_file", "/dev/zero"), ("sample_rate_hz", 0.0), ("mode", "warp")]


def _burst(SetSpeed, SetFault, KeyValue):
    """BURST requests, half speed, half fault, valid and invalid interleaved: (service,
    request, expected accepted)."""
    out = []
    for i in range(BURST // 2):
        k = i % 6
        if k == 0:
            out.append(("speed", SetSpeed.Request(target_rad_s=430.0 + 10.0 * (i % 12 == 0),
                                                  ramp_rad_s2=500.0, source="burst"), True))
        elif k == 1:
            out.append(("speed", SetSpeed.Request(target_rad_s=math.nan), False))
        elif k == 2:
            out.append(("speed", SetSpeed.Request(target_rad_s=-1.0 - i), False))
        elif k == 3:
            out.append(("speed", SetSpeed.Request(target_rad_s=MAX_SPEED * (1 + i)), False))
        elif k == 4:
            out.append(("speed", SetSpeed.Request(target_rad_s=430.0, ramp_rad_s2=-1.0 * i),
                        False))
        else:
            out.append(("speed", SetSpeed.Request(target_rad_s=440.0, source="burst"), True))
        j = i % 5
        params = []
        if j == 0:
            req, ok = SetFault.Request(name="rub", action=SetFault.Request.ACTION_CHANGE), True
            params = [KeyValue(key="clearance_m", value=f"{8e-5 + 1e-7 * (i % 7):.3e}")]
        elif j == 1:
            req, ok = SetFault.Request(name="rub", action=7 + i % 200), False
        elif j == 2:
            req, ok = SetFault.Request(name=f"ghost_{i}", action=SetFault.Request.ACTION_CLEAR), \
                False
        elif j == 3:
            req, ok = SetFault.Request(name="rub", action=SetFault.Request.ACTION_CHANGE), False
            params = [KeyValue(key="clearance_m", value=("nan", "-1", "inf", "x")[i % 4])]
        else:  # inject / clear in turn
            req, ok = SetFault.Request(name="rub", action=(SetFault.Request.ACTION_INJECT,
                                                           SetFault.Request.ACTION_CLEAR)
                                       [(i // 5) % 2]), True
        req.parameters = params
        out.append(("fault", req, ok))
    return out


def test_services_under_abuse_answer_each_call_and_lose_nothing(tmp_path, ros_node,
                                                                monkeypatch):
    from diagnostic_msgs.msg import KeyValue
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rotor_twin.io.bag_reader import open_bag
    from std_srvs.srv import Trigger

    from rotor_twin_msgs.srv import SetFault, SetSpeed

    cfg = tmp_path / "twin.yaml"  # fast mode at most at real time: light on 2 cores
    text = CONFIG.read_text()
    assert "    max_real_time_factor: 0.0" in text
    cfg.write_text(text.replace("    max_real_time_factor: 0.0", "    max_real_time_factor: 1.0"))
    monkeypatch.setattr(test_launcher, "CONFIG", cfg)
    run = LauncherProcess(tmp_path / "run", "--mode", "fast")
    speed = ros_node.create_client(SetSpeed, f"{NS}/set_speed", qos_profile=_service_qos())
    fault = ros_node.create_client(SetFault, f"{NS}/set_fault", qos_profile=_service_qos())
    params = AsyncParameterClient(ros_node, f"{NS}/integrator")
    predict = ros_node.create_client(Trigger, f"{NS}/steady_state/predict",
                                     qos_profile=_service_qos())

    def answer(future, what):
        _wait(lambda: future.done() or run.proc.poll() is not None, 120, what)
        assert future.done(), f"{what}: the launcher ended\n{run.output()}"
        return future.result()

    problems: list[str] = []

    def judge(what, accepted, reason, expected):
        if expected is None and not accepted:
            problems.append(f"{what}: refused ({reason!r}), expected accepted")
        elif expected is not None and accepted:
            problems.append(f"{what}: accepted, expected a refusal naming {expected!r}")
        elif expected is not None and expected.lower() not in reason.lower():
            problems.append(f"{what}: refusal {reason!r} does not name {expected!r}")
        elif expected is None and reason:
            problems.append(f"{what}: accepted with a reason {reason!r}")

    accepted_targets: list[float] = []  # in call order: the commands that must be recorded
    counts = {"calls": 0, "answered": 0, "accepted": 0, "refused": 0}
    try:
        _wait(lambda: run.said("node set up") or run.proc.poll() is not None, 600,
              "the node set to come up")
        assert run.proc.poll() is None, run.output()
        assert speed.wait_for_service(timeout_sec=60) and fault.wait_for_service(timeout_sec=60)
        assert params.wait_for_services(timeout_sec=60)
        assert predict.wait_for_service(timeout_sec=60)
        pids = run.node_pids()
        assert sorted(pids) == sorted(NODE_NAMES)

        # one by one: each answer checked against what the request itself says
        for target, ramp, expected in _speed_cases():
            res = answer(speed.call_async(SetSpeed.Request(target_rad_s=target,
                                                           ramp_rad_s2=ramp, source="abuse")),
                         f"set_speed({target}, {ramp})")
            judge(f"set_speed({target}, {ramp})", res.accepted, res.reason, expected)
            # before the first acceptance the rotor runs at the rotor file's speed
            if (not accepted_targets and res.current_rad_s != DEFAULT_SPEED) \
                    or not 0.0 <= res.current_rad_s <= MAX_SPEED:
                problems.append(f"set_speed({target}, {ramp}): current {res.current_rad_s}")
            if res.accepted:
                accepted_targets.append(target)
        for name, kind, action, kv, expected in _fault_cases(SetFault):
            req = SetFault.Request(name=name, kind=kind, action=action,
                                   parameters=[KeyValue(key=k, value=v) for k, v in kv.items()])
            what = f"set_fault({name!r}, {kind!r}, {action}, {str(kv)[:60]})"
            res = answer(fault.call_async(req), what)
            judge(what, res.accepted, res.reason, expected)
        for name, value in _param_cases():
            before = answer(params.get_parameters([name]), f"get {name}").values[0]
            res = answer(params.set_parameters([Parameter(name, value=value)]),
                         f"set {name} = {value!r}").results[0]
            after = answer(params.get_parameters([name]), f"get {name}").values[0]
            if res.successful or not res.reason or after != before:
                problems.append(f"parameter {name} = {value!r}: successful={res.successful}, "
                                f"reason {res.reason!r}, value {before} -> {after}")
        huge = answer(speed.call_async(SetSpeed.Request(target_rad_s=450.0,
                                                        source="x" * 1_000_000)),
                      "set_speed with a 1 MB source")
        judge("set_speed with a 1 MB source", huge.accepted, huge.reason, None)
        if huge.accepted:
            accepted_targets.append(450.0)

        print("\none by one:", "\n".join(problems) or "as expected")
        # the burst: every request in flight at once, answered in any order
        burst = _burst(SetSpeed, SetFault, KeyValue)
        t_burst = time.monotonic()
        futures = []
        for i, (kind, req, ok) in enumerate(burst):
            futures.append(((speed if kind == "speed" else fault).call_async(req), kind, req, ok))
            if i % (BURST // PREDICT_BURST) == 0:
                futures.append((predict.call_async(Trigger.Request()), "predict", None, True))
        counts["calls"] = len(futures)
        # waited on as long as answers keep coming: 120 s without one fails
        answered, last_change = 0, time.monotonic()
        while answered < len(futures) and run.proc.poll() is None:
            n = sum(f.done() for f, *_ in futures)
            if n > answered:
                answered, last_change = n, time.monotonic()
            assert time.monotonic() - last_change < 120, \
                f"{answered} of {len(futures)} burst calls answered, none for 120 s"
            threading.Event().wait(0.1)
        assert run.proc.poll() is None, run.output()
        for i, (f, kind, req, ok) in enumerate(futures):
            res = f.result()
            counts["answered"] += 1
            accepted = res.success if kind == "predict" else res.accepted
            counts["accepted" if accepted else "refused"] += 1
            if kind == "predict":  # a prediction published, or a wait that says so
                if not (res.success or "no prediction" in res.message):
                    problems.append(f"burst {i}: predict: {res.success}, {res.message!r}")
                continue
            if kind == "speed":
                what = f"burst {i}: set_speed({req.target_rad_s}, {req.ramp_rad_s2})"
            else:
                what = f"burst {i}: set_fault({req.name!r}, action {req.action})"
            if res.accepted != ok or (not res.accepted and not res.reason):
                problems.append(f"{what}: accepted={res.accepted} ({res.reason!r}), "
                                f"expected {'accepted' if ok else 'a refusal'}")
            if kind == "speed" and res.accepted:
                accepted_targets.append(req.target_rad_s)
        print(f"\nburst: {counts}, answered in {time.monotonic() - t_burst:.1f} s wall")

        # every node alive after it, none reported dead by the launcher
        assert run.proc.poll() is None and not run.said("error:"), run.output()
        assert all(not _gone(p) for p in pids.values()), run.node_pids()
        assert run.node_pids() == pids
        # and the twin still works: a last command is taken and acted on (blocks at it)
        res = answer(speed.call_async(SetSpeed.Request(target_rad_s=455.0, ramp_rad_s2=1e6)),
                     "the last set_speed")
        assert res.accepted, res.reason
        accepted_targets.append(455.0)
        mcap = run.out / "bag" / "bag_0.mcap"
        size = mcap.stat().st_size
        _wait(lambda: mcap.stat().st_size > size + 100_000, 300, "the recorder to go on")
        run.proc.send_signal(signal.SIGINT)
        rc = run.finish(300)
    finally:
        run.kill_all()
    assert not problems, "\n".join(problems[:40]) + f"\n({len(problems)} problems)"
    assert counts["answered"] == counts["calls"] == BURST + PREDICT_BURST
    assert rc == 130, run.output()  # interrupted, as asked
    for n in NODE_NAMES:
        assert run.status(n).phase.startswith("stopped"), (n, run.status(n))
    assert not _tracebacks(run.logs), _tracebacks(run.logs)

    with open_bag(run.out / "bag") as bag:
        assert not bag.truncated, bag.truncation_message
        blocks = [bag.decode(r) for r in bag.records([f"{NS}/probes"])]
        commands = [bag.decode(r) for r in bag.records([f"{NS}/speed_command"])]
        pacing = [int(kv.value) for r in bag.records(["/diagnostics"])
                  for st in bag.decode(r).status if st.name == "integrator: pacing"
                  for kv in st.values if kv.key == "blocks_published"]
    seqs = [int(b.sequence) for b in blocks]
    assert len(seqs) > 100 and seqs == list(range(len(seqs)))
    assert pacing and max(pacing) <= len(seqs)  # nothing it said it published is missing
    t0 = np.array([b.header.stamp.sec + 1e-9 * b.header.stamp.nanosec for b in blocks])
    block_s = blocks[0].samples_per_probe / blocks[0].sample_rate_hz
    assert np.allclose(np.diff(t0), block_s, rtol=0, atol=1e-6), "a gap in simulated time"
    assert blocks[-1].target_speed_rad_s == 455.0 and blocks[-1].speed_rad_s[-1] == 455.0
    # the speed commands recorded: the initial one, then one per accepted change
    expected, last = [], commands[0].target_rad_s
    for t in accepted_targets:
        if t != last:
            expected.append(t)
            last = t
    assert [c.target_rad_s for c in commands[1:]] == expected
    # a 1 MB source is not copied into the latched command, but what it was is said
    huge_source = [c.source for c in commands if c.source.startswith("x")]
    assert len(huge_source) == 1 and len(huge_source[0]) < 1000, huge_source[:1]
    assert "1000000" in huge_source[0]
