"""``rotor-twin launch``: start the twin's node set, optionally run a scenario, summarise.

``rotor-twin demo`` (what ``./twin run`` calls) is ``launch --scenario default``."""

from __future__ import annotations

import argparse
import math

from rotor_twin.cli.output import VerbOutput
from rotor_twin.errors import UserError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "launch",
        help="start the ROS 2 node set (integrator, steady_state, comparator, recorder)",
        description="Start the twin's nodes as separate processes with a params file, run a "
        "scripted scenario (or for --duration seconds of simulated time, or until Ctrl-C), "
        "stop everything cleanly and print a summary read back from the recorded MCAP bag.",
    )
    p.add_argument("config", nargs="?", default=None,
                   help="ROS 2 params file for the nodes (default: config/twin.yaml)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="stop after S seconds of simulated time (without --scenario)")
    p.add_argument("--scenario", metavar="FILE",
                   help="scenario YAML, or 'default' for config/scenario_default.yaml")
    p.add_argument("--mode", choices=("realtime", "fast"),
                   help="integrator mode (default: the scenario's, else the params file's)")
    p.add_argument("--output", metavar="DIR",
                   help="run directory for the bag and the node logs (default: runs/twin_<UTC>)")
    p.add_argument("--namespace", metavar="NAME",
                   help="ROS namespace of the twin: every topic and service under /NAME "
                   "(default: rotor); twins in different namespaces share one ROS graph "
                   "(/diagnostics is global, hardware_id = NAME)")
    p.add_argument("--foxglove", action="store_true",
                   help="also start the Foxglove bridge (WebSocket on 127.0.0.1:8765 by "
                   "default; open config/foxglove_layout.json in Foxglove)")
    p.add_argument("--fleet", metavar="FLEET.yaml",
                   help="run several twins at once in one ROS graph, one per machine of the "
                   "fleet file (namespace, rotor file, params, scenario each; see "
                   "config/fleet_two_machines.yaml); each machine's bag and logs in DIR/<machine>; "
                   "one failing stops the others")
    p.set_defaults(func=run)

    d = subparsers.add_parser(
        "demo",
        help="the twin's main job: the default scenario in fast mode (launch --scenario default)",
        description="Run the default scenario (config/scenario_default.yaml) on the node set: "
        "run-up, 450 rad/s, seal rub injected and cleared, 215 rad/s, breathing crack; print "
        "the summary (topics and counts, predictions, faults flagged, the MCAP path).",
    )
    d.add_argument("--output", metavar="DIR",
                   help="run directory for the bag and the node logs (default: runs/twin_<UTC>)")
    d.set_defaults(func=run, config="twin.yaml", duration=None, scenario="default", mode=None,
                   namespace="rotor", foxglove=False)


def run(args: argparse.Namespace) -> int:
    from rotor_twin.nodes.common import normalize_namespace, resolve_config
    from rotor_twin.nodes.launch import check_params_file
    from rotor_twin.nodes.scenario import ScenarioError, load_scenario

    if getattr(args, "fleet", None):
        return run_fleet(args)
    if args.namespace is None:
        args.namespace = "rotor"
    try:
        config = resolve_config(args.config or "twin.yaml", "twin.yaml", "params file")
    except FileNotFoundError as exc:
        raise UserError(str(exc)) from None
    check_params_file(config)
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UserError(f"--duration must be a positive number of seconds, got {args.duration}")
    try:
        normalize_namespace(args.namespace)
    except ValueError as exc:
        raise UserError(f"--namespace: {exc}") from None
    scenario = None
    if args.scenario:
        name = "scenario_default.yaml" if args.scenario == "default" else args.scenario
        try:
            scenario = load_scenario(resolve_config(name, name, "scenario file"))
        except (FileNotFoundError, ScenarioError) as exc:
            raise UserError(str(exc)) from None
        if args.duration is not None:
            raise UserError("give either --scenario or --duration, not both")

    from rotor_twin.nodes.launch import LaunchError, launch

    out = VerbOutput(args.command)
    run_dir = out.folder(args.output, "--output") if args.output else None
    try:
        result = launch(config, output_dir=run_dir,
                        duration_s=args.duration, scenario=scenario, mode=args.mode,
                        namespace=args.namespace, foxglove=args.foxglove,
                        progress=out.progress)
    except LaunchError as exc:  # a node died or stopped making progress: not the user's
        print(f"rotor-twin {args.command}: error: {exc}", file=out.err, flush=True)
        return 1
    out.say(_summary(result, args.command))
    if result.interrupted:
        return 130
    refused = [s for s in result.steps if not s[2]]
    return 1 if refused else 0


def run_fleet(args: argparse.Namespace) -> int:
    """``launch --fleet FILE``: every machine of the fleet file at once, then a summary
    per machine."""
    given = [flag for flag, v in (("a params file", args.config), ("--scenario", args.scenario),
                                  ("--duration", args.duration)) if v is not None]
    if args.namespace is not None:
        given.append("--namespace")
    if given:
        raise UserError(f"--fleet: give {' and '.join(given)} in the fleet file (per "
                        "machine), not on the command line")
    from rotor_twin.nodes.common import resolve_config
    from rotor_twin.nodes.fleet import load_fleet
    from rotor_twin.nodes.fleet import run_fleet as run_machines

    try:
        path = resolve_config(args.fleet, args.fleet, "fleet file")
    except FileNotFoundError as exc:
        raise UserError(str(exc)) from None
    machines = load_fleet(path, foxglove=args.foxglove)
    out = VerbOutput(args.command)
    run_dir = out.folder(args.output, "--output") if args.output else None
    out.progress(f"fleet {path}: " + ", ".join(
        f"{m.name} ({m.rotor_file.name if m.rotor_file else 'params file rotor'})"
        for m in machines))
    result = run_machines(machines, output_dir=run_dir, mode=args.mode,
                          foxglove=args.foxglove, progress=out.progress)
    text = result.summary(lambda r: _summary(r, "launch"))
    if result.errors:  # a machine failed: its message (node, log) on stderr too
        print(f"rotor-twin {args.command}: error: machine {result.failed_first} failed "
              f"(the others were stopped)", file=out.err, flush=True)
    out.say(text)
    return result.status


def _summary(result, command: str) -> str:
    """The launcher's summary headed by the verb (``demo`` is the twin's main job, ``twin
    run``), the wall time split into start-up and run when the launcher measured both."""
    text = result.summary()
    first, _, rest = text.partition("\n")
    label = "twin run" if command == "demo" else "launch"
    startup = getattr(result, "startup_s", math.nan)
    if math.isfinite(startup) and not result.interrupted:
        first = (f"{label}: {result.sim_time_s:.2f} s simulated in "
                 f"{result.wall_time_s - startup:.1f} s wall after a {startup:.1f} s start-up")
    else:
        first = first.replace("twin run:", f"{label}:", 1)
    return first + ("\n" + rest if rest else "")
