"""Seeded fuzz of the rotor-file loader and the CLI (issue 17): every hostile variant gets a
clean one-line error (exit 2) or a valid answer, within a time bound; never a traceback,
a hang, or an answer with no or non-finite frequencies.

CI-sized: a few hundred cases, seeded (hypothesis derandomized, no example database), so
a failure names its seed and reruns the same. The larger run is
``scripts/fuzz_rotor_files.py --cases 5000`` (same variants, same judge).
"""

from __future__ import annotations

import copy
import math
import sys
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cli_runner import run_cli  # noqa: E402
from rotor_twin.errors import RotorFileError  # noqa: E402
from rotor_twin.io.rotor_file import parse_rotor_dict, parse_rotor_text  # noqa: E402
from rotor_variants import BASE_DATA, judge, variant  # noqa: E402

CASE_BOUND_S = 20.0  # wall seconds per case on a busy 2-core machine (typ. 0.05-1 s)
SETTINGS = dict(derandomize=True, database=None, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@settings(max_examples=200, **SETTINGS)
@given(seed=st.integers(min_value=0, max_value=2**31 - 1))
def test_cli_modes_on_hostile_variants(seed, tmp_path_factory):
    family, data = variant(seed)
    path = tmp_path_factory.mktemp("v") / "variant.yaml"
    path.write_bytes(data)
    run = run_cli(["modes", str(path), "--json"], CASE_BOUND_S)
    assert not run.hung, f"seed {seed} [{family}]: no answer within {CASE_BOUND_S:g} s"
    verdict, detail = judge(run.rc, run.stdout, run.stderr)
    assert verdict in ("error", "accepted"), f"seed {seed} [{family}] {verdict}: {detail}"


# ---------------------------------------------------- structures the YAML reader makes
_LEAVES = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(10 ** 40), max_value=10 ** 40),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=30),
    st.sampled_from([0, 1, -1, 5e-324, 1e308, 1e-300, "0x10", "1e9", "", "steel", "main"]),
)
_VALUES = st.recursive(_LEAVES, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=8)


def _paths(obj, prefix=()):
    yield prefix
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) \
        if isinstance(obj, list) else ()
    for k, v in items:
        yield from _paths(v, prefix + (k,))


@settings(max_examples=300, **SETTINGS)
@given(base=st.sampled_from(sorted(BASE_DATA)), picks=st.lists(
    st.tuples(st.integers(min_value=0), _VALUES), min_size=1, max_size=3))
def test_loader_on_replaced_entries(base, picks):
    """Any entry of a paper case replaced by any YAML value: a RotorFileError naming the
    source, or a description whose model assembles."""
    data = copy.deepcopy(BASE_DATA[base])
    for index, value in picks:
        paths = [p for p in _paths(data) if p]
        path = paths[index % len(paths)]
        target = data
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            desc = parse_rotor_dict(data, "fuzz.yaml")
    except RotorFileError as exc:
        assert str(exc).startswith("fuzz.yaml: ") and "\n" not in str(exc)
        return
    from rotor_twin.model.assembly import build_model

    try:
        model = build_model(desc)
    except RotorFileError:
        return
    assert model.n_dof > 0 and all(math.isfinite(v) for v in model.M.diagonal())


@settings(max_examples=300, **SETTINGS)
@given(text=st.text(max_size=400))
def test_loader_on_arbitrary_text(text):
    """Any text at all: a RotorFileError (one line), never another exception."""
    with pytest.raises(RotorFileError) as ei:
        parse_rotor_text(text, "text.yaml")
    assert "\n" not in str(ei.value) and len(str(ei.value)) < 1200
