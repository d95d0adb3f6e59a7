"""Vendor-style files of a simulated record fit like the clean SI record (servogantry.records).

Spec (the issue): "tests build vendor-style files from simulated records (metadata
lines, no header row, units rows, two clocks with an offset, inches, rpm, inverted
gains) and check that each gives the same fit as the clean SI record". The clean
record is the virtual experiment written by ``ExperimentData.write`` and read back;
each variant (records_helpers.BUILDERS) is read through its record file by
``load_data`` and must give the same samples and the same estimates, to the
tolerances stated in records_helpers (REL, SE_FRACTION, SAMPLE_RTOL, SAMPLE_ATOL).
Two clocks: test_records_clocks.py.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest
from records_helpers import (
    BUILDERS,
    assert_same_fit,
    assert_same_samples,
    clean_reference,
    inverted_sign,
    rpm_speed,
    si_file,
    tared_load_cell,
    write_record,
    write_rows,
)

from servogantry.identification import DataWarning, fit_plant, fit_static, load_data


def _variants(skip=()):
    return [pytest.param(name, id=name) for name in BUILDERS if name not in skip]


def _read(path):
    """load_data, with the warnings it issued (identifiability warnings of fits aside)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data = load_data(path)
    return data, [str(w.message) for w in caught if issubclass(w.category, DataWarning)]


@pytest.mark.parametrize("variant", _variants())
def test_plant_fit_of_each_vendor_file_equals_the_clean_si_fit(short_plant, tmp_path, variant):
    build, kind = BUILDERS[variant]
    ref = clean_reference(tmp_path, short_plant, kind)
    got, caught = _read(build(tmp_path, short_plant))
    assert_same_samples(ref, got)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the force-only fits find C poorly identifiable
        assert_same_fit(fit_plant(ref), fit_plant(got))
    # only the rpm log (no position) is read with a caveat: its derived position
    assert bool(caught) == (variant == "rpm-speed"), caught


def test_the_static_fit_uses_every_phase_of_the_short_record(short_static):
    # six speeds both ways: twelve phases, the slowest ones too (0.1 mm/s, where the
    # encoder's 0.1 µm steps make the differentiated velocity scatter by 3 %)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        report = fit_static(short_static)
    assert report.details["phases"] == 12
    assert report.complete, report.summary()


# the rpm log is a plant-only variant: the static fit takes a logged velocity for its
# plateaus, and this one (trapezoid_velocity) oscillates with the encoder's quantisation
@pytest.mark.parametrize("variant", _variants(skip=("rpm-speed",)))
def test_static_fit_of_each_vendor_file_equals_the_clean_si_fit(short_static, tmp_path, variant):
    build, kind = BUILDERS[variant]
    ref = clean_reference(tmp_path, short_static, kind)
    got, caught = _read(build(tmp_path, short_static))
    assert caught == []
    assert_same_samples(ref, got)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sigma2 = viscous - C is poorly identifiable here
        assert_same_fit(fit_static(ref), fit_static(got))


def test_the_tolerance_sees_a_clock_one_sample_off_and_a_unit_slightly_wrong(short_plant,
                                                                           tmp_path):  # fmt: skip
    # the comparison is not vacuous: errors a reader could make fail it by far
    ref = fit_plant(clean_reference(tmp_path, short_plant, "si"))
    late = replace(short_plant, command=np.r_[short_plant.command[:1], short_plant.command[:-1]])
    got = fit_plant(late)
    with pytest.raises(AssertionError):
        assert_same_fit(ref, got)
    # a clock one sample off moves C by more than its standard error
    assert abs(got["C"].value - ref["C"].value) > ref["C"].stderr
    # a gain off by 2 ppm (25.40005 mm/in for 25.4) is beyond the tolerance too
    wrong = replace(short_plant, position=short_plant.position * (25.4 / 25.40005))
    with pytest.raises(AssertionError):
        assert_same_fit(ref, fit_plant(wrong))


def test_the_clean_si_file_reads_back_exactly(short_plant, tmp_path):
    # %.17g round-trips float64: the clean record is the experiment, bit for bit
    got = load_data(si_file(tmp_path, short_plant))
    for name in ("time", "position", "command"):
        np.testing.assert_array_equal(getattr(got, name), getattr(short_plant, name))
    assert got.metadata["experiment"] == "plant"


# --- what each variant tells about how it was read ------------------------------------------


def _file_entry(data, k=0):
    return data.provenance["files"][k]


def test_daq_export_is_read_without_a_header_and_its_gains_are_stated(short_plant, tmp_path):
    got, _ = _read(BUILDERS["daq-export"][0](tmp_path, short_plant))
    entry = _file_entry(got)
    assert "4 columns, no header row, data from line 5" in entry["layout"]
    assert entry["columns"] == {"time": "#1", "position": "#4", "force": "#2"}
    force = entry["conversions"]["force"]
    assert (force["unit"], force["scale"], force["factor"], force["to"]) == (
        "V", "-200 N/V", -200.0, "N")  # fmt: skip
    assert entry["conversions"]["position"]["factor"] == pytest.approx(5e-4, rel=1e-15)
    assert got.command is None  # force instead of command


def test_drive_trace_takes_its_units_from_the_units_row(short_plant, tmp_path):
    got, _ = _read(BUILDERS["drive-trace"][0](tmp_path, short_plant))
    entry = _file_entry(got)
    assert "a names row and a units row, data from line 6" in entry["layout"]
    conv = entry["conversions"]
    assert conv["time"]["unit"] == "ms" and conv["time"]["unit_from"] == "the file's label"
    assert conv["position"]["unit"] == "mm" and conv["position"]["factor"] == 1e-3
    # "Servo command" is no unit: the command is taken as logged, in V
    assert "command" not in conv


def test_rpm_speed_gives_the_position_integrated_and_says_so(short_plant, tmp_path):
    got, caught = _read(rpm_speed(tmp_path, short_plant))
    # the derived position is the encoder's, from 0 m: the trapezoidal integral of a
    # velocity consistent with it (records_helpers.trapezoid_velocity), after rpm x 20 mm/rev
    # and back; n = 2000 rounded terms of |v| Ts <= 5e-5 m each round to < 1e-16 m, so
    # 1e-13 m (a millionth of the 0.1 µm encoder step) is a bound with room
    np.testing.assert_allclose(got.position, short_plant.position - short_plant.position[0],
                               rtol=0, atol=1e-13)  # fmt: skip
    assert got.position[0] == 0.0
    assert caught == [f"record.yaml: no position column: {got.provenance['derived']['position']}"]
    assert "trapezoidal integral of velocity" in got.provenance["derived"]["position"]
    conv = _file_entry(got)["conversions"]["velocity"]
    assert conv["unit"] == "rpm" and conv["scale"] == "20 mm/rev"
    assert conv["factor"] == pytest.approx(0.02 / 60.0, rel=1e-15)
    # the velocity is the logged one, in m/s
    assert got.velocity is not None and np.ptp(got.velocity) < 1.0


def test_an_inverted_rpm_gain_gives_the_same_position(short_plant, tmp_path):
    path = rpm_speed(tmp_path, short_plant)
    text = (tmp_path / "speed.csv").read_text().splitlines()
    lines = text[:2] + [",".join([a, f"{-float(b):.17g}", c])
                        for a, b, c in (line.split(",") for line in text[2:])]  # fmt: skip
    (tmp_path / "speed.csv").write_text("\n".join(lines) + "\n")
    path.write_text(path.read_text().replace("20 mm/rev", "-20 mm/rev"))
    got, _ = _read(path)
    np.testing.assert_allclose(got.position, short_plant.position - short_plant.position[0],
                               rtol=0, atol=1e-13)  # fmt: skip


def test_tare_subtracts_the_mean_over_its_window_and_records_it(short_plant, tmp_path):
    got, _ = _read(tared_load_cell(tmp_path, short_plant))
    tare = _file_entry(got, 1)["tare"]["force"]
    # 90 samples at rest, each 0.37 N of bias: their mean, to the rounding of a sum of 90
    assert tare["samples"] == 90
    assert tare["subtracted"] == pytest.approx(0.37, rel=1e-14)
    assert tare["window"][0] == pytest.approx(0.15, rel=1e-12)
    # the samples at rest lie before the encoder's grid: not in the record
    assert got.time[0] == short_plant.time[0] and len(got) == len(short_plant)


def test_a_tare_without_it_leaves_the_bias(short_plant, tmp_path):
    path = tared_load_cell(tmp_path, short_plant)
    import yaml

    spec = yaml.safe_load(path.read_text())
    del spec["files"][1]["tare"]
    path.write_text(yaml.safe_dump(spec))
    got, _ = _read(path)
    ref = clean_reference(tmp_path, short_plant, "force")
    np.testing.assert_allclose(got.force - ref.force, 0.37, rtol=1e-12)


@pytest.mark.parametrize(("sep", "decimal", "suffix"),
                         [(";", ",", ".csv"), ("\t", ",", ".txt"), (" ", ".", ".dat"),
                          ("\t", ".", ".tsv")])  # fmt: skip
def test_delimiters_and_decimal_commas_read_alike(short_plant, tmp_path, sep, decimal, suffix):
    ref = load_data(si_file(tmp_path, short_plant))
    data = [short_plant.time, short_plant.position, short_plant.command]
    names = sep.join(["time", "position", "command"])
    path = write_rows(tmp_path / f"d{suffix}", ["Recorder 7", names], data, sep=sep,
                      decimal=decimal)  # fmt: skip
    got, caught = _read(path)
    assert caught == []
    for name in ("time", "position", "command"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    assert f"decimal {decimal!r}" in _file_entry(got)["layout"]


def test_inverted_sign_with_the_unit_stated_is_read(short_plant, tmp_path):
    # an inverted SI column with its unit stated (the unit-less one: the inverted-sign variant)
    path = inverted_sign(tmp_path, short_plant)
    write_record(tmp_path, {"path": "neg.csv", "units": {"position": "m"},
                            "scale": {"position": -1}})  # fmt: skip
    got, _ = _read(path)
    np.testing.assert_array_equal(got.position, short_plant.position)
    assert _file_entry(got)["conversions"]["position"]["factor"] == -1.0
