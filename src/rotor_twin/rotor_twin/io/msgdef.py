"""Message definitions for MCAP schemas, built the way rosbag2 builds them.

rosbag2 stores, per topic type, the "full text" of the definition: the type's own
``.msg`` file followed by every (transitive) dependency, each introduced by a line of
80 ``=`` and ``MSG: <type as spelled in the field>``. Readers without ROS (Foxglove,
``mcap_ros2``, rosbags) decode messages from that text alone, so it has to be complete
and in the same layout. The files are read from ``<prefix>/share/<pkg>/msg/`` over the
prefixes in ``AMENT_PREFIX_PATH`` plus ``sys.prefix`` (the PyPI ROS wheels install
there but do not set ``AMENT_PREFIX_PATH``). No rclpy is needed.

Type names read from a bag (or the graph) are data: :func:`message_class` imports a
generated module only for an allow-listed package (:data:`TRUSTED_PACKAGES`) or, for live
graph types, one registered as a ROS interface in the ament index.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from rotor_twin.errors import UserError

__all__ = [
    "DELIMITER",
    "MessageDefinition",
    "MessageDefinitionError",
    "TRUSTED_PACKAGES",
    "UntrustedTypeError",
    "full_text",
    "message_class",
    "message_definition",
    "registered_interface",
    "search_prefixes",
    "split_type_name",
    "trusted_packages",
    "type_hash",
]

#: Line that separates the definitions in a full text (80 ``=``).
DELIMITER = "=" * 80 + "\n"

_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_IDL_INCLUDE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_PRIMITIVES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8",
        "int16", "uint16", "int32", "uint32", "int64", "uint64", "string",
    }
)
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_RE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
_MAX_DEPTH = 50


class MessageDefinitionError(UserError, LookupError):
    """A type's definition or hash could not be found or parsed."""


@dataclass(frozen=True)
class MessageDefinition:
    """A schema as stored in MCAP: ``encoding`` is ``ros2msg`` or ``ros2idl``."""

    type_name: str
    encoding: str
    text: str


def search_prefixes() -> list[Path]:
    """Install prefixes searched for ``share/<pkg>``: AMENT_PREFIX_PATH entries, then sys.prefix."""
    prefixes: list[Path] = []
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry and Path(entry) not in prefixes:
            prefixes.append(Path(entry))
    if Path(sys.prefix) not in prefixes:
        prefixes.append(Path(sys.prefix))
    return prefixes


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/msg/Name`` or ``pkg/Name`` into ``(pkg, "msg", Name)``."""
    match = _TYPE_RE.match(type_name)
    if match is None:
        raise MessageDefinitionError(
            f"type name {type_name!r} is not of the form 'pkg/msg/Name' or 'pkg/Name'"
        )
    pkg, namespace, name = match.groups()
    return pkg, namespace or "msg", name


class UntrustedTypeError(MessageDefinitionError):
    """A type name from a bag or the graph names a package this process does not import."""


#: Interface packages whose generated Python modules may be imported to decode or publish
#: a type named in a bag: this project's and the standard ROS 2 message packages. A type
#: name read from a file is data; importing the module it names would run that module's
#: code (``this/msg/Zen`` prints the Zen of Python). Extend with
#: ``ROTOR_TWIN_TRUSTED_MSG_PACKAGES`` (comma-separated package names).
TRUSTED_PACKAGES = frozenset({
    "rotor_twin_msgs",
    "action_msgs", "actionlib_msgs", "builtin_interfaces", "diagnostic_msgs",
    "geometry_msgs", "lifecycle_msgs", "nav_msgs", "rcl_interfaces", "rmw_dds_common",
    "rosgraph_msgs", "sensor_msgs", "service_msgs", "shape_msgs", "statistics_msgs",
    "std_msgs", "std_srvs", "stereo_msgs", "tf2_msgs", "trajectory_msgs",
    "type_description_interfaces", "unique_identifier_msgs", "visualization_msgs",
})
TRUSTED_PACKAGES_ENV = "ROTOR_TWIN_TRUSTED_MSG_PACKAGES"
_NAMESPACES = ("msg", "srv", "action")


def trusted_packages() -> frozenset[str]:
    """:data:`TRUSTED_PACKAGES` plus the packages named in ``ROTOR_TWIN_TRUSTED_MSG_PACKAGES``."""
    extra = re.split(r"[,\s]+", os.environ.get(TRUSTED_PACKAGES_ENV, "").strip())
    return TRUSTED_PACKAGES | {e for e in extra if re.fullmatch(_NAME, e)}


def registered_interface(type_name: str) -> bool:
    """True if an install prefix's ament index registers ``type_name`` as a ROS interface.

    The rosidl build of an interface package writes
    ``share/ament_index/resource_index/rosidl_interfaces/<pkg>`` (lines like
    ``msg/Name.msg``); a Python module that merely has the package's name has no such entry.
    Reads files only, imports nothing."""
    pkg, namespace, name = split_type_name(type_name)
    base = name if namespace == "msg" else name.split("_", 1)[0]  # Foo_Request -> Foo
    wanted = {f"{namespace}/{base}.{ext}" for ext in (namespace, "idl")}
    for prefix in search_prefixes():
        index = prefix / "share" / "ament_index" / "resource_index" / "rosidl_interfaces" / pkg
        try:
            entries = index.read_text(encoding="utf-8").split()
        except OSError:
            continue
        if wanted & set(entries):
            return True
    return False


def message_class(type_name: str, *, allow_registered: bool = False) -> type:
    """The generated Python class of ``pkg/msg/Name`` (e.g. to create a publisher).

    Imports ``pkg.msg`` only for a package in :func:`trusted_packages` or, with
    ``allow_registered`` (types seen on the live graph, e.g. by the recorder), for a type
    that :func:`registered_interface` finds in the ament index. Anything else raises
    :class:`UntrustedTypeError` without importing. Raises ImportError, AttributeError or
    MessageDefinitionError when the type's package is not importable here or has no such
    type."""
    pkg, namespace, name = split_type_name(type_name)
    if namespace not in _NAMESPACES:
        raise UntrustedTypeError(f"{type_name!r}: not a msg/srv/action type name")
    if pkg not in trusted_packages() and not (allow_registered
                                              and registered_interface(type_name)):
        raise UntrustedTypeError(
            f"{type_name!r}: package {pkg!r} is not among the interface packages this twin "
            f"imports (add it to {TRUSTED_PACKAGES_ENV} to trust it)")
    cls = getattr(importlib.import_module(f"{pkg}.{namespace}"), name)
    if not (isinstance(cls, type) and hasattr(cls, "__import_type_support__")):
        raise MessageDefinitionError(f"{type_name!r}: {pkg}.{namespace}.{name} is not a "
                                     "generated ROS interface class")
    return cls


def _find_file(type_name: str, extension: str) -> Path | None:
    pkg, namespace, name = split_type_name(type_name)
    for prefix in search_prefixes():
        candidate = prefix / "share" / pkg / namespace / f"{name}{extension}"
        if candidate.is_file():
            return candidate
    return None


def _not_found(type_name: str, what: str) -> MessageDefinitionError:
    pkg, namespace, name = split_type_name(type_name)
    searched = ", ".join(str(p / "share" / pkg / namespace) for p in search_prefixes())
    return MessageDefinitionError(
        f"no {what} for {type_name!r} ({name}); searched: {searched}. "
        "Add the install prefix of package "
        f"{pkg!r} to AMENT_PREFIX_PATH."
    )


def _dependencies(text: str, extension: str, pkg: str) -> list[str]:
    deps: set[str] = set()
    if extension == ".msg":
        for match in _MSG_FIELD_TYPE.finditer(text):
            field_type = match.group(1)
            if field_type in _PRIMITIVES:
                continue
            deps.add(field_type if "/" in field_type else f"{pkg}/{field_type}")
    else:
        deps.update(m.group(1) for m in _IDL_INCLUDE.finditer(text))
    # rosbag2 iterates a std::set: byte-wise lexicographic order.
    return sorted(deps)


def _build(root: str, extension: str, label: str) -> str:
    seen: set[str] = set()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise MessageDefinitionError(f"recursion too deep resolving {root!r}")
        path = _find_file(type_name, extension)
        if path is None:
            raise _not_found(type_name, f"{extension} file")
        text = path.read_text(encoding="utf-8")
        result = text
        for dep in _dependencies(text, extension, split_type_name(type_name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += "\n" + DELIMITER + f"{label}: {dep}\n" + append(dep, depth - 1)
        return result

    return append(root, _MAX_DEPTH)


@lru_cache(maxsize=256)
def _message_definition_cached(type_name: str, prefixes: tuple[str, ...]) -> MessageDefinition:
    del prefixes  # part of the cache key only
    split_type_name(type_name)
    if _find_file(type_name, ".msg") is not None:
        return MessageDefinition(type_name, "ros2msg", _build(type_name, ".msg", "MSG"))
    if _find_file(type_name, ".idl") is not None:
        text = DELIMITER + f"IDL: {type_name}\n" + _build(type_name, ".idl", "IDL")
        return MessageDefinition(type_name, "ros2idl", text)
    raise _not_found(type_name, "message definition (.msg or .idl)")


def message_definition(type_name: str) -> MessageDefinition:
    """Full definition of ``type_name`` as rosbag2 writes it (``.msg``, else ``.idl`` fallback).

    Raises :class:`MessageDefinitionError` naming the type and the searched prefixes when a
    file (the root or any dependency) is missing.
    """
    key = tuple(str(p) for p in search_prefixes())
    return _message_definition_cached(type_name, key)


def full_text(type_name: str) -> str:
    """The ``ros2msg`` full text of ``type_name`` (root, then dependencies with separators)."""
    return message_definition(type_name).text


def type_hash(type_name: str) -> str:
    """RIHS01 type hash of ``type_name`` from ``share/<pkg>/msg/<Name>.json`` (REP-2011)."""
    pkg, namespace, name = split_type_name(type_name)
    path = _find_file(type_name, ".json")
    if path is None:
        raise _not_found(type_name, "type description (.json)")
    wanted = f"{pkg}/{namespace}/{name}"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        for entry in data["type_hashes"]:
            if entry["type_name"] == wanted:
                return str(entry["hash_string"])
    except (ValueError, KeyError, TypeError) as exc:
        raise MessageDefinitionError(f"cannot parse type hash of {type_name!r} in {path}") from exc
    raise MessageDefinitionError(f"{path} has no type hash for {wanted!r}")
