"""Every bad record file, column, unit, gain, tare or time is a DataError naming it.

Spec (records/spec.py, formats.py, units.py, read.py, text.py): the message names the
record file, the data file, the key or column, the line (1-based, as an editor shows
it) and what was expected; nothing else escapes (no traceback).
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from records_helpers import K_FKU, write_record, write_rows
from text import flat

from servogantry.cli.main import app
from servogantry.identification import DataError, DataWarning, load_data
from servogantry.records import read_record_file


@pytest.fixture
def s4(short_plant, tmp_path):
    """A 4-column SI file (time, position, command, force) next to the record file."""
    d = short_plant
    write_rows(tmp_path / "s4.csv", ["time,position,command,force"],
               [d.time, d.position, d.command, K_FKU * d.command])  # fmt: skip
    return tmp_path


def _error(path, **kwargs) -> str:
    with pytest.raises(DataError) as err:
        load_data(path, **kwargs)
    return flat(err.value)


def _record(folder, *files, **top) -> str:
    path = folder / "rec.yaml"
    path.write_text(yaml.safe_dump({"files": list(files), **top}, sort_keys=False))
    return _error(path)


# --- the record file ----------------------------------------------------------------------


def test_unknown_top_level_key(s4):
    assert _record(s4, {"path": "s4.csv"}, offset=0.1) == (
        "rec.yaml: unknown key(s) offset; a record file has files: only"
    )


def test_unknown_key_of_a_file_entry_lists_the_allowed_ones(s4):
    msg = _record(s4, {"path": "s4.csv", "colums": {"time": "#1"}})
    assert msg.startswith("rec.yaml: ")
    assert "files[0]" in msg and "FileSpec.colums" in msg
    assert ("unknown key; allowed keys: path, columns, units, scale, tare, offset, "
            "sample_period, skip_rows, header_rows") in msg  # fmt: skip


def test_files_missing_or_empty(s4):
    (s4 / "rec.yaml").write_text("file:\n  - path: s4.csv\n")
    assert _error(s4 / "rec.yaml") == (
        "rec.yaml: a record file needs files: (a list of data files, each with path:)"
    )
    assert _record(s4) == (
        "rec.yaml: files must be a list of 1 to 16 data files, each a mapping with at least path:"
    )


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"columns": {"time": "#1"}}, "files[0]: FileSpec.path: field required"),
        ({"path": "  "}, "files[0]: FileSpec.path: must name a data file"),
        ("s4.csv", "files[0] must be a mapping with at least path:"),
    ],
)  # fmt: skip
def test_a_file_entry_without_a_path(s4, entry, message):
    msg = _record(s4, entry)
    assert msg.startswith("rec.yaml: ") and message in msg


def test_too_many_files(s4):
    msg = _record(s4, *[{"path": "s4.csv"}] * 17)
    assert "rec.yaml: files must be a list of 1 to 16 data files" in msg


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("offset: .inf", "FileSpec.offset"),
        (
            "sample_period: -0.001",
            "FileSpec.sample_period = -0.001: input should be greater than 0",
        ),
        ("header_rows: 3", "FileSpec.header_rows = 3: input should be less than or equal to 2"),
        ("tare: {force: [0.5, 0.4]}", "tare.force = [0.5, 0.4]: needs finite t0 < t1 [s]"),
        ("tare: {force: [0.5]}", "FileSpec.tare.force.1: field required"),
        ("scale: {force: .nan}", "FileSpec.scale.force"),
    ],
)
def test_bad_values_of_a_file_entry_name_the_key(s4, text, message):
    (s4 / "rec.yaml").write_text(f"files:\n  - path: s4.csv\n    {text}\n")
    msg = _error(s4 / "rec.yaml")
    assert msg.startswith("rec.yaml: ") and message in msg


def test_invalid_yaml_is_named(s4):
    (s4 / "rec.yaml").write_text("files: [\n")
    msg = _error(s4 / "rec.yaml")
    assert msg.startswith("record file '") and f"{s4 / 'rec.yaml'}': invalid YAML: " in msg
    assert "line 2, column 1" in msg


def test_a_quantity_the_reader_does_not_know(s4):
    assert _record(s4, {"path": "s4.csv", "columns": {"temperature": "#2"}}) == (
        "rec.yaml: files[0] (s4.csv): columns.temperature: not a quantity here; the quantities "
        "are time, position, command, velocity, force, reference, disturbance, injection"
    )


def test_a_quantity_mapped_in_two_files(s4):
    assert _record(s4, {"path": "s4.csv", "columns": {"time": "time", "position": "position"}},
                   {"path": "s4.csv", "columns": {"time": "time", "position": "#2"}}) == (
        "rec.yaml: position is mapped in files[0] and files[1]: each quantity comes from one file"
    )  # fmt: skip


def test_units_for_a_column_a_later_file_does_not_map(s4):
    assert _record(s4, {"path": "s4.csv"}, {"path": "s4.csv", "units": {"force": "N"}}) == (
        "rec.yaml: files[1] (s4.csv): units.force without columns.force"
    )


def test_sample_period_and_a_time_column(s4):
    msg = _record(s4, {"path": "s4.csv", "columns": {"time": "time"}, "sample_period": 5e-4})
    assert msg == "rec.yaml: files[0] (s4.csv): sample_period and columns.time: give one of the two"


def test_columns_or_units_with_a_record_file(s4):
    path = write_record(s4, {"path": "s4.csv"})
    for kwargs in ({"columns": "time=t"}, {"units": "time=ms"}):
        assert _error(path, **kwargs) == (
            "record.yaml: a record file names its own columns and units; drop "
            "--columns/--units, or put them in the file"
        )


def test_cli_columns_with_a_record_file_exits_2(runner, s4):
    path = write_record(s4, {"path": "s4.csv"})
    done = runner.invoke(app, ["identify", "plant", str(path), "--columns", "time=t",
                               "--no-figures", "--out", str(s4 / "p.yaml")])  # fmt: skip
    assert done.exit_code == 2, done.output
    assert "record.yaml: a record file names its own columns and units" in flat(done.output)
    assert not (s4 / "p.yaml").exists()


# --- data files and columns ---------------------------------------------------------------


def test_a_missing_data_file_is_named_with_its_path(s4):
    msg = _record(s4, {"path": "runs/absent.csv"})
    assert msg == f"rec.yaml: files[0]: {s4 / 'runs' / 'absent.csv'}: no such file"


def test_an_unknown_format_lists_the_known_ones(s4):
    (s4 / "log.xlsx").write_bytes(b"PK\x03\x04")
    assert _record(s4, {"path": "log.xlsx"}) == (
        "rec.yaml: files[0]: log.xlsx: unknown data format '.xlsx'; the formats are .asc, .csv, "
        ".dat, .tsv, .txt, .parquet, .pq, .mat, .tdms, .mf4, .mdf"
    )


@pytest.mark.parametrize("ref", ["#9", "#0"])
def test_a_column_number_beyond_the_file(s4, ref):
    assert _record(s4, {"path": "s4.csv", "columns": {"position": ref}}) == (
        f"rec.yaml: files[0]: s4.csv: column {ref}: the file has 4 columns (#1 to #4)"
    )


def test_a_missing_header_name_lists_the_columns(s4):
    assert _record(s4, {"path": "s4.csv", "columns": {"position": "Encoder"}}) == (
        "rec.yaml: files[0]: s4.csv: no column 'Encoder' for position (columns: time, position, "
        "command, force); name it in the record's columns (position: NAME or #N)"
    )


def test_header_names_match_ignoring_case_and_blanks(s4):
    path = write_record(s4, {"path": "s4.csv", "columns": {"position": " POSITION "}})
    assert load_data(path).provenance["files"][0]["columns"]["position"] == "position"


def test_a_missing_column_of_a_file_without_header_lists_the_numbers(s4, short_plant):
    d = short_plant
    write_rows(s4 / "raw.csv", ["Interval,0.0005,x"], [d.time, d.position, d.command])
    assert _record(s4, {"path": "raw.csv", "columns": {"time": "#1", "position": "Position"}}) == (
        "rec.yaml: files[0]: raw.csv: no column 'Position' for position (columns: #1, #2, #3); "
        "name it in the record's columns (position: NAME or #N)"
    )


# --- units and gains ----------------------------------------------------------------------


def test_an_unknown_unit(s4):
    assert _record(s4, {"path": "s4.csv", "units": {"position": "furlong_per_x"}}) == (
        "rec.yaml: files[0]: s4.csv: position (column 'position'): unit: 'furlong_per_x' is not "
        "a unit pint knows ('furlong_per_x' is not defined in the unit registry)"
    )


def test_a_unit_of_the_wrong_kind(s4):
    assert _record(s4, {"path": "s4.csv", "units": {"force": "m"}}).startswith(
        "rec.yaml: files[0]: s4.csv: force (column 'force'): unit 'm' gives m, which is not N "
        "([mass] * [length] / [time] ** 2)"
    )


@pytest.mark.parametrize(("scale", "shown"), [(None, "rpm"), ("20 mm", "mm·rpm")])
def test_rpm_without_a_travel_per_revolution_leaves_an_angle(s4, scale, shown):
    entry = {"path": "s4.csv", "columns": {"velocity": "#2"}, "units": {"velocity": "rpm"}}
    if scale:
        entry["scale"] = {"velocity": scale}
    given = "unit 'rpm'" + (f" x scale {scale!r}" if scale else "")
    assert _record(s4, entry) == (
        f"rec.yaml: files[0]: s4.csv: velocity (column 'position'): {given} gives {shown}, which "
        "is not m/s ([length] / [time]); an angle is left over: give the travel per revolution, "
        "e.g. '20 mm/rev'"
    )


@pytest.mark.parametrize("gain", [0, "0 N/V", "nan", "inf N/V", "-0.0"])
def test_a_zero_or_not_finite_gain(s4, gain):
    msg = _record(s4, {"path": "s4.csv", "units": {"force": "V"}, "scale": {"force": gain}})
    assert msg == (f"rec.yaml: files[0]: s4.csv: force (column 'force'): scale: {gain!r}: a "
                   f"gain must be "
                   "finite and non-zero").replace("scale: 0:", "scale: 0.0:")  # fmt: skip


def test_a_gain_that_is_not_a_quantity(s4):
    msg = _record(s4, {"path": "s4.csv", "units": {"force": "V"}, "scale": {"force": "abc"}})
    assert msg.startswith("rec.yaml: files[0]: s4.csv: force (column 'force'): scale: 'abc' "
                          "is not a gain "
                          "such as '-200 N/V' or 0.001")  # fmt: skip


def test_a_gain_of_the_wrong_kind(s4):
    msg = _record(s4, {"path": "s4.csv", "units": {"force": "V"}, "scale": {"force": "-200 m/V"}})
    assert msg.startswith("rec.yaml: files[0]: s4.csv: force (column 'force'): unit 'V' x scale "
                          "'-200 m/V' gives ")  # fmt: skip
    assert "which is not N" in msg


def test_the_records_unit_against_the_files_label(s4, short_plant):
    d = short_plant
    write_rows(s4 / "lab.csv", ["time,position,command", "s,mm,V"],
               [d.time, d.position * 1e3, d.command])  # fmt: skip
    assert _record(s4, {"path": "lab.csv", "units": {"position": "in"}}) == (
        "rec.yaml: files[0]: lab.csv: position (column 'position'): the record says unit "
        "'in', the file "
        "labels the column 'mm': correct one of them"
    )


def test_the_shorthand_units_are_checked_before_any_file_is_read(tmp_path):
    assert _error(tmp_path / "absent.csv", units="force=m").startswith(
        "units: force='m': unit 'm' gives m, which is not N ([mass] * [length] / [time] ** 2)"
    )


# --- tares --------------------------------------------------------------------------------


def test_a_tare_window_with_no_sample(s4, short_plant):
    t = short_plant.time
    assert _record(s4, {"path": "s4.csv", "tare": {"force": [5.0, 6.0]}}) == (
        f"rec.yaml: files[0]: s4.csv: tare.force = [5.0, 6.0] s holds no sample (the file's "
        f"time runs "
        f"{t[0]:.6g} to {t[-1]:.6g} s, after its offset)"
    )
    # between two samples
    t0, t1 = float(t[10]) + 1e-5, float(t[10]) + 2e-5
    assert f"tare.force = [{t0}, {t1}] s holds no sample" in _record(
        s4, {"path": "s4.csv", "tare": {"force": [t0, t1]}}
    )


def test_a_tare_of_a_column_the_file_lacks(s4, short_plant):
    d = short_plant
    write_rows(s4 / "three.csv", ["time,position,command"], [d.time, d.position, d.command])
    assert _record(s4, {"path": "three.csv", "tare": {"force": [0.2, 0.3]}}) == (
        "rec.yaml: files[0]: three.csv: no column 'force' for force (columns: time, position, "
        "command); name it in the record's columns (force: NAME or #N)"
    )


# --- time -----------------------------------------------------------------------------------


HEAD = ["# logged by bench 3", "Operator,J. Doe", "", "time,position,command"]


def _lines(d, **changed):
    rows = [f"{a:.17g},{b:.17g},{c:.17g}" for a, b, c in zip(d.time, d.position, d.command,
                                                            strict=True)]  # fmt: skip
    for k, text in changed.items():
        rows[int(k[1:])] = text
    return rows


def test_non_monotonic_time_names_its_line_as_an_editor_shows_it(short_plant, tmp_path):
    d = short_plant
    rows = _lines(d)
    rows[50] = rows[48]  # data row 50: the file's line 4 + 50 + 1 = 55
    (tmp_path / "nm.csv").write_text("\n".join([*HEAD, *rows]) + "\n")
    lines = (tmp_path / "nm.csv").read_text().splitlines()
    assert lines[55 - 1] == rows[48] and lines[54 - 1] == rows[49]  # the editor's view
    assert _error(tmp_path / "nm.csv") == (
        f"nm.csv: time is not strictly increasing at line 55 ({float(d.time[48])!r} s after "
        f"{float(d.time[49])!r} s): sort the samples and remove duplicates"
    )


def test_a_repeated_time_stamp_names_its_line(short_plant, tmp_path):
    d = short_plant
    rows = _lines(d)
    rows[7] = f"{d.time[6]:.17g}" + rows[7][rows[7].index(",") :]
    (tmp_path / "dup.csv").write_text("\r\n".join(["time,position,command", *rows]) + "\r\n")
    assert "time is not strictly increasing at line 9 " in _error(tmp_path / "dup.csv")


def test_a_gap_in_time_names_the_line_after_it(short_plant, tmp_path):
    d = short_plant
    rows = _lines(d)
    del rows[100:103]  # 3 samples missing: a step of 4 periods before data row 100
    (tmp_path / "gap.csv").write_text("\n".join([*HEAD, *rows]) + "\n")
    lines = (tmp_path / "gap.csv").read_text().splitlines()
    assert lines[105 - 1].startswith(f"{d.time[103]:.17g},")
    assert _error(tmp_path / "gap.csv") == (
        f"gap.csv: a gap of 0.002 s (4 median periods of 0.0005 s) before line 105 at "
        f"t = {d.time[103]:.6g} s: samples are missing; cut the record into the parts without "
        "gaps"
    )


def test_a_gap_just_under_the_limit_is_resampled_not_refused(short_plant, tmp_path):
    d = short_plant
    t = d.time.copy()
    t[100:] += 1.4 * d.Ts  # one step of 2.4 periods < GAP_FACTOR = 2.5
    write_rows(tmp_path / "g.csv", ["time,position,command"], [t, d.position, d.command])
    with pytest.warns(DataWarning, match="uneven sampling"):
        load_data(tmp_path / "g.csv")


def test_a_non_finite_time_names_its_line(short_plant, tmp_path):
    rows = _lines(short_plant)
    rows[30] = "nan" + rows[30][rows[30].index(",") :]
    (tmp_path / "n.csv").write_text("\n".join([*HEAD, *rows]) + "\n")
    assert _error(tmp_path / "n.csv") == (
        "n.csv: time (column 'time') at line 35 is nan: every value must be finite (no NaN or inf)"
    )


def test_a_non_number_in_a_data_line_names_line_and_column(short_plant, tmp_path):
    rows = _lines(short_plant)
    a, _, c = rows[70].split(",")
    rows[70] = f"{a},abc,{c}"
    rows[90] = rows[90].replace(",", ",x", 1)
    (tmp_path / "nn.csv").write_text("\n".join([*HEAD, *rows]) + "\n")
    assert (tmp_path / "nn.csv").read_text().splitlines()[75 - 1] == rows[70]
    assert _error(tmp_path / "nn.csv") == (
        "nn.csv: line 75, column 'position' has 'abc': expected a number (decimal '.') "
        "(and 1 more lines)"
    )


def test_an_empty_field_names_its_line(short_plant, tmp_path):
    rows = _lines(short_plant)
    rows[1200] = rows[1200][: rows[1200].rindex(",") + 1]
    (tmp_path / "e.csv").write_text("\n".join(["time,position,command", *rows]) + "\n")
    assert _error(tmp_path / "e.csv") == (
        "e.csv: line 1202, column 'command' is empty: expected a number (decimal '.')"
    )


def test_a_file_without_numeric_lines(tmp_path):
    (tmp_path / "h.txt").write_text("time,position,command\n")
    assert _error(tmp_path / "h.txt") == (
        "h.txt: no block of numeric data lines found (looked at 1 lines, delimiters comma, tab, "
        "semicolon, blanks): a data file needs one sample per line, numbers separated by one "
        "of those"
    )


def test_files_that_do_not_overlap(s4, short_plant):
    t = short_plant.time
    msg = _record(s4, {"path": "s4.csv", "columns": {"time": "time", "position": "position"}},
                  {"path": "s4.csv", "columns": {"time": "time", "command": "command"},
                   "offset": 5.0})  # fmt: skip
    assert msg == (
        f"rec.yaml: the files do not overlap in time (s4.csv: {t[0]:.6g} to {t[-1]:.6g} s; "
        f"s4.csv: {t[0] + 5:.6g} to {t[-1] + 5:.6g} s): check each file's offset [s]"
    )


# --- TDMS and MDF -------------------------------------------------------------------------


def _tdms_two_rates(path, d):
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    with TdmsWriter(path) as writer:
        writer.write_segment([
            GroupObject("Analog"),
            ChannelObject("Analog", "Encoder", d.position,
                          properties={"wf_increment": d.Ts, "wf_start_offset": 0.2}),
            ChannelObject("Analog", "Input 1", d.command[::2],
                          properties={"wf_increment": 2 * d.Ts, "wf_start_offset": 0.2}),
        ])  # fmt: skip
    return path


def _mdf_two_rates(path, d):
    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    mdf.append([Signal(d.position, d.time, name="pos", unit="m")])
    mdf.append([Signal(d.command[::2], d.time[::2], name="u", unit="V")])
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def test_tdms_channels_of_two_rates_in_one_entry(tmp_path, short_plant):
    _tdms_two_rates(tmp_path / "r.tdms", short_plant)
    assert _record(tmp_path, {"path": "r.tdms",
                              "columns": {"position": "Encoder", "command": "Input 1"}}) == (
        "rec.yaml: files[0]: r.tdms: channels 'Analog/Encoder' (2000 samples) and 'Analog/Input "
        "1' (1000 samples) have different time bases: list the file once more in the record for "
        "the channels of each rate"
    )  # fmt: skip


def test_tdms_channels_of_two_rates_in_two_entries_are_read(tmp_path, short_plant):
    # the remedy the message gives: one entry per rate; the command is interpolated
    _tdms_two_rates(tmp_path / "r.tdms", short_plant)
    path = write_record(tmp_path, {"path": "r.tdms", "columns": {"position": "Encoder"}},
                        {"path": "r.tdms", "columns": {"command": "Input 1"}})  # fmt: skip
    d = short_plant
    # the 1 kHz channel ends one 2 kHz sample earlier: the grid is cut by one, and says so
    with pytest.warns(DataWarning, match=r"1 samples of r\.tdms lie outside the span"):
        got = load_data(path)
    assert len(got) == len(d) - 1
    np.testing.assert_allclose(got.time, d.time[:-1], rtol=1e-15)
    np.testing.assert_array_equal(got.command[::2], d.command[:-1:2])


def test_mdf_channels_of_two_rates_in_one_entry(tmp_path, short_plant):
    _mdf_two_rates(tmp_path / "r.mf4", short_plant)
    msg = _record(tmp_path, {"path": "r.mf4", "columns": {"position": "pos", "command": "u"}})
    assert msg.startswith("rec.yaml: files[0]: r.mf4: ") and "'pos'" in msg and "'u'" in msg


def test_mdf_channels_of_two_rates_in_two_entries_are_read(tmp_path, short_plant):
    _mdf_two_rates(tmp_path / "r.mf4", short_plant)
    path = write_record(tmp_path, {"path": "r.mf4", "columns": {"position": "pos"}},
                        {"path": "r.mf4", "columns": {"command": "u"}})  # fmt: skip
    assert len(load_data(path)) == len(short_plant) - 1


def test_skip_rows_on_a_binary_format(tmp_path, short_plant):
    _tdms_two_rates(tmp_path / "r.tdms", short_plant)
    assert _record(tmp_path, {"path": "r.tdms", "skip_rows": 3}) == (
        "rec.yaml: files[0]: r.tdms: skip_rows and header_rows apply to text files only"
    )


def test_a_record_file_is_read_without_reading_data(tmp_path):
    # read_record_file checks the description alone: the data files need not exist yet
    path = write_record(tmp_path, {"path": "later.csv", "columns": {"time": "#1"},
                                   "tare": {"force": [0, 1]}, "offset": 2})  # fmt: skip
    spec = read_record_file(path)
    assert spec.files[0].offset == 2.0 and spec.files[0].tare == {"force": (0.0, 1.0)}
    assert spec.source == "record.yaml" and spec.base == str(tmp_path)
