"""``rotor-twin`` command line: one subcommand per module ``cli/cmd_*.py``.

Each command module defines ``register(subparsers) -> None`` that adds its
parser and sets ``func=handler`` (``handler(args) -> int``). User mistakes
(:class:`rotor_twin.errors.UserError`, e.g. a :class:`RotorFileError`) and the other errors of
the family (:class:`rotor_twin.errors.RotorTwinError`: a solver that did not converge, a node
set that did not come up) are printed as one clear line and exit with status 2; no traceback.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import pkgutil
import sys
import warnings

from rotor_twin.cli.common import check_outputs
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
        epilog="'rotor-twin COMMAND --help' shows a command's options. Every command prints "
        "a short summary on stdout with the full paths of the files it wrote; --json gives "
        "machine output; relative paths are relative to the current folder.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for name in _command_modules():
        importlib.import_module(f"rotor_twin.cli.{name}").register(sub)
    return parser


def _verb_parser(parser: argparse.ArgumentParser, command: str) -> argparse.ArgumentParser:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            return action.choices[command]
    return parser


def _unrecognised(verb: argparse.ArgumentParser, extra: list[str]) -> str:
    """'unrecognized arguments: --sped 450 (did you mean --speed?)'."""
    import difflib

    options = [o for a in verb._actions for o in a.option_strings if o.startswith("--")]
    hints = []
    for tok in extra:
        if tok.startswith("--"):
            close = difflib.get_close_matches(tok.split("=", 1)[0], options, n=1, cutoff=0.6)
            if close:
                hints.append(f"{tok.split('=', 1)[0]} -> {close[0]}?")
    return ("unrecognized arguments: " + " ".join(extra)
            + (f" (did you mean: {', '.join(hints)})" if hints else ""))


def _mistyped_options(parser: argparse.ArgumentParser, argv: list[str]) -> None:
    """A verb's option that does not exist (``--sped``) is named with the verb's usage
    before argparse would complain about something else (a required option it hides)."""
    verbs = next((a.choices for a in parser._actions
                  if isinstance(a, argparse._SubParsersAction)), {})
    i = next((k for k, tok in enumerate(argv) if tok in verbs), None)
    if i is None:
        return
    verb = verbs[argv[i]]
    options = [o for a in verb._actions for o in a.option_strings]
    extra = []
    for tok in argv[i + 1:]:
        if tok == "--":
            break
        name = tok.split("=", 1)[0]
        if name.startswith("--") and not any(o.startswith(name) for o in options):
            extra.append(name)
    if extra:
        verb.error(_unrecognised(verb, extra))


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    _mistyped_options(parser, sys.argv[1:] if argv is None else list(argv))
    args, extra = parser.parse_known_args(argv)
    if not getattr(args, "func", None):
        if extra:
            parser.error(_unrecognised(parser, extra))
        parser.print_help(sys.stderr)
        return 2
    if extra:  # the verb's own usage, not the top-level one
        verb = _verb_parser(parser, args.command)
        verb.error(_unrecognised(verb, extra))
    if argv is None:  # run as a program (console script, -m): this process's DDS on loopback
        try:
            apply_loopback_profile()
        except ValueError as exc:
            print(f"rotor-twin {args.command}: error: {exc}", file=sys.stderr)
            return 2
    _one_line_warnings(args.command)
    try:
        check_outputs(args)  # before the work: a long run never ends on an unwritable path
        return int(args.func(args) or 0)
    except RotorTwinError as exc:  # UserError, RotorFileError, SolverError, ...
        print(f"rotor-twin {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rotor-twin {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # the user's environment: a full disk, a read-only folder, ...
        if exc.errno not in _USER_ERRNOS:
            raise
        where = f" {exc.filename}" if exc.filename else ""
        print(f"rotor-twin {args.command}: error: cannot use{where}: {exc.strerror}",
              file=sys.stderr)
        return 2
    except MemoryError:
        print(f"rotor-twin {args.command}: error: out of memory: the model or the request "
              "is too large for this machine (see the limits in docs/rotor-file.md)",
              file=sys.stderr)
        return 2


#: OSError numbers that are the user's to fix (space, permissions, paths).
_USER_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EACCES, errno.EPERM,
                errno.EROFS, errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG,
                errno.EEXIST, errno.ENXIO, errno.ELOOP, errno.EINVAL}


_SHOW_WARNING = warnings.showwarning


def _one_line_warnings(command: str) -> None:
    """The library's warnings about the user's input as one line each on stderr."""
    from rotor_twin.model.plausibility import UnusualValueWarning

    default = _SHOW_WARNING

    def show(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001
        if issubclass(category, UnusualValueWarning):
            print(f"rotor-twin {command}: warning: {message}", file=file or sys.stderr)
        else:
            default(message, category, filename, lineno, file, line)

    warnings.showwarning = show


def replay_main() -> int:
    """Console entry ``rotor-twin-replay BAG [--rate R] ...``: ``rotor-twin replay``, run as
    a program (so on the loopback DDS profile)."""
    sys.argv.insert(1, "replay")
    return main()


if __name__ == "__main__":
    # Re-import by name so the command modules and this share one UserError class.
    from rotor_twin.cli.main import main as _main

    sys.exit(_main())
