"""Hostile rotor files: limits (alias bombs, deep nesting, huge counts, DOF budget), the
YAML reader (duplicate keys, numbers as users write them), unreadable files, and each
traceback site of issue 17 answered as one RotorFileError naming the file and the entry.

Every case is bounded in time by the project's pytest timeout; the limits make each take
well under a second.
"""

from __future__ import annotations

import copy
import warnings
from pathlib import Path

import pytest
import yaml
from rotor_twin.errors import RotorFileError
from rotor_twin.io.rotor_file import load_model, load_rotor_file, parse_rotor_text
from rotor_twin.io.yaml_reader import load_yaml, parse_parameter
from rotor_twin.model.plausibility import UnusualValueWarning

CONFIG = Path(__file__).resolve().parents[2] / "config"
BASE = (CONFIG / "two_span.yaml").read_text()
BASE_DATA = yaml.safe_load(BASE)


def _text(data) -> str:
    return yaml.safe_dump(data, sort_keys=False)


def _mutated(fn) -> str:
    data = copy.deepcopy(BASE_DATA)
    fn(data)
    return _text(data)


def _refused(text: str, *words: str) -> str:
    with pytest.raises(RotorFileError) as ei:
        parse_rotor_text(text, "case.yaml")
    msg = str(ei.value)
    assert msg.startswith("case.yaml: ") and "\n" not in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


# ----------------------------------------------------------------------------- limits
@pytest.mark.parametrize("levels", [9, 12])
@pytest.mark.parametrize("where", ["description", "name"])
def test_alias_bomb_refused_before_it_expands(levels, where):
    lines = ["x_a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    lines += [f"x_a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, levels)]
    text = "\n".join(lines) + "\n" + BASE.replace(
        "description: Two-span", f"{where}: *a{levels - 1}\nx_description: Two-span", 1)
    msg = _refused(text, "YAML values after expanding aliases", "alias bomb")
    assert "ROTOR_TWIN_MAX_YAML_VALUES" in msg


def test_a_few_aliases_are_fine():
    text = BASE.replace("bearings:\n", "x_base: &stiff {kxx: 1.5e8, kyy: 1.5e8}\nbearings:\n")
    text = text.replace("{name: left_drive_end, node: 2, kxx: 1.5e8, kyy: 1.5e8}",
                        "{name: left_drive_end, node: 2, <<: *stiff}")
    with pytest.raises(RotorFileError, match="unknown key 'x_base'"):
        parse_rotor_text(text, "case.yaml")  # the anchor and merge key are read; x_ is not


def test_recursive_alias_refused():
    _refused("name: &a [*a]\n", "recursive")


@pytest.mark.parametrize("depth,flow", [(40, True), (1000, True), (100_000, True),
                                        (40, False), (300, False)])
def test_deep_nesting_refused(depth, flow):
    inner = ("[" * depth + "]" * depth) if flow else \
        "".join(f"\n{'  ' * (i + 1)}- " for i in range(depth)) + "x"
    _refused(BASE.replace("description: Two-span", f"description: {inner}", 1),
             "nested more than 32 levels deep")


_ENTRY = {"bearings": "{{name: b{i}, node: 2, kxx: 1.0e6, kyy: 1.0e6}}",
          "probes": "{{name: p{i}, node: 2}}", "unbalances": "{{node: 2, mr_kg_m: 1.0e-6}}",
          "disks": "{{node: 2, mass_kg: 1.0}}"}


def _with_entries(what: str, n: int) -> str:
    """The two-span file with ``n`` entries under ``what`` (written as text: fast)."""
    data = copy.deepcopy(BASE_DATA)
    data.pop(what, None)
    body = "\n".join("  - " + _ENTRY[what].format(i=i) for i in range(n))
    return _text(data) + f"{what}:\n{body}\n"


@pytest.mark.parametrize("what,limit", [("bearings", 500), ("probes", 256),
                                         ("unbalances", 2000), ("disks", 2000)])
def test_huge_counts_refused_naming_the_limit(what, limit):
    n = limit + 1
    msg = _refused(_with_entries(what, n), f"case.yaml: {what}:",
                   f"{n}, more than the limit of {limit}", f"ROTOR_TWIN_MAX_{what.upper()}={n}")
    assert len(msg) < 400


@pytest.mark.parametrize("what", ["bearings", "probes", "unbalances"])
def test_200000_entries_refused_by_the_file_size(what):
    _refused(_with_entries(what, 200_000), "input file size", "ROTOR_TWIN_MAX_FILE_BYTES")


def test_huge_fault_count_refused():
    data = copy.deepcopy(BASE_DATA)
    data.pop("faults")
    body = "\n".join(f"  f{i}: {{kind: rub, node: 24, clearance_m: 1.0e-4, "
                     f"contact_stiffness_n_per_m: 1.0e8}}" for i in range(2000))
    _refused(_text(data) + f"faults:\n{body}\n", "faults", "more than the limit of 64")


def test_limit_raised_by_environment(monkeypatch):
    text = _with_entries("probes", 300)
    _refused(text, "ROTOR_TWIN_MAX_PROBES=300")
    monkeypatch.setenv("ROTOR_TWIN_MAX_PROBES", "300")
    assert len(parse_rotor_text(text, "case.yaml").probes) == 300
    monkeypatch.setenv("ROTOR_TWIN_MAX_PROBES", "lots")
    with pytest.raises(Exception, match="ROTOR_TWIN_MAX_PROBES='lots': expected a whole"):
        parse_rotor_text(text, "case.yaml")


@pytest.mark.parametrize("sub", [600, 20_000, 10 ** 6])
def test_subdivide_beyond_the_element_limit(sub):
    def f(d):
        d["shafts"][0]["segments"][0]["subdivide"] = sub
    _refused(_mutated(f), "subdivide", "shaft elements", "more than the limit of 500")


def test_subdivide_of_30_digits():
    def f(d):
        d["shafts"][0]["segments"][0]["subdivide"] = 10 ** 30
    _refused(_mutated(f), "subdivide: an integer of 31 digits is out of range")


def test_dof_budget(monkeypatch):
    monkeypatch.setenv("ROTOR_TWIN_MAX_ELEMENTS", "100000")

    def f(d):
        for s in d["shafts"][0]["segments"]:
            s["subdivide"] = 20
    _refused(_mutated(f), "degrees of freedom", "more than the limit of 600",
             "ROTOR_TWIN_MAX_DOF=2324")


def test_too_many_segments():
    def f(d):
        d["shafts"][0]["segments"] = [{"length_m": 0.01, "od_m": 0.1}] * 2000
    _refused(_mutated(f), "shafts[0].segments", "more than the limit of 500")


def test_file_size_limit(tmp_path):
    p = tmp_path / "big.yaml"
    p.write_text(BASE.replace("description: Two-span", "description: " + "y" * 3_000_000))
    with pytest.raises(RotorFileError, match=r"input file size \(bytes\): 300\d+, more than "
                       r"the limit of 1048576.*ROTOR_TWIN_MAX_FILE_BYTES"):
        load_rotor_file(p)


# ------------------------------------------------------------------------ YAML reader
def test_duplicate_key_refused_with_both_lines():
    text = BASE.replace("speed:\n  max_rad_s: 1000.0",
                        "speed:\n  max_rad_s: 1000.0\n  max_rad_s: 1.0")
    line1 = text.splitlines().index("  max_rad_s: 1000.0") + 1
    msg = _refused(text, f"duplicate key 'max_rad_s' at lines {line1} and {line1 + 1}")
    assert f"line {line1 + 1}" in msg


def test_duplicate_top_level_key():
    _refused(BASE + "\nspeed:\n  max_rad_s: 1.0\n", "duplicate key 'speed'")


@pytest.mark.parametrize("text,value", [("1e9", 1e9), ("1.0e-4", 1e-4), (".5", 0.5),
                                        ("2.", 2.0), ("-3", -3), ("+1", 1), ("10", 10),
                                        ("2.0E11", 2e11)])
def test_numbers_as_users_write_them(text, value):
    v = load_yaml(f"x: {text}\n")["x"]
    assert v == value and type(v) is type(value)
    assert parse_parameter(text) == value


@pytest.mark.parametrize("text,hint", [("0x10", "hexadecimal"), ("0o17", "octal"),
                                       ("010", "leading zero"), ("1_000", "separators"),
                                       ("1:30", "base-60"), ("1,5", "decimal comma")])
def test_surprises_are_text_and_refused_with_a_reason(text, hint):
    assert load_yaml(f"x: {text}\n")["x"] == text  # YAML 1.1 makes numbers of these
    with pytest.raises(ValueError, match=hint):
        parse_parameter(text)
    msg = _refused(BASE.replace("clearance_m: 8.0e-5", f"clearance_m: {text}"),
                   "faults.rub.clearance_m", "expected a number", hint)
    assert "1e-4" in msg or hint != "hexadecimal"


def test_yes_no_are_not_booleans():
    assert load_yaml("a: yes\nb: off\nc: true\n") == {"a": "yes", "b": "off", "c": True}


def test_long_values_cut_in_messages():
    msg = _refused(BASE.replace("name: two_span", "name: [" + "x" * 5000 + "]", 1),
                   "name: expected a name")
    assert len(msg) < 300
    msg = _refused(BASE.replace("kxx: 1.5e8", "kxx: " + "x" * 5000, 1), "bearings[0].kxx",
                   "(5002 characters)")
    assert len(msg) < 300
    with pytest.raises(ValueError) as ei:
        parse_parameter("9" * 5000)
    assert len(str(ei.value)) < 200


@pytest.mark.parametrize("raw,words", [
    ("!!python/object:os.system 'x'", ("could not determine a constructor",)),
    ("!!int '" + "9" * 5000 + "'", ("5000 digits", "out of range")),
    ("!!float 'abc'", ("not a decimal number",)),
    ("!!int '0x'", ("not a decimal integer",)),
    ("!!binary aGVsbG8=", ("youngs_modulus_pa", "expected a number")),
    ("!!timestamp 2001-12-14", ("youngs_modulus_pa", "expected a number")),
    ("!!float '1e400'", ("youngs_modulus_pa", "must be finite")),
])
def test_yaml_tags_and_constructors(raw, words):
    _refused(BASE.replace("2.0e11", raw, 1), *words)


# ---------------------------------------------------------------------- unreadable files
@pytest.mark.parametrize("data,words", [
    (bytes(range(256)) * 20, ("is a binary file",)),
    (BASE.encode()[:500] + b"\xff" + BASE.encode()[500:], ("is not UTF-8 text (byte 0xff",)),
    (BASE.encode("utf-16"), ("UTF-16",)),
    (b"", ("is empty",)),
    (b"# only a comment\n", ("holds no YAML document",)),
    (b"[]\n", ("top level",)),
    # cut off inside a flow mapping (a cut at a line end can leave a valid, shorter,
    # free-free rotor): some clear line
    (BASE.encode()[:BASE.index("od_m: 0.235") + 4], ()),
    (BASE.replace("name:", "name:\x07", 1).encode(), ("control character",)),
])
def test_unreadable_files_are_one_clear_line(tmp_path, data, words):
    p = tmp_path / "case.yaml"
    p.write_bytes(data)
    with pytest.raises(RotorFileError) as ei:
        load_rotor_file(p)
    msg = str(ei.value)
    assert msg.startswith(f"{p}: ") and "\n" not in msg, msg
    for w in words:
        assert w in msg, msg


def test_bom_is_accepted(tmp_path):
    p = tmp_path / "bom.yaml"
    p.write_bytes(b"\xef\xbb\xbf" + BASE.encode())
    assert load_rotor_file(p).name == "two_span"


def test_folder_and_missing_file(tmp_path):
    with pytest.raises(RotorFileError, match="is a folder"):
        load_rotor_file(tmp_path)
    with pytest.raises(RotorFileError, match="does not exist"):
        load_rotor_file(tmp_path / "nope.yaml")


# -------------------------------------------------- issue 17's traceback sites, one each
def _material(key, value):
    def f(d):
        d["materials"]["steel"][key] = value
    return f


@pytest.mark.parametrize("case,words", [
    # OverflowError in the number parsing: a 400-digit integer
    ("E = 10**400", ("youngs_modulus_pa", "out of range")),
    # ZeroDivisionError / OverflowError in the element formulas: subnormal and 1e308
    ("E subnormal", ("youngs_modulus_pa", "not a possible Young's modulus")),
    ("E 1e308", ("youngs_modulus_pa", "not a possible Young's modulus", "2e+12")),
    ("density subnormal", ("density_kg_m3", "not a possible density")),
    ("od 1e308", ("od_m", "not a possible shaft diameter")),
    ("length 5e-324", ("length_m", "not a possible segment length")),
    # TypeError in parse_rotor_dict: a list where a name is expected
    ("material list", ("material", "unknown material")),
    ("rotor list", ("rotor",)),
    # ValueError of asarray_chkfinite / LinAlg: a bearing stiffness of 1e308
    ("k 1e308", ("kxx", "not a possible bearing stiffness")),
    # MemoryError: subdivide 20000
    ("subdivide 20000", ("subdivide", "more than the limit")),
])
def test_issue17_traceback_sites(case, words):
    mutate = {
        "E = 10**400": _material("youngs_modulus_pa", 10 ** 400),
        "E subnormal": _material("youngs_modulus_pa", 5e-324),
        "E 1e308": _material("youngs_modulus_pa", 1e308),
        "density subnormal": _material("density_kg_m3", 5e-324),
        "od 1e308": lambda d: d["shafts"][0]["segments"][3].update(od_m=1e308),
        "length 5e-324": lambda d: d["shafts"][0]["segments"][3].update(length_m=5e-324),
        "material list": lambda d: d["shafts"][0].update(material=["steel"]),
        "rotor list": lambda d: d["shafts"][0].update(rotor=["main"]),
        "k 1e308": lambda d: d["bearings"][0].update(kxx=1e308, kyy=1e308),
        "subdivide 20000": lambda d: d["shafts"][0]["segments"][0].update(subdivide=20000),
    }[case]
    text = _mutated(mutate)
    if case == "E = 10**400":
        text = text.replace("200000000000.0", "1" + "0" * 400)
    _refused(text, *words)


def test_inner_diameter_at_or_above_outer():
    def f(d):
        d["shafts"][0]["segments"][2]["id_m"] = d["shafts"][0]["segments"][2]["od_m"]
    _refused(_mutated(f), "shafts[0].segments[2]")

    def g(d):
        d["shafts"][0]["segments"][2]["id_m"] = 0.21 * (1 - 1e-9)
    _refused(_mutated(g), "id_m", "not a possible shaft")


# -------------------------------------------------------------------------- plausibility
def test_absurd_values_refused_with_range():
    msg = _refused(_mutated(_material("youngs_modulus_pa", 2e15)),
                   "materials.steel.youngs_modulus_pa", "possible: 10000 to 2e+12 Pa")
    assert "diamond" in msg
    _refused(_mutated(lambda d: d["bearings"][1].update(kxx=1e14)), "bearings[1].kxx",
             "1e+13")
    _refused(_mutated(lambda d: d["unbalances"][0].update(mr_kg_m=1e4)),
             "unbalances[0].mr_kg_m", "outside the rotor")


def test_unusual_values_warned_and_accepted():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        desc = parse_rotor_text(_mutated(_material("youngs_modulus_pa", 2e7)), "case.yaml")
    assert desc.materials["steel"].youngs_modulus_pa == 2e7
    notes = [str(w.message) for w in caught if issubclass(w.category, UnusualValueWarning)]
    assert any("materials.steel.youngs_modulus_pa" in n and "unusual" in n for n in notes)


def test_paper_cases_load_without_warnings():
    for name in ("two_span", "dual_rotor"):
        with warnings.catch_warnings():
            warnings.simplefilter("error", UnusualValueWarning)
            model = load_model(CONFIG / f"{name}.yaml")
        assert model.n_dof > 0
