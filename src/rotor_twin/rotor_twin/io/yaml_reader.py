"""YAML and text values read the way a user writes them, in bounded time.

- Scalars follow the YAML 1.2 core schema: ``1e9``, ``1.0e-4``, ``.5`` and ``2.`` are floats,
  ``10`` and ``-3`` integers, ``true``/``false`` booleans, ``null``/``~`` nothing. Everything
  else is text: ``0x10``, ``0o17``, ``010``, ``1_000``, ``1:30``, ``yes``, ``2024-01-01``
  (YAML 1.1 readers make numbers, booleans and dates of these); the number checks then say
  what is wrong with them (:func:`number_problem`). Merge keys (``<<: *base``) work.
- A duplicate key is refused with both line numbers (YAML readers keep the last one).
- Bounded: the nesting depth, the alias uses and the number of values after expanding
  aliases (an alias bomb is refused before it expands), see :mod:`rotor_twin.io.limits`;
  integers of more than 30 digits are refused.
- :func:`read_text` reads a text file with a size cap and says what is wrong with binary,
  non-UTF-8, empty files, folders and pipes. :func:`parse_parameter` reads one parameter
  value given as text (services, scenarios); :func:`clip` shortens an echo of user input.
"""

from __future__ import annotations

import fcntl
import math
import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer
from yaml.constructor import ConstructorError, SafeConstructor
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, ScalarNode, SequenceNode
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import BaseResolver
from yaml.scanner import Scanner

from rotor_twin.errors import UserError
from rotor_twin.io.limits import limit, over_limit

MAX_INT_DIGITS = 30  # an integer a user writes has a few digits; 10**4300 stalls int()
MAX_VALUE_CHARS = 100  # one parameter value (a number or a name)
ECHO_CHARS = 60  # how much of a user's input a message repeats

_INT = re.compile(r"[-+]?(?:0|[1-9][0-9]*)")
_FLOAT = re.compile(r"[-+]?(?:\.[0-9]+|(?:0|[1-9][0-9]*)(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?")
_INF = re.compile(r"[-+]?\.(?:inf|Inf|INF)")
_NAN = re.compile(r"\.(?:nan|NaN|NAN)")
_MERGE = "tag:yaml.org,2002:merge"


class CoreResolver(BaseResolver):
    """YAML 1.2 core schema (decimal numbers only) plus merge keys."""


CoreResolver.add_implicit_resolver("tag:yaml.org,2002:bool",
                                   re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                                   list("tTfF"))
CoreResolver.add_implicit_resolver("tag:yaml.org,2002:null",
                                   re.compile(r"^(?:~|null|Null|NULL|)$"), ["~", "n", "N", ""])
CoreResolver.add_implicit_resolver("tag:yaml.org,2002:int", re.compile(rf"^{_INT.pattern}$"),
                                   list("-+0123456789"))
CoreResolver.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(rf"^(?:{_FLOAT.pattern}|{_INF.pattern}|{_NAN.pattern})$"),
    list("-+0123456789."))
CoreResolver.add_implicit_resolver(_MERGE, re.compile(r"^(?:<<)$"), ["<"])


class _LimitedComposer(Composer):
    """Composer that counts nesting depth, alias uses and the values aliases expand to."""

    def _start_limits(self) -> None:
        self._depth = 0
        self._aliases = 0
        self._total = 0  # values composed so far, aliases expanded: refused as soon as over
        self._max_depth = limit("yaml_depth")
        self._max_values = limit("yaml_values")
        self._max_aliases = limit("yaml_aliases")

    def _count(self, n: int, mark: Any) -> None:
        self._total += n
        if self._total > self._max_values:
            raise _refusal(over_limit("yaml_values", self._total) + " (or more)", mark)

    # --- composing: depth, aliases and expanded size, counted as the file is read ----
    def compose_node(self, parent: Any, index: Any) -> Any:
        mark = self.peek_event().start_mark
        if self.check_event(AliasEvent):
            anchor = self.peek_event().anchor
            node = super().compose_node(parent, index)  # the anchored node itself
            if not hasattr(node, "_values"):
                raise _refusal(f"alias *{anchor} refers to the node that contains it (a "
                               "recursive structure)", mark)
            self._aliases += 1
            if self._aliases > self._max_aliases:
                raise _refusal(over_limit("yaml_aliases", self._aliases), mark)
            self._count(node._values, mark)
            return node
        self._count(1, mark)
        self._depth += 1
        if self._depth > self._max_depth:
            raise _refusal(f"nested more than {self._max_depth} levels deep (a rotor file "
                           "needs 6)", mark)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        if isinstance(node, SequenceNode):
            n = 1 + sum(child._values for child in node.value)
        elif isinstance(node, MappingNode):
            n = 1 + sum(k._values + v._values for k, v in node.value)
        else:
            n = 1
        if n > self._max_values:
            raise _refusal(over_limit("yaml_values", n), mark)
        node._values = n
        return node


class _StrictConstructor(SafeConstructor):
    """SafeConstructor that refuses duplicate keys and numbers that do not fit."""

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, MappingNode):
            seen: dict[Any, int] = {}
            for key_node, value_node in node.value:
                if key_node.tag == _MERGE or not isinstance(key_node, ScalarNode):
                    continue
                key = self.construct_object(key_node)
                digits = len(str(value_node.value).strip().lstrip("+-")) if (
                    isinstance(value_node, ScalarNode)
                    and value_node.tag == "tag:yaml.org,2002:int") else 0
                if digits > MAX_INT_DIGITS:  # named by its key: the user finds it
                    raise _refusal(f"{clip(str(key))}: an integer of {digits} digits is out "
                                   f"of range (at most {MAX_INT_DIGITS})",
                                   value_node.start_mark)
                line = key_node.start_mark.line + 1
                if key in seen:
                    raise _refusal(f"duplicate key {clip(str(key))!r} at lines {seen[key]} "
                                   f"and {line} (each key may appear once)",
                                   key_node.start_mark)
                seen[key] = line
        return super().construct_mapping(node, deep)

    def construct_yaml_int(self, node: Any) -> int:
        text = str(node.value).strip()
        digits = len(text.lstrip("+-"))
        if digits > MAX_INT_DIGITS:
            raise _refusal(f"an integer of {digits} digits is out of range (at most "
                           f"{MAX_INT_DIGITS})", node.start_mark)
        try:
            return int(text)
        except ValueError:
            raise _refusal(f"{clip(text)!r} is not a decimal integer", node.start_mark) \
                from None

    def construct_yaml_float(self, node: Any) -> float:
        text = str(node.value).strip()
        low = text.lower()
        if low in (".inf", "+.inf"):
            return math.inf
        if low == "-.inf":
            return -math.inf
        if low == ".nan":
            return math.nan
        try:
            return float(text)
        except ValueError:
            raise _refusal(f"{clip(text)!r} is not a decimal number", node.start_mark) \
                from None


_StrictConstructor.add_constructor("tag:yaml.org,2002:int", _StrictConstructor.construct_yaml_int)
_StrictConstructor.add_constructor("tag:yaml.org,2002:float",
                                   _StrictConstructor.construct_yaml_float)

if getattr(yaml, "__with_libyaml__", False):  # libyaml's parser makes the events, 6x faster
    from yaml._yaml import CParser

    class SafeYamlLoader(_LimitedComposer, CParser, _StrictConstructor, CoreResolver):
        """The reader: libyaml's parser, this module's composer, constructor, resolver."""

        def __init__(self, stream: str):
            CParser.__init__(self, stream)
            _LimitedComposer.__init__(self)
            _StrictConstructor.__init__(self)
            CoreResolver.__init__(self)
            self._start_limits()
else:  # pragma: no cover - PyYAML built without libyaml
    class SafeYamlLoader(Reader, Scanner, Parser, _LimitedComposer, _StrictConstructor,
                         CoreResolver):
        """The reader: PyYAML's parser, this module's composer, constructor, resolver."""

        def __init__(self, stream: str):
            Reader.__init__(self, stream)
            Scanner.__init__(self)
            Parser.__init__(self)
            _LimitedComposer.__init__(self)
            _StrictConstructor.__init__(self)
            CoreResolver.__init__(self)
            self._start_limits()


def _refusal(problem: str, mark: Any = None) -> yaml.MarkedYAMLError:
    """A refusal of this reader (a limit, a duplicate key, a number out of range), told
    apart from YAML syntax errors by :func:`describe_yaml_error`."""
    exc = ConstructorError(None, None, problem, mark)
    exc.ours = True
    return exc


def load_yaml(text: str) -> Any:
    """Parse YAML text (one document) with :class:`SafeYamlLoader`.

    Raises ``yaml.YAMLError`` (see :func:`describe_yaml_error`) for anything wrong with it.
    """
    loader = SafeYamlLoader(text)
    try:
        return loader.get_single_data()
    except yaml.YAMLError:
        raise
    except (ValueError, TypeError, OverflowError, UnicodeError) as exc:  # a constructor's
        raise _refusal(f"cannot read a value: {clip(str(exc))}") from None
    except RecursionError:
        raise _refusal("nested too deeply") from None
    finally:
        loader.dispose()


def describe_yaml_error(exc: yaml.YAMLError) -> tuple[str, str]:
    """(where, problem) of a YAML error: ``("line 3, column 5", "duplicate key ...")``.

    The YAML syntax errors read "not valid YAML: ..."; the refusals of this reader (limits,
    duplicate keys, numbers out of range) say what they are."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "file"
    if isinstance(exc, yaml.reader.ReaderError):
        return "file", (f"contains a control character (#x{exc.character:04x}) where text "
                        "is expected")
    problem = clip(getattr(exc, "problem", None) or str(exc), 400)
    if getattr(exc, "ours", False):
        return where, problem
    context = getattr(exc, "context", None)
    if context:
        problem = f"{problem} ({context})"
    return where, f"not valid YAML: {problem}"


# --- text files -----------------------------------------------------------------------
class TextFileError(UserError):
    """A text file that cannot be read as text; ``problem`` says why (no file name)."""

    def __init__(self, path: str, problem: str):
        self.path, self.problem = path, problem
        super().__init__(f"{path}: {problem}")


def read_text(path: str | Path, *, what: str = "file") -> str:
    """The text of a UTF-8 file, at most ``limit('file_bytes')`` bytes.

    Refused with a :class:`TextFileError` saying why: missing, a folder, unreadable,
    too large, empty, binary, not UTF-8. A named pipe is read (``<(command)``) without
    waiting for a writer that never comes.
    """
    p = str(path)
    cap = limit("file_bytes")
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise TextFileError(p, f"{what} does not exist") from None
    except OSError as exc:
        raise TextFileError(p, f"{what} cannot be read ({exc.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise TextFileError(p, f"is a folder, not a {what}")
    if stat.S_ISREG(st.st_mode) and st.st_size > cap:
        raise TextFileError(p, over_limit("file_bytes", st.st_size))
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise TextFileError(p, f"{what} cannot be read ({exc.strerror})") from None
    try:
        flags = fcntl.fcntl(fd, fcntl.F_GETFL)
        fcntl.fcntl(fd, fcntl.F_SETFL, flags & ~os.O_NONBLOCK)  # pipes: wait for data
        chunks, size = [], 0
        while size <= cap:
            chunk = os.read(fd, min(1 << 20, cap + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise TextFileError(p, f"{what} cannot be read ({exc.strerror})") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > cap:
        raise TextFileError(p, over_limit("file_bytes", len(data)) + " (or more)")
    return decode_text(data, p, what)


def decode_text(data: bytes, path: str, what: str = "file") -> str:
    """UTF-8 text of ``data`` (a BOM is dropped), or a :class:`TextFileError` saying why."""
    if not data.strip():
        raise TextFileError(path, f"{what} is empty")
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise TextFileError(path, f"{what} is UTF-16 text; save it as UTF-8")
    if b"\x00" in data[:8192]:
        raise TextFileError(path, f"is a binary file, not a {what} (YAML text)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise TextFileError(path, f"is not UTF-8 text (byte 0x{data[exc.start]:02x} at line "
                            f"{line}, column {col}); save it as UTF-8") from None


# --- one value given as text ---------------------------------------------------------
def clip(text: str, n: int = ECHO_CHARS) -> str:
    """``text`` cut to ``n`` characters, saying how long it was when cut."""
    text = str(text)
    if len(text) <= n:
        return text
    return f"{text[:n]}... ({len(text)} characters)"


_SURPRISES = (
    (re.compile(r"[-+]?0[xX][0-9a-fA-F_]*"), "hexadecimal is not accepted; write the "
     "number in decimal (e.g. 16, 1e-4)"),
    (re.compile(r"[-+]?0[oO][0-7_]*"), "octal is not accepted; write the number in decimal"),
    (re.compile(r"[-+]?0[bB][01_]*"), "binary is not accepted; write the number in decimal"),
    (re.compile(r"[-+]?0[0-9_]+"), "a leading zero is ambiguous (YAML 1.1 reads 010 as "
     "octal 8); write it without the zero"),
    (re.compile(r"[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?(?:[eE][-+]?[0-9_]+)?"), "digit separators "
     "('_') are not accepted; write 1000000 or 1e6"),
    (re.compile(r"[-+]?[0-9]+(?::[0-5]?[0-9])+(?:\.[0-9]*)?"), "base-60 (1:30) numbers are "
     "not accepted; write the value in decimal"),
    (re.compile(r"[-+]?[0-9]+,[0-9]+"), "a decimal comma is not accepted; write 1.5, "
     "not 1,5"),
    (re.compile(r"[-+]?(?:nan|inf|infinity)", re.I), "not a finite number"),
    (re.compile(r"(?:yes|no|on|off|y|n)", re.I), "write true or false"),
)


def number_problem(value: Any) -> str:
    """Why ``value`` (a string the YAML reader left as text) is not a number ('' if it
    does not look like one at all)."""
    if not isinstance(value, str):
        return ""
    s = value.strip()
    for pattern, problem in _SURPRISES:
        if pattern.fullmatch(s):
            return problem
    return ""


def parse_parameter(text: str) -> bool | int | float | str | None:
    """A parameter value given as text (a service request, a scenario step): a decimal
    number (``1e9``, ``1.0e-4``, ``-3``), ``true``/``false``, ``null``, or a name.

    ``nan`` and ``inf`` are read as numbers (the value's check then refuses them); hex,
    octal, leading zeros, digit separators, structures and values longer than
    :data:`MAX_VALUE_CHARS` are refused with a ``ValueError`` saying why.
    """
    s = str(text).strip()
    if not s:
        raise ValueError("empty parameter value")
    if len(s) > MAX_VALUE_CHARS:
        raise ValueError(f"parameter value {clip(s)!r} is too long (at most "
                         f"{MAX_VALUE_CHARS} characters)")
    low = s.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("null", "~"):
        return None
    if _INT.fullmatch(s) and len(s.lstrip("+-")) <= MAX_INT_DIGITS:
        return int(s)
    if _FLOAT.fullmatch(s):
        v = float(s)
        if not math.isfinite(v):
            raise ValueError(f"parameter value {s!r} is beyond the range of a number "
                             "(1.8e308)")
        return v
    if re.fullmatch(r"[-+]?(?:nan|\.nan)", low):
        return math.nan
    if re.fullmatch(r"[-+]?\.?(?:inf|infinity)", low):
        return -math.inf if low.startswith("-") else math.inf
    problem = number_problem(s)
    if problem and problem != "write true or false":
        raise ValueError(f"parameter value {s!r}: {problem}")
    if s[0] in "[{&*!|>'\"%@`#" or any(c in s for c in "\n\r\t,{}[]"):
        raise ValueError(f"parameter value {s!r} must be one number, true/false or a name")
    if not s.isprintable():
        raise ValueError(f"parameter value {s!r} contains control characters")
    return s
