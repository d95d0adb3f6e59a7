"""Property-based: every reader of user files gives a clear error or a result, nothing else.

Random bytes, random YAML-ish text (anchors, aliases, brackets, tags, known
keys), random nested structures (keys of every type) and random CSV-ish text
go to the scenario, parameter, sweep, fault, identification-data and CSV
reference readers in this process; a few adversarial files (alias bombs, deep
nesting, binary, keys that are not strings, duplicates) go to the command line
in a subprocess each, with a time limit and a resident-memory limit
(``reader_helpers.run_cli``). Fixed seeds (``derandomize``), no deadline, and
example counts that keep each suite well under a minute.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reader_helpers import DATA_READERS, YAML_READERS, alias_bomb, call_reader, run_cli

from servogantry.realtime.faults import Fault
from servogantry.simulation.scenario import Scenario
from servogantry.sweeps.spec import TOP_KEYS

FUZZ = settings(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def _read_all(readers: dict, data: bytes, suffix: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"input{suffix}"
        path.write_bytes(data)
        for reader in readers.values():
            call_reader(reader, path)  # a clear error or a result; else the test fails


# --- random bytes ------------------------------------------------------------------------------


@settings(FUZZ, max_examples=60)
@given(st.binary(max_size=600))
def test_yaml_readers_on_random_bytes(data):
    _read_all(YAML_READERS, data, ".yaml")


@settings(FUZZ, max_examples=40)
@given(st.binary(max_size=600))
def test_data_readers_on_random_bytes(data):
    _read_all(DATA_READERS, data, ".csv")


# --- random YAML-ish text ----------------------------------------------------------------------

_KEYS = sorted({*Scenario.model_fields, *TOP_KEYS, *Fault.model_fields, "faults", "M", "model"})
_PIECES = [
    "[", "]", "{", "}", ": ", ":", ", ", "- ", "\n", "\n  ", "\n    ", "&a ", "*a", "&b ", "*b",
    "<<: ", "? ", "!!str ", "!!int ", "!!binary ", "!!set ", "!!timestamp ", "!!python/tuple ",
    "'", '"', "# c\n", "1", "-2.5", "1e3", "1e999", "0x1f", "~", "null", ".inf", ".nan", "yes",
    "|\n  ", ">\n  ", "---\n", "...\n", "%YAML 1.1\n", "\t", "é", "\\u0000", "lugre", "sine",
    "pid", "stale", "[pid]", "kind: stale", "kind: [sine]", "{1: 2}", "x" * 50,
    "2001-12-14", "9" * 5000,
]  # fmt: skip
yaml_ish = st.lists(st.sampled_from(_PIECES + _KEYS), max_size=40).map("".join)


@settings(FUZZ, max_examples=400)
@given(yaml_ish)
def test_yaml_readers_on_yaml_ish_text(text):
    _read_all(YAML_READERS, text.encode("utf-8"), ".yaml")


# --- random nested structures ------------------------------------------------------------------

_scalars = (
    st.none() | st.booleans() | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12)
    | st.sampled_from(["sine", "lugre", "pid", "stale", "circle", "csv", "asmc", "uniform"])
)  # fmt: skip
_keys = st.sampled_from(_KEYS) | st.text(max_size=6) | st.integers(-3, 3) | st.booleans()
_values = st.recursive(
    _scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(_keys, inner, max_size=4),
    max_leaves=16,
)
documents = st.dictionaries(_keys, _values, max_size=6) | _values


@settings(FUZZ, max_examples=250)
@given(documents)
def test_yaml_readers_on_random_structures(doc):
    try:
        text = yaml.safe_dump(doc, allow_unicode=True)
    except (yaml.YAMLError, ValueError, OverflowError):
        return
    _read_all(YAML_READERS, text.encode("utf-8"), ".yaml")


# --- random CSV-ish text -----------------------------------------------------------------------

_cells = st.sampled_from(["0", "1e-4", "2e-4", "-1", "nan", "inf", "x", "", "1e308", "0.5",
                          '"', "#", "time", "position", "command", "t", "x"])  # fmt: skip
_rows = st.lists(st.lists(_cells, min_size=1, max_size=5).map(",".join), max_size=40)
csv_ish = st.tuples(
    st.sampled_from(["time,position,command", "t,x", "t,x,y", "time,position", "", '# {"a": 1}']),
    _rows,
).map(lambda hr: "\n".join([hr[0], *hr[1]]) + "\n")


@settings(FUZZ, max_examples=60)
@given(csv_ish)
def test_data_readers_on_csv_ish_text(text):
    _read_all(DATA_READERS, text.encode("utf-8"), ".csv")


# --- the command line, one subprocess per case -------------------------------------------------

adversarial = st.one_of(
    st.builds(lambda n, w, key: alias_bomb(n, w, key).encode(), st.integers(6, 12),
              st.integers(6, 12), st.sampled_from(["description", "axis", "faults", "fixed"])),
    st.integers(60, 20_000).map(lambda n: ("x: " + "[" * n + "]" * n + "\n").encode()),
    st.binary(min_size=1, max_size=300).map(lambda b: b"\xff" + b),
    st.sampled_from([b"1: 2\n", b"axis: {1: 2}\n", b"faults:\n  - {kind: stale, 1: 2}\n",
                     b"seed: 1\nseed: 2\n", b"? [a]\n: 1\n"]),
)  # fmt: skip
commands = st.sampled_from([
    ["show-scenario", "{f}"],
    ["run", "sine", "--params", "{f}", "--controllers", "pid"],
    ["sweep", "{f}", "--dry-run"],
    ["virtual-hw", "--port", "0", "--faults", "{f}", "--duration", "0.01"],
    ["identify", "plant", "data.csv", "--params", "{f}"],
])  # fmt: skip


@settings(FUZZ, max_examples=5)
@given(adversarial, commands)
def test_cli_on_adversarial_files(data, command):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "hostile.yaml"
        path.write_bytes(data)
        args = [a.replace("{f}", str(path)) for a in command]
        code, out, _peak = run_cli(args, cwd=Path(tmp))  # time and memory limits inside
    assert "Traceback" not in out, out[-3000:]
    assert code == 2, out[-3000:]
    assert "hostile.yaml" in out, out[-3000:]
