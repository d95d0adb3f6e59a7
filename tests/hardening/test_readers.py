"""Every user file goes through one safe reader (``servogantry.models.files``).

One case per hostile input the hardening issue lists: files that are not UTF-8,
paths that are not regular files, YAML alias bombs, deep nesting, keys that are
not strings, duplicate keys, and the values accepted silently before (no
controller, a scenario name that escapes ``runs/``, millimetres in dynamic
identification data, a non-loopback ``virtual-hw --host``). Each ends in the
project's clear error (``ParameterError``; on the command line exit code 2, a
message naming the file or key, no traceback).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from reader_helpers import DATA_READERS, YAML_READERS, alias_bomb, call_reader
from text import flat

from servogantry.cli.main import app
from servogantry.identification.data import DataError, validate_frame
from servogantry.models.base import ParameterError, Params, describe_value
from servogantry.models.files import (
    MAX_DEPTH,
    MAX_NODES,
    YAML_MAX_BYTES,
    check_utf8_file,
    read_yaml_mapping,
)
from servogantry.realtime.faults import FaultSchedule, parse_fault
from servogantry.simulation.scenario import Scenario, load_scenario, plain_name

ALL_READERS = {**YAML_READERS, **DATA_READERS}

# (file name, bytes, substring of the message)
BAD_BYTES = [
    pytest.param(
        "latin1.yaml",
        "# café\nduration: 1.0\n".encode("latin-1"),
        "line 1 (byte offset 5)",
        id="latin-1-comment",
    ),
    pytest.param("utf16.yaml", "duration: 1.0\n".encode("utf-16"), "UTF-16", id="utf-16"),
    pytest.param("garbage.yaml", bytes(range(256)) * 4, "not UTF-8", id="binary"),
    pytest.param("nul.yaml", b"duration: 1.0\n\0\0", "NUL", id="nul-bytes"),
]


@pytest.mark.parametrize("reader", sorted(YAML_READERS))
@pytest.mark.parametrize(("name", "data", "expected"), BAD_BYTES)
def test_yaml_readers_refuse_text_that_is_not_utf8(tmp_path, reader, name, data, expected):
    path = tmp_path / name
    path.write_bytes(data)
    result = call_reader(YAML_READERS[reader], path)
    assert result.startswith("error:") and expected in result and name in result


@pytest.mark.parametrize("reader", sorted(DATA_READERS))
@pytest.mark.parametrize(("name", "data", "expected"), BAD_BYTES)
def test_data_readers_refuse_text_that_is_not_utf8(tmp_path, reader, name, data, expected):
    path = tmp_path / Path(name).with_suffix(".csv")
    path.write_bytes(data)
    result = call_reader(DATA_READERS[reader], path)
    assert result.startswith("error:") and path.name in result


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbfduration: 2.0\n")
    assert load_scenario(path).duration == 2.0


def test_a_bad_byte_late_in_a_big_data_file_is_located(tmp_path):
    path = tmp_path / "late.csv"
    text = "time,position,command\n" + "0.0,0.0,0.0\n" * 200_000
    path.write_bytes(text.encode() + b"1.0,\xff,0\n")
    with pytest.raises(ParameterError, match=r"line 200002 \(byte offset"):
        check_utf8_file(path, "data file")


@pytest.mark.parametrize("reader", sorted(ALL_READERS))
@pytest.mark.parametrize("kind", ["directory", "dev-zero-link", "fifo", "missing"])
def test_readers_refuse_paths_that_are_not_regular_files(tmp_path, reader, kind):
    suffix = ".csv" if reader in DATA_READERS else ".yaml"
    path = tmp_path / f"thing{suffix}"
    if kind == "directory":
        path.mkdir()
    elif kind == "dev-zero-link":
        path.symlink_to("/dev/zero")
    elif kind == "fifo":
        os.mkfifo(path)  # opening it for reading would block forever
    result = call_reader(ALL_READERS[reader], path)
    assert result.startswith("error:") and "thing" in result
    words = {"directory": "directory", "dev-zero-link": "character device", "fifo": "FIFO",
             "missing": "o such file"}  # fmt: skip
    assert words[kind] in result


def test_a_yaml_file_over_the_size_limit_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "big.yaml"
    with path.open("wb") as fh:
        fh.truncate(YAML_MAX_BYTES + 1)  # sparse: no disk, and never parsed
    with pytest.raises(ParameterError, match="more than the limit of 1048576 bytes"):
        load_scenario(path)


@pytest.mark.parametrize("reader", sorted(YAML_READERS))
@pytest.mark.parametrize("key", ["description", "axis", "faults", "grid", "controllers"])
def test_alias_bombs_are_refused_quickly(tmp_path, reader, key):
    path = tmp_path / "bomb.yaml"
    path.write_text(alias_bomb(key=key))
    assert path.stat().st_size < 1000
    result = call_reader(YAML_READERS[reader], path)
    assert result.startswith("error:") and f"more than {MAX_NODES}" in result
    assert len(result) < 1000


def test_a_moderate_use_of_aliases_is_fine(tmp_path):
    path = tmp_path / "anchors.yaml"
    path.write_text(
        "axis: &stage {M: 1.5}\nnominal_axis: *stage\n"
        "friction: &f {model: lugre, Fc: 1.2}\nnominal_friction: {<<: *f, Fs: 2.0}\n"
    )
    sc = load_scenario(path)
    assert sc.nominal_axis.M == 1.5 and sc.nominal_friction.Fs == 2.0


def test_a_recursive_alias_is_refused(tmp_path):
    path = tmp_path / "loop.yaml"
    path.write_text("gains: &g {asmc: *g}\n")
    with pytest.raises(ParameterError, match="recursive"):
        load_scenario(path)


DEEP = [
    "[" * 500 + "]" * 500,
    "{a: " * 500 + "1" + "}" * 500,
    "".join(f"{' ' * i}- \n" for i in range(300)) + "  " * 300 + "1",  # block style
]


@pytest.mark.parametrize("reader", sorted(YAML_READERS))
@pytest.mark.parametrize("text", DEEP)
def test_deep_nesting_is_refused(tmp_path, reader, text):
    path = tmp_path / "deep.yaml"
    path.write_text(text + "\n")
    result = call_reader(YAML_READERS[reader], path)
    assert result.startswith("error:") and f"more than {MAX_DEPTH} levels" in result


def test_nesting_within_the_limit_is_parsed(tmp_path):
    path = tmp_path / "nested.yaml"
    path.write_text("x: " + "[" * (MAX_DEPTH - 2) + "1" + "]" * (MAX_DEPTH - 2) + "\n")
    assert read_yaml_mapping(path, "file")["x"]


# (YAML text, the key path the message must name)
NON_STRING_KEYS = [
    pytest.param("1: 2\n", "line 1, 1:", id="top-level-int"),
    pytest.param("axis: {1: 2}\n", "axis.1", id="nested-int"),
    pytest.param("axis:\n  M: 1.0\n  ~: 2\n", "axis.~", id="null-key"),
    pytest.param("friction: {model: lugre, 1.5: 2}\n", "friction.1.5", id="float-key"),
    pytest.param("? [a, b]\n: 1\n", "a list or mapping", id="sequence-key"),
    pytest.param("faults:\n  - {kind: stale, 1: 2}\n", "faults[0].1", id="fault-item"),
]


@pytest.mark.parametrize("reader", sorted(YAML_READERS))
@pytest.mark.parametrize(("text", "where"), NON_STRING_KEYS)
def test_keys_that_are_not_strings_are_refused_with_their_path(tmp_path, reader, text, where):
    path = tmp_path / "keys.yaml"
    path.write_text(text)
    result = call_reader(YAML_READERS[reader], path)
    assert result.startswith("error:") and where in result and "not a string" in result


def test_a_quoted_number_key_is_a_string(tmp_path):
    path = tmp_path / "quoted.yaml"
    path.write_text("'1': 2\n")
    assert read_yaml_mapping(path, "file") == {"1": 2}


@pytest.mark.parametrize("reader", sorted(YAML_READERS))
def test_duplicate_keys_are_refused_with_both_lines(tmp_path, reader):
    path = tmp_path / "dup.yaml"
    path.write_text("seed: 1\naxis:\n  M: 1.0\n  M: 2.0\n")
    result = call_reader(YAML_READERS[reader], path)
    assert "line 4: key 'M' given twice in axis (first at line 3)" in result


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("trajectory: {kind: [sine]}\n", "trajectory.kind = ['sine']"),
        ("controllers: [[pid]]\n", "controllers.0"),
        ("controllers: []\n", "at least one controller"),
        ("name: ../escaped_run\n", "name = '../escaped_run'"),
        ("name: /tmp/elsewhere\n", "plain name"),
        ("name: ..\n", "plain name"),
        ("name: .hidden\n", "plain name"),
        ("gains: {pid: {1: 2}}\n", "gains.pid"),
    ],
)
def test_scenario_values_accepted_silently_before_are_refused(tmp_path, text, expected):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError) as err:
        load_scenario(path)
    assert expected in flat(str(err.value))


def test_sweep_controllers_that_are_not_names_are_refused(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text("controllers: [[pid]]\n")
    with pytest.raises(ParameterError, match=r"controllers\[0\] = \['pid'\]: must be one of"):
        YAML_READERS["sweep"](path)


def test_a_scenario_name_from_the_file_name_is_made_plain(tmp_path):
    path = tmp_path / "my run..v2.yaml"
    path.write_text("duration: 1.0\n")
    assert load_scenario(path).name == "my_run_v2"
    assert plain_name("..") == "custom" and plain_name("a/b") == "a_b"
    assert Scenario(name="sine-2_b.x").name == "sine-2_b.x"


def test_python_api_mappings_with_non_string_keys_raise_parameter_errors():
    with pytest.raises(ParameterError, match="not a string"):
        Scenario(axis={1: 2})
    with pytest.raises(ParameterError, match="not a string"):
        Scenario(trajectory={"kind": "sine", 3: 4})
    with pytest.raises(ParameterError, match=r"faults\[0\]"):
        FaultSchedule(faults=[{"kind": "stale", 1: 2}])
    with pytest.raises(ParameterError, match="must be a string"):
        parse_fault(5)


def test_a_long_fault_text_is_refused_without_backtracking():
    with pytest.raises(ParameterError, match="expected KIND"):
        parse_fault("loss@" + "1" * 100_000 + "x")


# --- the bounded formatter -------------------------------------------------------------------


def test_describe_value_is_bounded_and_never_walks_a_whole_structure():
    huge = list(range(10**6))
    nested: list = []
    for _ in range(10_000):
        nested = [nested]
    loop: list = [1]
    loop.append(loop)
    for value in (huge, nested, loop, "x" * 10**7, {i: i for i in range(10**5)}, 10**5000):
        text = describe_value(value)
        assert len(text) <= 80
    assert describe_value([1, 2]) == "[1, 2]" and describe_value("ab") == "'ab'"
    assert describe_value({"a": (1.5, None)}) == "{'a': (1.5, None)}"


def test_validation_errors_render_inputs_bounded():
    class Tiny(Params):
        x: float = 1.0

    with pytest.raises(ParameterError) as err:
        Tiny(x=["y" * 10_000] * 10_000)
    assert len(str(err.value)) < 300
    with pytest.raises(ParameterError, match="not a string"):
        Tiny.from_dict({1: 2})


# --- identification data -----------------------------------------------------------------------


def _presliding_frame(scale: float) -> pd.DataFrame:
    t = np.arange(2000) * 1e-4
    return pd.DataFrame({
        "time": t, "position": scale * 2e-5 * np.sin(2 * np.pi * t),
        "command": 0.05 * np.sin(2 * np.pi * t),
    })  # fmt: skip


def test_dynamic_data_in_millimetres_is_refused():
    validate_frame(_presliding_frame(1.0), experiment="dynamic")
    with pytest.raises(DataError, match=r"more than 1 mm in a dynamic .* metres"):
        validate_frame(_presliding_frame(1000.0), experiment="dynamic")
    with pytest.raises(DataError, match="more than 1 mm"):
        validate_frame(_presliding_frame(1000.0), metadata={"experiment": "dynamic"})
    validate_frame(_presliding_frame(1000.0), experiment="plant")  # 40 mm: a plausible plant run


# --- command line ------------------------------------------------------------------------------


def _cli(runner, args):
    result = runner.invoke(app, args)
    output = flat(result.output)
    assert "Traceback" not in output, output
    return result.exit_code, output


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("1: 2\n", "line 1, 1: the key 1 is a number"),
        ("axis: {1: 2}\n", "axis.1"),
        ("[" * 500 + "]" * 500 + "\n", "levels deep"),
        (alias_bomb(), "expand to more than"),
        ("duration: 1.0\nduration: 2.0\n", "given twice"),
        ("trajectory: {kind: [sine]}\n", "trajectory.kind"),
        ("name: ../escaped_run\n", "plain name"),
    ],
)
def test_cli_scenario_files(runner, tmp_path, text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    code, out = _cli(runner, ["show-scenario", str(path)])
    assert code == 2 and expected in out


@pytest.mark.parametrize("kind", ["directory", "dev-zero-link", "latin-1"])
def test_cli_params_and_fault_files(runner, tmp_path, kind):
    path = tmp_path / "p.yaml"
    if kind == "directory":
        path.mkdir()
    elif kind == "dev-zero-link":
        path.symlink_to("/dev/zero")
    else:
        path.write_bytes("# \xe9\naxis: {M: 1.0}\n".encode("latin-1"))
    for args in (["run", "sine", "--params", str(path)], ["identify", "plant", str(path)],
                 ["virtual-hw", "--port", "0", "--faults", str(path)],
                 ["sweep", str(path), "--dry-run"]):  # fmt: skip
        code, out = _cli(runner, args)
        assert code == 2 and "p.yaml" in out, (args, out)


def test_cli_controllers_option_needs_a_controller(runner):
    for value in ("", " , "):
        code, out = _cli(runner, ["run", "sine", "--controllers", value])
        assert code == 2 and "--controllers: at least one controller" in out


def test_cli_identify_checks_the_params_file_before_the_fit(runner, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("axis: [1, 2]\n")
    data = tmp_path / "never-read.csv"  # the params error comes first
    code, out = _cli(runner, ["identify", "plant", str(data), "--params", str(params)])
    assert code == 2 and "axis = [1, 2]: must be a mapping" in out and "p.yaml" in out
    params.write_text("axis: {M: -1.0}\n")
    code, out = _cli(runner, ["identify", "plant", str(data), "--params", str(params)])
    assert code == 2 and "Axis.M" in out and "p.yaml" in out


@pytest.mark.parametrize("host", ["0.0.0.0", "", "192.168.1.10", "example.org", "::"])
def test_cli_virtual_hw_refuses_a_non_loopback_host(runner, host):
    code, out = _cli(runner, ["virtual-hw", "--port", "0", "--host", host, "--duration", "0.01"])
    assert code == 2 and "not a loopback address" in out and "--allow-remote" in out


def test_cli_virtual_hw_binds_beyond_loopback_only_when_asked(runner):
    code, out = _cli(runner, ["virtual-hw", "--port", "0", "--host", "0.0.0.0", "--allow-remote",
                              "--duration", "0.01"])  # fmt: skip
    assert code == 0 and "warning: --host = '0.0.0.0'" in out and "listening on" in out


def test_a_document_of_too_many_values_is_refused_before_validation(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text("controllers: [" + ", ".join(["1"] * (MAX_NODES + 1)) + "]\n")
    with pytest.raises(ParameterError, match=f"more than {MAX_NODES} values; put large data"):
        load_scenario(path)


def test_a_validation_error_lists_a_bounded_number_of_errors():
    with pytest.raises(ParameterError) as err:
        Scenario(controllers=[1] * 1000)
    assert "(and 980 more errors)" in str(err.value) and len(str(err.value)) < 3000


@pytest.mark.parametrize("kind", ["alias-bomb", "latin-1", "directory"])
def test_cli_report_reads_a_parameter_file_safely(runner, tmp_path, kind):
    path = tmp_path / "params.yaml"
    if kind == "alias-bomb":
        path.write_text("# servogantry parameter file\n" + alias_bomb(key="axis"))
    elif kind == "latin-1":
        path.write_bytes("# servogantry parameter file \xe9\naxis: {}\n".encode("latin-1"))
    else:
        path.mkdir()
    code, out = _cli(runner, ["report", str(path)])
    assert code == 2 and "params.yaml" in out
