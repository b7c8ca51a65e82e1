"""Hostile variants of the paper's rotor files, and a judge of what the CLI made of them.

``variant(seed)`` returns ``(family, bytes)``: the two-span or the dual-rotor file with one
to three mutations, chosen by the seed, of the kinds users and attackers produce: type
swaps, missing and extra keys, negative / zero / NaN / inf / huge / subnormal values,
numbers written as hex or with separators, inner diameters at or above the outer ones,
missing nodes, YAML tags, alias bombs, deep nesting, huge counts, duplicate keys,
truncated text, binary garbage and non-UTF-8 bytes.

``judge(rc, stdout, stderr)`` classifies one ``rotor-twin modes FILE --json`` run:
``error`` (exit 2, one line naming the problem), ``accepted`` (exit 0 with finite,
positive frequencies), ``nonsense`` (exit 0 with an empty or non-finite answer, or a
numerical warning), ``traceback`` (anything else). The suite's fuzz test and
``scripts/fuzz_rotor_files.py`` both use them.
"""

from __future__ import annotations

import copy
import json
import math
import random
import re
from pathlib import Path
from typing import Any

import yaml

CONFIG = Path(__file__).resolve().parents[2] / "config"
BASES = {name: (CONFIG / f"{name}.yaml").read_text() for name in ("two_span", "dual_rotor")}
BASE_DATA = {name: yaml.safe_load(text) for name, text in BASES.items()}

SPECIAL_NUMBERS: list[Any] = [
    0, 0.0, -1, -1.0, -0.0, 1, 1e-300, 5e-324, 2.2e-308, 1e308, 1.7976931348623157e308,
    1e30, -1e30, 10 ** 400, -(10 ** 400), 1e-9, 1e9, 1e15, 1e-15, 12345678901234567890,
]
SPECIAL_TEXTS = [
    ".nan", ".inf", "-.inf", "0x10", "1_000", "1e9", "1.0e-4", "010", "0o17", "0b101",
    "1:30", "1,5", "yes", "no", "~", "null", "''", "'1e9'", "[]", "{}", "[1, 2]",
    "!!binary aGVsbG8=", "!!python/object:os.system 'x'", "!!set {a, b}",
    "!!timestamp 2001-12-14", "!!float 'abc'", "!!int '" + "9" * 5000 + "'",
    "!!float '1e400'", "'" + "x" * 5000 + "'", "2024-01-01", ".5", "5.", "+1", "._",
    "0b_", "!!int '0x'", "&a [*a]",
]


# ----------------------------------------------------------------------- structure
def _paths(obj: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += _paths(v, prefix + (i,))
    return out


def _get(obj: Any, path: tuple) -> Any:
    for p in path:
        obj = obj[p]
    return obj


def _set(obj: Any, path: tuple, value: Any) -> None:
    _get(obj, path[:-1])[path[-1]] = value


def _leaf_paths(data: Any) -> list[tuple]:
    return [p for p in _paths(data) if p and not isinstance(_get(data, p), (dict, list))]


_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml: 100x faster on huge counts


def _dump(data: Any) -> str:
    return yaml.dump(data, Dumper=_DUMPER, sort_keys=False, width=10_000)


class _Raw(str):
    """A value written into the YAML text as is (tags, special forms)."""


def _dump_with_raw(data: Any) -> str:
    """Dump, then put raw YAML text where a placeholder stands."""
    raws: dict[str, str] = {}

    def swap(obj: Any) -> Any:
        if isinstance(obj, _Raw):
            key = f"RAWVALUE{len(raws)}X"
            raws[key] = str(obj)
            return key
        if isinstance(obj, dict):
            return {k: swap(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return [swap(v) for v in obj]
        return obj

    text = _dump(swap(data))
    for key, raw in raws.items():
        text = text.replace(key, raw)
    return text


def _number_text(v: Any) -> Any:
    if isinstance(v, float) and math.isnan(v):
        return _Raw(".nan")
    if isinstance(v, float) and math.isinf(v):
        return _Raw(".inf" if v > 0 else "-.inf")
    if isinstance(v, int) and abs(v) > 10 ** 18:
        return _Raw(str(v))
    if isinstance(v, float):
        return _Raw(repr(v))
    return v


# ----------------------------------------------------------------------- mutations
def m_type_swap(rng: random.Random, data: Any) -> None:
    p = rng.choice(_paths(data)[1:])
    _set(data, p, rng.choice(["text", [], {}, [1, 2], {"a": 1}, True, None, 3, 2.5,
                              ["a", "b"], "", _Raw("[[[]]]")]))


def m_delete_key(rng: random.Random, data: Any) -> None:
    maps = [p for p in _paths(data) if isinstance(_get(data, p), dict) and _get(data, p)]
    p = rng.choice(maps)
    d = _get(data, p)
    del d[rng.choice(list(d))]


def m_extra_key(rng: random.Random, data: Any) -> None:
    maps = [p for p in _paths(data) if isinstance(_get(data, p), dict)]
    d = _get(data, rng.choice(maps))
    d[rng.choice(["extra", "lenght_m", "od", 7, "kxx", "node", "speed", "x" * 300])] = \
        rng.choice([1, "a", None, [1], 1e9])


def m_special_number(rng: random.Random, data: Any) -> None:
    leaves = [p for p in _leaf_paths(data)
              if isinstance(_get(data, p), (int, float)) and not isinstance(_get(data, p), bool)]
    p = rng.choice(leaves)
    _set(data, p, _number_text(rng.choice(SPECIAL_NUMBERS)))


def m_special_text(rng: random.Random, data: Any) -> None:
    p = rng.choice(_leaf_paths(data))
    _set(data, p, _Raw(rng.choice(SPECIAL_TEXTS)))


def m_scale(rng: random.Random, data: Any) -> None:
    """A slip of units: one number times 1e±3, 1e±6, 1e±9 (often legal, often unusual)."""
    leaves = [p for p in _leaf_paths(data)
              if isinstance(_get(data, p), (int, float)) and not isinstance(_get(data, p), bool)]
    p = rng.choice(leaves)
    _set(data, p, _get(data, p) * 10.0 ** rng.choice([-9, -6, -3, 3, 6, 9]))


def m_inner_diameter(rng: random.Random, data: Any) -> None:
    shaft = rng.choice(data["shafts"])
    seg = rng.choice(shaft["segments"])
    seg["id_m"] = seg["od_m"] * rng.choice([1.0, 1.5, 0.99999999, 0.9999, 1 - 1e-15])


def m_missing_node(rng: random.Random, data: Any) -> None:
    lists = [k for k in ("bearings", "probes", "unbalances") if data.get(k)]
    entry = rng.choice(data[rng.choice(lists)])
    entry["node"] = rng.choice([0, -1, 99, 10 ** 7, 10 ** 30, 15.5])


def m_subdivide(rng: random.Random, data: Any) -> None:
    seg = rng.choice(rng.choice(data["shafts"])["segments"])
    seg["subdivide"] = _number_text(rng.choice([0, 2, 20, 200, 2000, 20000, 10 ** 6, 10 ** 30,
                                                1e30, 3.5]))


def m_many(rng: random.Random, data: Any) -> None:
    """Huge counts: segments, bearings, probes, unbalances, disks, faults."""
    what = rng.choice(["segments", "bearings", "probes", "unbalances", "disks", "faults"])
    n = rng.choice([600, 2000])  # 20000 and 200000: text_variant "huge_count" (fast)
    if what == "segments":
        data["shafts"][0]["segments"] = [{"length_m": 0.01, "od_m": 0.1}] * n
    elif what == "bearings":
        data["bearings"] = [{"name": f"b{i}", "node": 2, "kxx": 1e6, "kyy": 1e6}
                            for i in range(n)]
    elif what == "probes":
        data["probes"] = [{"name": f"p{i}", "node": 2} for i in range(n)]
    elif what == "unbalances":
        data["unbalances"] = [{"node": 2, "mr_kg_m": 1e-6}] * n
    elif what == "disks":
        data["disks"] = [{"node": 2, "mass_kg": 1.0}] * n
    else:
        data["faults"] = {f"f{i}": {"kind": "rub", "node": 2, "clearance_m": 1e-4,
                                    "contact_stiffness_n_per_m": 1e8} for i in range(n)}


def m_stiff(rng: random.Random, data: Any) -> None:
    """Extreme but in-range combinations: stiff supports on a soft shaft, and so on."""
    b = rng.choice(data["bearings"])
    b["kxx"] = b["kyy"] = rng.choice([1e-3, 1.0, 1e12, 1e13, 1e14, 1e308])
    if rng.random() < 0.5:
        for m in data["materials"].values():
            m["youngs_modulus_pa"] = rng.choice([1e4, 1e6, 2e12])
    if rng.random() < 0.3:
        data.setdefault("damping", {})["beta0"] = rng.choice([0.5, 1.0, 10.0])


def m_disk(rng: random.Random, data: Any) -> None:
    node = rng.choice(data["probes"])["node"]
    data.setdefault("disks", []).append({
        "node": node, "mass_kg": rng.choice([1e-9, 1.0, 100.0, 1e9]),
        "polar_kg_m2": rng.choice([0.0, 1.0, 1e6]),
        "diametral_kg_m2": rng.choice([0.0, 0.1, 1.0, 1e6])})


MUTATIONS = [m_type_swap, m_delete_key, m_extra_key, m_special_number, m_special_text,
             m_scale, m_inner_diameter, m_missing_node, m_subdivide, m_many, m_stiff, m_disk]


# ----------------------------------------------------------------------- text level
def alias_bomb(levels: int, where: str = "description") -> str:
    lines = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, levels):
        refs = ", ".join([f"*a{i - 1}"] * 10)
        lines.append(f"a{i}: &a{i} [{refs}]")
    body = "\n".join("x_" + ln for ln in lines)
    text = BASES["two_span"]
    return f"{body}\n{text}".replace("description: Two-span", f"{where}: *a{levels - 1}\n"
                                     "x_description: Two-span", 1)


def deep_nesting(depth: int, flow: bool = True) -> str:
    if flow:
        inner = "[" * depth + "]" * depth
    else:
        inner = "".join(f"\n{'  ' * (i + 1)}- " for i in range(depth)) + "x"
    return BASES["two_span"].replace("description: Two-span",
                                     f"description: {inner}\nx_description: Two-span", 1)


def text_variant(rng: random.Random, base: str) -> tuple[str, bytes]:
    kind = rng.choice(["truncate", "dup_line", "drop_line", "garbage", "non_utf8", "utf16",
                       "bomb", "deep", "nul", "control", "empty", "tabs", "bom", "huge_line",
                       "huge_count"])
    if kind == "truncate":
        return kind, base.encode()[: rng.randrange(1, len(base))]
    lines = base.splitlines(keepends=True)
    if kind == "dup_line":
        i = rng.randrange(len(lines))
        return kind, "".join(lines[:i + 1] + [lines[i]] + lines[i + 1:]).encode()
    if kind == "drop_line":
        i = rng.randrange(len(lines))
        return kind, "".join(lines[:i] + lines[i + 1:]).encode()
    if kind == "garbage":
        return kind, bytes(rng.randrange(256) for _ in range(rng.choice([1, 100, 5000])))
    if kind == "non_utf8":
        b = bytearray(base.encode())
        b[rng.randrange(len(b))] = rng.choice([0xFF, 0xC3, 0x80, 0xFE])
        return kind, bytes(b)
    if kind == "utf16":
        return kind, base.encode("utf-16")
    if kind == "bomb":
        return kind, alias_bomb(rng.choice([5, 9, 12]), rng.choice(["description", "name"])
                                ).encode()
    if kind == "deep":
        depth = rng.choice([40, 300, 1000, 100000])
        return kind, deep_nesting(depth, depth > 300 or rng.random() < 0.7).encode()
    if kind == "nul":
        i = rng.randrange(len(base))
        return kind, (base[:i] + "\x00" + base[i:]).encode()
    if kind == "control":
        i = rng.randrange(len(base))
        return kind, (base[:i] + rng.choice("\x01\x07\x1b\x7f") + base[i:]).encode()
    if kind == "empty":
        return kind, rng.choice([b"", b"\n\n", b"# only a comment\n", b"---\n", b"~\n",
                                 b"[]\n", b"just text\n"])
    if kind == "tabs":
        return kind, base.replace("  ", "\t", 3).encode()
    if kind == "huge_count":  # 20000 or 200000 entries, written as text (a dump would take minutes)
        what = rng.choice(["bearings", "probes", "unbalances", "disks"])
        entry = {"bearings": "{{name: b{i}, node: 2, kxx: 1.0e6, kyy: 1.0e6}}",
                 "probes": "{{name: p{i}, node: 2}}", "unbalances": "{{node: 2, mr_kg_m: 1e-6}}",
                 "disks": "{{node: 2, mass_kg: 1.0}}"}[what]
        n = rng.choice([20_000, 200_000])
        body = "\n".join("  - " + entry.format(i=i) for i in range(n))
        return kind, (base + f"\nx_{what}:\n{body}\n").replace(
            f"\n{what}:", f"\nx_old_{what}:", 1).replace(f"\nx_{what}:", f"\n{what}:", 1
                                                          ).encode()
    if kind == "bom":
        return kind, b"\xef\xbb\xbf" + base.encode()
    return kind, base.replace("description: Two-span",
                              "description: " + "y" * 3_000_000, 1).encode()


def variant(seed: int) -> tuple[str, bytes]:
    """(family, file bytes) of variant number ``seed`` (deterministic)."""
    rng = random.Random(seed)
    name = rng.choice(list(BASES))
    if rng.random() < 0.2:
        return text_variant(rng, BASES[name])
    data = copy.deepcopy(BASE_DATA[name])
    families = []
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        m = rng.choice(MUTATIONS)
        try:
            m(rng, data)
        except (IndexError, KeyError, TypeError, ValueError, AttributeError):
            continue  # an earlier mutation removed what this one needs
        families.append(m.__name__[2:])
    return "+".join(families) or "none", _dump_with_raw(data).encode()


# ----------------------------------------------------------------------- judging
def judge(rc: int | None, stdout: str, stderr: str) -> tuple[str, str]:
    """(verdict, detail) of one ``modes --json`` run; ``rc`` None: an exception escaped."""
    err_lines = [ln for ln in stderr.splitlines() if ln.strip()]
    if rc is None or "Traceback" in stderr:
        return "traceback", stderr[-400:]
    if rc == 2:
        errors = [ln for ln in err_lines if ": error: " in ln]
        other = [ln for ln in err_lines if ": error: " not in ln and ": warning: " not in ln]
        if len(errors) == 1 and not other and len(errors[0]) < 1200:
            return "error", errors[0]
        return "traceback", "exit 2 without exactly one error line: " + stderr[-400:]
    if rc != 0:
        return "traceback", f"exit {rc}: {stderr[-400:]}"
    # the verb's human summary goes to stderr when the JSON takes stdout; what must not be
    # there is numerical noise: a Python warning (RuntimeWarning, ComplexWarning, ...)
    noise = [ln for ln in err_lines
             if ": warning: " not in ln and re.search(r"\b[A-Za-z]*Warning\b", ln)]
    if noise:
        return "nonsense", "numerical noise on stderr: " + noise[0][:300]
    try:
        out = json.loads(stdout)
    except ValueError:
        return "nonsense", "stdout is not JSON: " + stdout[:200]
    modes = out.get("modes") if isinstance(out, dict) else None
    if not modes:
        return "nonsense", "no modes"
    for m in modes:
        for k, v in m.items():
            if isinstance(v, float) and not math.isfinite(v):
                return "nonsense", f"{k} = {v}"
        if not m["frequency_rad_s"] > 1e-6:
            return "nonsense", f"frequency {m['frequency_rad_s']} rad/s"
    return "accepted", f"{len(modes)} modes, first {modes[0]['frequency_rad_s']:.4g} rad/s"
