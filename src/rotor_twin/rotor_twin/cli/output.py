"""The output convention of every ``rotor-twin`` verb, in one small helper.

What a verb prints and writes:

- **stdout**: a short human summary — what was computed, the key figures, and every file
  written with its full path (``wrote:`` block at the end);
- **machine output only where asked**: ``--json FILE`` writes JSON to FILE, ``--json -`` (or
  a bare ``--json``) to stdout — the summary then goes to stderr so stdout stays parseable;
- **stderr**: progress bars and notes, and warnings, each distinct one once, in words
  (``rotor-twin VERB: warning: ...``);
- **paths** are taken relative to the folder the user stands in (``./twin`` runs the command
  there). Nothing is created that the user did not ask for: an output file's folder must
  exist (``--plot /no/such/dir/bode.png`` is refused, not created), an output *folder*
  named with ``--out DIR`` is created. Output paths are checked before any computation,
  so a bad path costs nothing.

A verb uses it like this::

    def run(args) -> int:
        out = VerbOutput("campbell", json_target=args.json)
        plot = out.file(args.plot, "--plot", kind="figure")   # checked up front
        ...compute...
        out.say(f"Campbell diagram of {model.name}: ...")
        if plot:
            res.plot(path=plot)
            out.wrote(plot, "Campbell diagram")
        out.json(res.to_dict())            # only if --json was given
        return out.done()                  # prints the files written

``add_json_argument`` and ``add_plot_argument`` give the options their common form.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from rotor_twin.errors import UserError

#: File types the figures can be saved as (matplotlib's formats without extra packages).
FIGURE_SUFFIXES = (".png", ".svg", ".pdf", ".jpg", ".jpeg")


def add_json_argument(p: argparse.ArgumentParser, what: str = "the results") -> None:
    """``--json [FILE]``: write ``what`` as JSON to FILE; ``-`` or no value: stdout."""
    p.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                   help=f"write {what} as JSON to FILE ('-' or no FILE: stdout, the "
                        "summary then goes to stderr)")


def add_plot_argument(p: argparse.ArgumentParser, what: str, flag: str = "--plot") -> None:
    """``--plot FILE.png``: a figure file (its folder must exist)."""
    p.add_argument(flag, default=None, metavar="FILE.png",
                   help=f"write {what} to FILE (.png, .svg or .pdf; the folder must exist)")


def user_path(path: str | os.PathLike) -> Path:
    """Absolute path of ``path`` as the user typed it (relative to the working folder)."""
    return Path(os.path.abspath(os.path.expanduser(os.fspath(path))))


def check_output_file(path: str | os.PathLike, flag: str, kind: str = "file") -> Path:
    """The absolute path of an output file, refused with one line (:class:`UserError`)
    when it cannot be written: its folder missing or not a folder or not writable, the
    path itself a folder, or (``kind="figure"``) a suffix no figure format has."""
    p = user_path(path)
    shown = os.fspath(path)
    if os.fspath(path) == "" or p.name == "":
        raise UserError(f"{flag}: give a file name")
    if kind == "figure" and p.suffix.lower() not in FIGURE_SUFFIXES:
        raise UserError(f"{flag} {shown}: a figure file must end in "
                        + ", ".join(FIGURE_SUFFIXES[:3]) + f" (got {p.suffix or 'no suffix'!r})")
    if p.is_dir():
        raise UserError(f"{flag} {shown}: is a folder; give a file name")
    parent = p.parent
    if not parent.exists():
        raise UserError(f"{flag} {shown}: folder {parent} does not exist "
                        "(create it first, or write somewhere else)")
    if not parent.is_dir():
        raise UserError(f"{flag} {shown}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise UserError(f"{flag} {shown}: cannot write in {parent} (permission denied)")
    return p


def check_output_folder(path: str | os.PathLike, flag: str) -> Path:
    """The absolute path of an output folder the user named: it may exist (its files of
    the same names are replaced) or is created with its parents by
    :func:`make_output_folder`. Refused with one line when that cannot work."""
    p = user_path(path)
    shown = os.fspath(path)
    if p.exists() and not p.is_dir():
        raise UserError(f"{flag} {shown}: exists and is not a folder")
    base = p
    while not base.exists():
        base = base.parent
    if not base.is_dir():
        raise UserError(f"{flag} {shown}: {base} is not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise UserError(f"{flag} {shown}: cannot write in {base} (permission denied)")
    return p


def make_output_folder(path: Path) -> Path:
    """Create a folder :func:`check_output_folder` accepted (and its missing parents)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot create folder {path}: {exc.strerror}") from None
    return path


def write_json_file(obj: Any, path: Path) -> None:
    """Write JSON atomically (temporary file in the same folder, then rename): an
    existing file is either the old or the new one, never half written."""
    text = to_json(obj) + "\n"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def to_json(obj: Any) -> str:
    """JSON text of results (NumPy arrays and scalars allowed; NaN/inf become null)."""
    return json.dumps(_clean(obj), indent=2, default=_json_default, allow_nan=False)


def _clean(o: Any) -> Any:
    if isinstance(o, float) or isinstance(o, np.floating):
        return float(o) if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, np.ndarray):
        return _clean(o.tolist())
    return o


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return _clean(o.tolist())
    if isinstance(o, (np.integer,)):
        return o.item()
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


class VerbOutput:
    """Summary, files written, JSON and warnings of one verb (see the module docstring).

    ``json_target``: the ``--json`` value (None: no JSON; ``"-"``: stdout). The summary
    goes to stdout, or to stderr when the JSON goes to stdout.
    """

    def __init__(self, verb: str, json_target: str | None = None, *,
                 stdout: TextIO | None = None, stderr: TextIO | None = None):
        self.verb = verb
        self._stdout = stdout
        self._stderr = stderr
        self.json_to_stdout = json_target == "-"
        self.json_path = (check_output_file(json_target, "--json")
                          if json_target not in (None, "-") else None)
        self.files: list[tuple[Path, str]] = []
        self._warned: set[str] = set()

    # streams are looked up late so that pytest's capsys and redirections see them
    @property
    def summary_stream(self) -> TextIO:
        err = self._stderr or sys.stderr
        return err if self.json_to_stdout else (self._stdout or sys.stdout)

    @property
    def err(self) -> TextIO:
        return self._stderr or sys.stderr

    # ------------------------------------------------------------------ paths
    def file(self, path: str | None, flag: str, kind: str = "file") -> Path | None:
        """An output file the user asked for (checked now), or None if not asked."""
        return None if path is None else check_output_file(path, flag, kind)

    def folder(self, path: str, flag: str) -> Path:
        """An output folder the user asked for (checked now; created by :meth:`make`)."""
        return check_output_folder(path, flag)

    # ---------------------------------------------------------------- summary
    def say(self, text: str = "") -> None:
        """One or more summary lines."""
        print(text, file=self.summary_stream, flush=True)

    def note(self, text: str) -> None:
        """A remark beside the results (stderr), e.g. which default was taken."""
        print(f"rotor-twin {self.verb}: note: {text}", file=self.err, flush=True)

    def warn(self, text: str) -> None:
        """A warning, printed once per distinct text (stderr)."""
        text = " ".join(str(text).split())
        if text in self._warned:
            return
        self._warned.add(text)
        print(f"rotor-twin {self.verb}: warning: {text}", file=self.err, flush=True)

    @contextlib.contextmanager
    def warnings_in_words(self, *categories: type[Warning]) -> Iterator[None]:
        """Collect Python warnings raised inside (default: every category) and print each
        distinct message once as a warning line instead of Python's two-line format."""
        cats = categories or (Warning,)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                yield
            finally:
                for w in caught:
                    if issubclass(w.category, cats):
                        self.warn(str(w.message))
                    else:  # not ours to reword: hand it on
                        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)

    def progress(self, text: str) -> None:
        """A progress line (stderr)."""
        print(f"rotor-twin {self.verb}: {text}", file=self.err, flush=True)

    # ------------------------------------------------------------------ files
    def wrote(self, path: str | os.PathLike, what: str) -> None:
        """Record a file (or folder) written, for the closing ``wrote:`` block."""
        self.files.append((user_path(path), what))

    def json(self, obj: Any, *, always: bool = False) -> None:
        """The machine output: to the ``--json`` file or stdout if one was asked for
        (``always``: to stdout even without ``--json``; for verbs whose output is JSON)."""
        if self.json_path is not None:
            write_json_file(obj, self.json_path)
            self.wrote(self.json_path, "results (JSON)")
        elif self.json_to_stdout or always:
            print(to_json(obj), file=self._stdout or sys.stdout, flush=True)

    def done(self, status: int = 0) -> int:
        """Print the ``wrote:`` block (full paths) and return the exit status."""
        if self.files:
            width = max(len(str(p)) for p, _ in self.files)
            self.say("wrote:")
            for p, what in self.files:
                self.say(f"  {str(p):{width}s}  {what}")
        return status
