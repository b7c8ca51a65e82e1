"""``rotor-twin`` command line: one subcommand per module ``cli/cmd_*.py``.

Each command module defines ``register(subparsers) -> None`` that adds its
parser and sets ``func=handler`` (``handler(args) -> int``). User mistakes
(:class:`rotor_twin.errors.UserError`, e.g. a :class:`RotorFileError`) and the other errors of
the family (:class:`rotor_twin.errors.RotorTwinError`: a solver that did not converge, a node
set that did not come up) are printed as one clear line and exit with status 2; no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from rotor_twin.errors import RotorTwinError, UserError
from rotor_twin.nodes.loopback import apply_loopback_profile

__all__ = ["UserError", "build_parser", "main", "replay_main"]


def _command_modules() -> list[str]:
    import rotor_twin.cli as pkg

    return sorted(
        m.name for m in pkgutil.iter_modules(pkg.__path__) if m.name.startswith("cmd_")
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rotor-twin",
        description="Digital twin of rotating machinery with malfunctions "
        "(speeds in rad/s, lengths in m unless an option says otherwise).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _command_modules():
        importlib.import_module(f"rotor_twin.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if argv is None:  # run as a program (console script, -m): this process's DDS on loopback
        try:
            apply_loopback_profile()
        except ValueError as exc:
            print(f"rotor-twin {args.command}: error: {exc}", file=sys.stderr)
            return 2
    try:
        return int(args.func(args) or 0)
    except RotorTwinError as exc:  # UserError, RotorFileError, SolverError, ...
        print(f"rotor-twin {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rotor-twin {args.command}: interrupted", file=sys.stderr)
        return 130


def replay_main() -> int:
    """Console entry ``rotor-twin-replay BAG [--rate R] ...``: ``rotor-twin replay``, run as
    a program (so on the loopback DDS profile)."""
    sys.argv.insert(1, "replay")
    return main()


if __name__ == "__main__":
    # Re-import by name so the command modules and this share one UserError class.
    from rotor_twin.cli.main import main as _main

    sys.exit(_main())
