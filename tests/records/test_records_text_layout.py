"""The layout of delimited text logs, detected (records/text.py).

Spec (records/text.py): the numeric block that ends the head is the data (the
delimiter whose block is longest, then widest); above it, the nearest all-text
rows of the data's width are a names row (non-empty, distinct) and a units row;
everything else is free-text metadata; ``skip_rows``/``header_rows`` override the
detection; every message names the line, 1-based as an editor shows it.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from records_helpers import write_record, write_rows

from servogantry.identification import DataError, load_data
from servogantry.records.text import detect_layout

ROWS = "\n".join(f"{k * 0.1:.3f},{k:.1f},{-k}" for k in range(10)) + "\n"


@pytest.mark.parametrize(
    ("head", "data_line", "names", "units"),
    [
        # a DAQ's metadata as wide as the data, no header row
        ('Timestamp,2020-03-16 17:04:51,Timestamp\nInterval,0.0005,Interval\n'
         'Channel name,"Force",Channel name\nUnit,"V",Unit\n', 4, ("#1", "#2", "#3"), ("",) * 3),
        ("t,x,u\n", 1, ("t", "x", "u"), ("",) * 3),
        ("meta line\nt,x,u\ns,mm,V\n", 3, ("t", "x", "u"), ("s", "mm", "V")),
        ("t,x,u\ns,,V\n", 2, ("t", "x", "u"), ("s", "", "V")),
        ("", 0, ("#1", "#2", "#3"), ("",) * 3),
        ('# {"experiment": "plant"}\nt,x,u\n', 2, ("t", "x", "u"), ("",) * 3),
        ("\n\nt,x,u\n\n", 4, ("t", "x", "u"), ("",) * 3),
    ],
    ids=["daq", "names", "names-units", "partial-units", "no-head", "json-comment", "blanks"],
)  # fmt: skip
def test_layouts_are_detected(tmp_path, head, data_line, names, units):
    path = tmp_path / "l.csv"
    path.write_text(head + ROWS)
    layout = detect_layout(path)
    assert (layout.delimiter, layout.decimal, layout.width) == (",", ".", 3)
    assert (layout.data_line, layout.names, layout.units) == (data_line, names, units)


@pytest.mark.parametrize(
    ("sep", "decimal"), [(";", ","), ("\t", ","), (" ", ","), ("\t", "."), (" ", "."), (";", ".")]
)
def test_delimiter_and_decimal_are_detected(tmp_path, sep, decimal):
    values = [np.arange(20) * 0.25, np.linspace(-1.5, 1.5, 20)]
    path = write_rows(tmp_path / "d.txt", ["Messung 1", sep.join(["a", "b"])], values, sep=sep,
                      decimal=decimal)  # fmt: skip
    layout = detect_layout(path)
    assert (layout.delimiter, layout.decimal, layout.names) == (sep, decimal, ("a", "b"))
    assert layout.metadata == ("Messung 1",)


def test_skip_rows_and_header_rows_override_the_detection(tmp_path):
    path = tmp_path / "l.csv"
    path.write_text("title\nx,y,z\n" + ROWS)
    assert detect_layout(path).names == ("x", "y", "z")
    layout = detect_layout(path, skip_rows=2, header_rows=0)
    assert (layout.data_line, layout.names) == (2, ("#1", "#2", "#3"))
    layout = detect_layout(path, skip_rows=1, header_rows=1)
    assert (layout.data_line, layout.names) == (2, ("x", "y", "z"))


def test_overrides_that_do_not_fit_the_file_name_the_line(tmp_path):
    path = tmp_path / "l.csv"
    path.write_text("title\nx,y,z\n" + ROWS)
    with pytest.raises(DataError, match=r"^l\.csv: no block of numeric data lines found at line 2"):
        detect_layout(path, skip_rows=1, header_rows=0)
    path.write_text("title\n" + ROWS)
    with pytest.raises(DataError) as err:
        detect_layout(path, skip_rows=0, header_rows=1)
    assert str(err.value) == (
        "l.csv: line 1 has 1 fields, the data 3: a header row needs one entry per column"
    )


def test_overrides_through_a_record_file(short_plant, tmp_path):
    # a header that looks like data: "1,2,3" names the channels; only header_rows tells
    d = short_plant
    write_rows(tmp_path / "n.csv", ["1,2,3"], [d.time, d.position, d.command])
    path = write_record(
        tmp_path,
        {
            "path": "n.csv",
            "skip_rows": 0,
            "header_rows": 1,
            "columns": {"time": "1", "position": "2", "command": "3"},
        },
    )
    got = load_data(path)
    np.testing.assert_array_equal(got.position, d.position)
    assert got.provenance["files"][0]["layout"].endswith("data from line 2")


def test_a_utf8_byte_order_mark_and_windows_line_ends(short_plant, tmp_path):
    d = short_plant
    path = write_rows(tmp_path / "w.csv", ["\ufeffLogger", "time,position,command"],
                      [d.time, d.position, d.command], newline="\r\n")  # fmt: skip
    got = load_data(path)
    np.testing.assert_array_equal(got.position, d.position)


def test_trailing_blank_lines_and_a_trailing_delimiter(short_plant, tmp_path):
    d = short_plant
    rows = [f"{a:.17g},{b:.17g},{c:.17g}," for a, b, c in zip(d.time, d.position, d.command,
                                                             strict=True)]  # fmt: skip
    (tmp_path / "t.csv").write_text("time,position,command,\n" + "\n".join(rows) + "\n\n\n")
    got = load_data(tmp_path / "t.csv")
    assert len(got) == len(d)
    np.testing.assert_array_equal(got.command, d.command)


# --- no silent losses: the detection and the parser agree on what a line is -------------
# Each of these files holds every sample: the reader returns them all, or refuses naming
# the line at fault; never fewer samples, or other values, without a word.


def _rows(d):
    return [f"{a:.17g},{b:.17g},{c:.17g}" for a, b, c in zip(d.time, d.position, d.command,
                                                             strict=True)]  # fmt: skip


def _read_all_or_refuse(path, d, line: int):
    """Every sample as written, or a DataError naming ``line`` (1-based)."""
    try:
        got = load_data(path)
    except DataError as err:
        assert f"line {line} " in str(err) or f"line {line}," in str(err), str(err)
        return str(err)
    assert len(got) == len(d)
    np.testing.assert_array_equal(got.position, d.position)
    np.testing.assert_array_equal(got.command, d.command)
    return ""


def test_a_malformed_line_early_in_the_data_is_refused_not_cut(short_plant, tmp_path):
    rows = _rows(short_plant)
    rows[70] += ",1"  # one line of 4 fields (a logger's glitch): line 71, no header
    (tmp_path / "m.csv").write_text("\n".join(rows) + "\n")
    path = write_record(
        tmp_path, {"path": "m.csv", "columns": {"time": "#1", "position": "#2", "command": "#3"}}
    )
    assert _read_all_or_refuse(path, short_plant, 71).startswith(
        "record.yaml: files[0]: m.csv: line 71 has 4 fields, the data lines after it 3"
    )


@pytest.mark.parametrize("where", [20, 1000], ids=["in-the-head", "after-the-head"])
def test_a_line_with_an_extra_field_is_refused_not_read_shifted(short_plant, tmp_path, where):
    d = short_plant
    rows = _rows(d)
    rows[where] = f"{d.time[where]:.17g},1,5,{d.command[where]:.17g}"  # a decimal comma
    (tmp_path / "x.csv").write_text("time,position,command\n" + "\n".join(rows) + "\n")
    line = where + 2  # the header is line 1
    assert _read_all_or_refuse(tmp_path / "x.csv", d, line).startswith(
        f"x.csv: line {line} has 4 fields, the data lines"
    )


def test_a_line_with_a_field_missing_is_refused(short_plant, tmp_path):
    d = short_plant
    rows = _rows(d)
    rows[1000] = rows[1000][: rows[1000].rindex(",")]
    (tmp_path / "s.csv").write_text("Logger\n\ntime,position,command\n" + "\n".join(rows) + "\n")
    assert _read_all_or_refuse(tmp_path / "s.csv", d, 1004)


def test_a_header_repeated_inside_the_data_is_not_a_silent_cut(short_plant, tmp_path):
    rows = _rows(short_plant)
    rows.insert(70, "time,position,command")  # line 72
    (tmp_path / "r.csv").write_text("time,position,command\n" + "\n".join(rows) + "\n")
    _read_all_or_refuse(tmp_path / "r.csv", short_plant, 72)


@pytest.mark.parametrize("head", [["1.0"], ["Logger", "3"], ["Channels", "3", "Rate", "2000"]])
def test_a_lone_number_in_the_metadata_is_not_taken_for_a_second_table(short_plant, tmp_path, head):
    # a version, a channel count: one field, not a row of the 3-column table
    lines = [*head, "time,position,command", *_rows(short_plant)]
    (tmp_path / "m.csv").write_text("\n".join(lines) + "\n")
    got = load_data(tmp_path / "m.csv")
    assert len(got) == len(short_plant)
    np.testing.assert_array_equal(got.position, short_plant.position)


def test_a_quoted_metadata_field_over_two_lines(short_plant, tmp_path):
    head = ['Note,"first run', 'after the repair"', "time,position,command"]
    (tmp_path / "q.csv").write_text("\n".join(head + _rows(short_plant)) + "\n")
    _read_all_or_refuse(tmp_path / "q.csv", short_plant, 4)


def test_cr_line_ends_with_blank_lines_in_the_head(short_plant, tmp_path):
    head = ["Logger", "", "", "time,position,command"]
    (tmp_path / "cr.csv").write_bytes(("\r".join(head + _rows(short_plant)) + "\r").encode())
    _read_all_or_refuse(tmp_path / "cr.csv", short_plant, 5)


def test_a_record_file_of_a_text_log_with_everything(short_plant, tmp_path):
    # the README example: metadata, names, units row, a gain, a tare and an offset at once
    d = short_plant
    write_rows(tmp_path / "a3NI.csv", ["Device,cDAQ1", "Time,Force,Pos", "s,V,mm"],
               [d.time - 0.004, -d.command * 10.0 / 200.0, d.position * 1e3])  # fmt: skip
    (tmp_path / "rec.yaml").write_text(yaml.safe_dump({"files": [{
        "path": "a3NI.csv", "columns": {"time": "Time", "force": "Force", "position": "Pos"},
        "scale": {"force": "-200 N/V"}, "offset": 0.004,
        "tare": {"force": [0.2, 0.2 + 40 * d.Ts]},
    }]}))  # fmt: skip
    got = load_data(tmp_path / "rec.yaml")
    entry = got.provenance["files"][0]
    assert entry["conversions"]["force"]["unit"] == "V"  # from the units row
    assert entry["conversions"]["force"]["factor"] == -200.0
    mean = 10.0 * d.command[:40].mean()
    assert entry["tare"]["force"]["subtracted"] == pytest.approx(mean, rel=1e-12)
    np.testing.assert_allclose(got.force, 10.0 * d.command - mean, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got.time, d.time, rtol=1e-15)
