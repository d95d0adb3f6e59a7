"""Two loggers on two clocks combine onto the first file's grid (records/read.py).

Spec (records/read.py): each file's ``offset`` [s] is added to its clock; the first
file's time stamps are the grid; every other file is linearly interpolated onto it
(``numpy.interp``); where another file does not cover the grid, the grid is cut to the
common span (no extrapolation) with a ``DataWarning``; the provenance states the
interpolation, the offsets and the cut.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from records_helpers import assert_same_fit, clean_reference, write_record, write_rows

from servogantry.identification import DataWarning, fit_plant, load_data
from servogantry.records import INTERPOLATION

#: The drive's clock starts this long after the DAQ's [s]: its offset.
OFFSET = 0.19


def _drive_log(data, factor: int, early: int, late: int):
    """The command as a drive logs it: ``factor`` samples per DAQ sample (the zero-order
    held command repeated), ``early``/``late`` drive samples beyond the DAQ's ends, time
    in ms on the drive's clock (``true time - OFFSET``)."""
    Ts = data.Ts / factor
    j = np.arange(-early, factor * len(data) + late)
    k = np.clip(j // factor, 0, len(data) - 1)
    return (data.time[0] + j * Ts - OFFSET) * 1e3, data.command[k]


def _two_loggers(folder, data, factor=2, early=20, late=20):
    write_rows(folder / "daq.csv", ["time,position"], [data.time, data.position])
    t_ms, u = _drive_log(data, factor, early, late)
    write_rows(folder / "drive.csv", ["Time,Analog 1", "ms,V"], [t_ms, u])
    return write_record(
        folder,
        {"path": "daq.csv"},
        {"path": "drive.csv", "columns": {"time": "Time", "command": "Analog 1"},
         "offset": OFFSET},
    )  # fmt: skip


def _read(path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data = load_data(path)
    return data, [w for w in caught if issubclass(w.category, DataWarning)]


@pytest.mark.parametrize("factor", [2, 1], ids=["drive-at-twice-the-rate", "same-rate-shifted"])
def test_two_clocks_with_an_offset_fit_like_the_clean_record(short_plant, tmp_path, factor):
    ref = clean_reference(tmp_path, short_plant, "si")
    got, caught = _read(_two_loggers(tmp_path, short_plant, factor=factor))
    assert caught == []  # the drive covers the DAQ's span: nothing cut
    # the grid is the DAQ's, bit for bit
    np.testing.assert_array_equal(got.time, ref.time)
    np.testing.assert_array_equal(got.position, ref.position)
    # the drive's stamps (ms, another origin) meet the grid's to a few ulps (< 1e-15 s),
    # so the interpolation weighs the neighbouring held command by < 1e-11
    np.testing.assert_allclose(got.command, ref.command, rtol=0, atol=1e-11 * np.ptp(ref.command))
    assert_same_fit(fit_plant(ref), fit_plant(got))


def test_a_wrong_offset_is_seen_in_the_fit(short_plant, tmp_path):
    # one DAQ sample of offset error gives another fit: the offset is applied, with its sign
    path = _two_loggers(tmp_path, short_plant)
    path.write_text(path.read_text().replace(f"offset: {OFFSET}", f"offset: {OFFSET + 5e-4}"))
    got, _ = _read(path)
    ref = fit_plant(clean_reference(tmp_path, short_plant, "si"))
    with pytest.raises(AssertionError):
        assert_same_fit(ref, fit_plant(got))


def test_the_combination_is_linear_interpolation_onto_the_first_files_stamps(short_plant,
                                                                           tmp_path):  # fmt: skip
    # a load cell at 3 kHz (the DAQ: 2 kHz), a third of its sample off the DAQ's stamps
    t = short_plant.time
    Tb = 1 / 3000
    tb = np.arange(-10, int((t[-1] - t[0]) / Tb) + 10) * Tb + Tb / 3 - 0.05  # its clock [s]
    fb = np.sin(2 * np.pi * 7.0 * tb) + 0.25 * tb  # [N]
    write_rows(tmp_path / "daq.csv", ["time,position,command"],
               [t, short_plant.position, short_plant.command])  # fmt: skip
    write_rows(tmp_path / "cell.csv", ["t,F"], [tb, fb])
    offset = float(t[0]) + 0.05
    path = write_record(tmp_path, {"path": "daq.csv"},
                        {"path": "cell.csv", "columns": {"time": "t", "force": "F"},
                         "offset": offset})  # fmt: skip
    got, caught = _read(path)
    assert caught == []
    np.testing.assert_array_equal(got.time, t)
    # the rule: numpy.interp of the cell's samples at the DAQ's stamps (its clock + offset)
    np.testing.assert_allclose(got.force, np.interp(t, tb + offset, fb), rtol=1e-15, atol=1e-15)
    # which is exact for what is linear between samples
    ramp = 0.25 * tb + 1.0
    write_rows(tmp_path / "cell.csv", ["t,F"], [tb, ramp])
    got, _ = _read(path)
    np.testing.assert_allclose(got.force, 0.25 * (t - offset) + 1.0, rtol=1e-13)
    grid = got.provenance["grid"]
    assert grid["from"] == "daq.csv" and grid["interpolation"] == INTERPOLATION
    assert got.provenance["files"][1]["offset_s"] == offset


def test_a_file_covering_less_cuts_the_grid_with_a_warning(short_plant, tmp_path):
    # the drive starts 30.5 DAQ samples late and stops 39.5 early (its span's ends fall
    # between two grid stamps, clear of any rounding)
    path = _two_loggers(tmp_path, short_plant, early=-61, late=-80)
    got, caught = _read(path)
    t, Ts = short_plant.time, short_plant.Ts
    lo, hi = t[0] + 30.5 * Ts, t[-1] - 39.5 * Ts
    assert len(caught) == 1
    assert str(caught[0].message) == (
        f"record.yaml: 71 samples of daq.csv lie outside the span every file covers "
        f"({lo:.6g} to {hi:.6g} s) and were cut (no extrapolation)"
    )
    # the grid: the DAQ's stamps inside the span, nothing extrapolated
    np.testing.assert_array_equal(got.time, t[31:-40])
    np.testing.assert_array_equal(got.position, short_plant.position[31:-40])
    grid = got.provenance["grid"]
    assert grid["cut_samples"] == 71 and grid["samples"] == len(t) - 71
    assert grid["span_s"] == [float(t[31]), float(t[-41])]
    # and the fit is the fit of the clean record over that span
    ref = clean_reference(tmp_path, short_plant, "si").window(float(t[31]), float(t[-40]))
    assert len(ref) == len(got)
    assert_same_fit(fit_plant(ref), fit_plant(got))


def test_the_provenance_lists_both_files_with_checksums(short_plant, tmp_path):
    import hashlib

    got, _ = _read(_two_loggers(tmp_path, short_plant))
    files = got.provenance["files"]
    assert [f["path"] for f in files] == ["daq.csv", "drive.csv"]
    for f in files:
        assert f["sha256"] == hashlib.sha256((tmp_path / f["path"]).read_bytes()).hexdigest()
        assert f["bytes"] == (tmp_path / f["path"]).stat().st_size
    drive = files[1]
    assert drive["offset_s"] == OFFSET and drive["samples"] == 2 * len(short_plant) + 40
    assert drive["conversions"]["time"]["unit"] == "ms"
    # the span after the offset, in the DAQ's time
    assert drive["span_s"][0] == pytest.approx(short_plant.time[0] - 20 * short_plant.Ts / 2)
    assert got.provenance["record"] == "record.yaml"


def test_a_quantity_mapped_in_a_later_file_is_not_also_taken_from_the_first(short_plant,
                                                                            tmp_path):  # fmt: skip
    # the remedy the TDMS message gives for channels of two rates: one entry per rate
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    d = short_plant
    with TdmsWriter(tmp_path / "r.tdms") as writer:
        writer.write_segment([
            GroupObject("Analog"),
            ChannelObject("Analog", "Position", d.position,
                          properties={"wf_increment": d.Ts, "wf_start_offset": 0.2}),
            ChannelObject("Analog", "Command", d.command[::2],
                          properties={"wf_increment": 2 * d.Ts, "wf_start_offset": 0.2}),
        ])  # fmt: skip
    path = write_record(tmp_path, {"path": "r.tdms", "columns": {"position": "Position"}},
                        {"path": "r.tdms", "columns": {"command": "Command"}})  # fmt: skip
    got = load_data(path)
    np.testing.assert_array_equal(got.command[::2], d.command[:-1:2])
