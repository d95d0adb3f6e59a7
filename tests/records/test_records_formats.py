"""TDMS, MDF 4, Parquet and MATLAB files read into a record (records/formats.py).

Spec (records/formats.py): TDMS channels are ``group/channel`` or ``channel`` (when
unique), the time of a waveform channel from its ``wf_start_offset`` and
``wf_increment``; MDF channels by name, time from the master channel; a column's
labelled unit (TDMS ``unit_string``, MDF channel unit) is used or checked; a format
whose optional package is missing is refused naming the extra to install. The fits
of these formats: test_records_vendor_files.py.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from records_helpers import mdf4_signals, parquet_table, tdms_waveforms, write_record

from servogantry.identification import DataError, load_data


def _tdms(path, channels):
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    groups = sorted({g for g, _ in channels})
    with TdmsWriter(path) as writer:
        writer.write_segment([*(GroupObject(g) for g in groups),
                              *(ChannelObject(g, c, v, properties=p)
                                for (g, c), (v, p) in channels.items())])  # fmt: skip
    return path


def test_tdms_waveform_time_and_unit_labels(short_plant, tmp_path):
    got = load_data(tdms_waveforms(tmp_path, short_plant))
    np.testing.assert_allclose(got.time, short_plant.time, rtol=1e-15)  # start + k x increment
    entry = got.provenance["files"][0]
    assert entry["layout"] == "TDMS"
    assert entry["columns"]["position"] == "Analog/Encoder"
    assert entry["conversions"]["position"]["unit"] == "um"
    assert entry["conversions"]["position"]["unit_from"] == "the file's label"


def test_tdms_waveform_time_is_not_called_a_sample_period(short_plant, tmp_path):
    entry = load_data(tdms_waveforms(tmp_path, short_plant)).provenance["files"][0]
    assert "sample_period_s" not in entry
    assert entry["columns"]["time"] != "sample_period"


def test_tdms_time_channel_by_name(short_plant, tmp_path):
    d = short_plant
    path = _tdms(tmp_path / "t.tdms", {("A", "Time"): (d.time, {}), ("A", "x"): (d.position, {}),
                                        ("A", "u"): (d.command, {})})  # fmt: skip
    got = load_data(path, columns="time=Time,position=x,command=u")
    np.testing.assert_array_equal(got.time, d.time)
    assert got.provenance["files"][0]["columns"] == {"time": "A/Time", "position": "A/x",
                                                     "command": "A/u"}  # fmt: skip


def test_tdms_channel_in_two_groups_needs_its_group(short_plant, tmp_path):
    d = short_plant
    wf = {"wf_increment": d.Ts, "wf_start_offset": 0.2}
    path = _tdms(tmp_path / "g.tdms", {("A", "x"): (d.position, wf), ("B", "x"): (-d.position, wf),
                                        ("A", "u"): (d.command, wf)})  # fmt: skip
    got = load_data(path, columns="position=B/x,command=u")
    np.testing.assert_array_equal(got.position, -d.position)
    with pytest.raises(DataError) as err:
        load_data(path, columns="position=x,command=u")
    # the plain name is not taken: it is ambiguous, the full names are listed
    assert str(err.value) == (
        "g.tdms: channel 'x' is in several groups (A/x, B/x): name it as group/channel"
    )


def test_tdms_without_a_time_needs_sample_period(short_plant, tmp_path):
    d = short_plant
    _tdms(tmp_path / "n.tdms", {("A", "x"): (d.position, {}), ("A", "u"): (d.command, {})})
    rec = write_record(tmp_path, {"path": "n.tdms", "columns": {"position": "x", "command": "u"},
                                  "sample_period": 5e-4, "offset": 0.2})  # fmt: skip
    got = load_data(rec)
    np.testing.assert_allclose(got.time, d.time, rtol=1e-15)
    assert got.provenance["files"][0]["sample_period_s"] == 5e-4
    write_record(tmp_path, {"path": "n.tdms", "columns": {"position": "x", "command": "u"}})
    with pytest.raises(DataError) as err:
        load_data(rec)
    assert str(err.value) == (
        "record.yaml: files[0]: n.tdms: no time column: name it (columns: time: NAME or #N), or "
        "give sample_period [s]"
    )


def test_mdf_time_from_the_master_channel(short_plant, tmp_path):
    got = load_data(mdf4_signals(tmp_path, short_plant))
    np.testing.assert_array_equal(got.time, short_plant.time)
    entry = got.provenance["files"][0]
    assert entry["layout"] == "MDF"
    assert entry["conversions"]["position"]["unit"] == "mm"


def test_parquet_through_a_record_file_keeps_the_provenance(short_plant, tmp_path):
    got = load_data(parquet_table(tmp_path, short_plant))
    entry = got.provenance["files"][0]
    assert entry["layout"] == "Parquet"
    assert entry["columns"] == {"time": "t_s", "position": "pos_um", "command": "u_V"}
    np.testing.assert_array_equal(got.command, short_plant.command)


def test_parquet_written_by_servogantry_keeps_its_metadata(short_plant, tmp_path):
    path = short_plant.write(tmp_path / "p.parquet")
    rec = write_record(tmp_path, {"path": "p.parquet"})
    got = load_data(rec)
    assert got.metadata["experiment"] == "plant"
    np.testing.assert_array_equal(got.position, short_plant.position)
    assert got.provenance["files"][0]["bytes"] == path.stat().st_size


@pytest.mark.parametrize(
    ("module", "suffix", "extra"), [("nptdms", ".tdms", "tdms"), ("asammdf", ".mf4", "mdf")]
)
def test_a_missing_optional_package_names_the_extra(tmp_path, monkeypatch, module, suffix,
                                                    extra):  # fmt: skip
    monkeypatch.setitem(sys.modules, module, None)
    path = tmp_path / f"run{suffix}"
    path.write_bytes(b"\0" * 64)
    with pytest.raises(DataError) as err:
        load_data(path)
    assert str(err.value) == (
        f"run{suffix}: reading {suffix} files needs the optional package {module}: pip install "
        f'"servogantry[{extra}]"'
    )


@pytest.mark.parametrize("suffix", [".tdms", ".mf4", ".parquet"])
def test_a_file_that_is_not_of_its_format(tmp_path, suffix):
    path = tmp_path / f"bad{suffix}"
    path.write_text("time,position,command\n" + "0,0,0\n" * 20)
    with pytest.raises(DataError, match=rf"^bad\{suffix}: cannot read as "):
        load_data(path)
