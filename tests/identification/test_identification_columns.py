"""Measured data in the user's layout (identification/columns.py, matfile.py).

Spec (docs/identification.md, "Your own measurements"; identification/columns.py):
``columns`` / ``--columns`` maps each documented column to the file's column,
``units`` / ``--units`` gives the unit each is logged in, any unit pint knows,
converted to SI; a unit of another kind (a force in metres, a speed in rpm, which
needs a gain and so a record file) and an unknown unit are errors naming the column;
unknown names, and mapped columns missing from the file, are errors naming the
allowed values. MATLAB ``.mat`` files (v4-v7 with scipy.io; v7.3 with h5py
where installed, else refused with a message) hold one vector per column.
"""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.io import savemat
from text import flat

from servogantry.cli.main import app
from servogantry.identification import COLUMNS, DataError, fit_plant, load_data
from servogantry.identification.columns import column_spec, parse_units

#: The SI and mapped files differ by a unit conversion and back (a rounding
#: of at most 1 ulp per value), so the estimates agree to far better than this
#: (measured: 5e-11 relative at worst; ``abs`` covers the offset F0, about 0).
REL = 1e-9

N = 400
TS = 1e-4


def _record() -> pd.DataFrame:
    """40 ms of a 50 Hz, 1 µm motion at 10 kHz with velocity and force, SI."""
    t = np.arange(N) * TS
    w = 2 * np.pi * 50
    return pd.DataFrame(
        {
            "time": t,
            "position": 1e-6 * np.sin(w * t),
            "command": 0.1 * np.cos(w * t),
            "velocity": 1e-6 * w * np.cos(w * t),
            "force": 1.0 * np.cos(w * t),
        }
    )


def _write_csv(path, frame: pd.DataFrame):
    frame.to_csv(path, index=False, float_format="%.17g")
    return path


def _mapped(frame: pd.DataFrame) -> pd.DataFrame:
    """The same samples in ms, mm, mV, mm/s and mN under other names, plus a stray column."""
    out = pd.DataFrame({"t": frame["time"] * 1e3, "pos": frame["position"] * 1e3})
    out["u"] = frame["command"] * 1e3
    if "velocity" in frame:
        out["v"] = frame["velocity"] * 1e3
        out["f"] = frame["force"] * 1e3
    out["other"] = 1.0
    return out


MAP = "time=t,position=pos,command=u"
UNITS_TEXT = "time=ms,position=mm,command=mV"


def _estimates(report) -> dict[str, float]:
    return {name: e.value for name, e in report.estimates.items()}


def _assert_same_estimates(a, b):
    assert a.keys() == b.keys()
    for name in a:
        assert b[name] == pytest.approx(a[name], rel=REL, abs=1e-12), name


# --- parsing -------------------------------------------------------------------------


def test_text_and_mapping_forms_parse_alike(tmp_path):
    text = column_spec(" Time = t , position=pos,command=u", "position=µm,time=μs")
    mapping = column_spec({"time": "t", "position": "pos", "command": "u"},
                          {"position": "µm", "time": "μs"})  # fmt: skip
    assert text == mapping
    # the units are kept as written: pint reads them when the file is converted
    assert text.units == {"position": "µm", "time": "μs"}
    assert parse_units("velocity=µm/s") == {"velocity": "µm/s"}


@pytest.mark.parametrize("micro", ["µ", "μ", "u"], ids=["micro-sign", "greek-mu", "u"])
def test_every_spelling_of_micro_converts_alike(tmp_path, micro):
    si = _record()[["time", "position", "command"]]
    scaled = si.assign(time=si["time"] * 1e6, position=si["position"] * 1e6)
    units = f"time={micro}s,position={micro}m"
    got = load_data(_write_csv(tmp_path / "d.csv", scaled), units=units)
    np.testing.assert_allclose(got.time, si["time"], rtol=3e-16, atol=0)
    np.testing.assert_allclose(got.position, si["position"], rtol=3e-16, atol=0)


@pytest.mark.parametrize(
    "units",
    ["position=inch", "position=in", "position=ft", "position=nm", "time=min", "time=µs",
     "force=kN", "force=lbf", "command=kV", "velocity=km/h", "velocity=in/s"],
)  # fmt: skip
def test_any_pint_unit_of_the_columns_kind_is_accepted(units):
    name, unit = units.split("=")
    assert parse_units(units) == {name: unit}


@pytest.mark.parametrize(
    ("units", "factor"),
    [("position=inch", 0.0254), ("position=in", 0.0254), ("force=kN", 1e3), ("time=µs", 1e-6),
     ("velocity=in/s", 0.0254), ("command=mV", 1e-3)],
)  # fmt: skip
def test_pint_units_convert_to_si(tmp_path, units, factor):
    name, unit = units.split("=")
    si = _record()
    logged = si.assign(**{name: si[name] / factor})
    got = load_data(_write_csv(tmp_path / "d.csv", logged), units=units)
    # x / factor printed with 17 digits, read and multiplied by pint's factor: a few ulps
    np.testing.assert_allclose(getattr(got, name), si[name], rtol=5e-16, atol=0)
    conv = got.provenance["files"][0]["conversions"][name]
    assert conv["unit"] == unit and conv["factor"] == pytest.approx(factor, rel=1e-15)


def test_rpm_is_refused_without_a_gain():
    # rpm is an angular speed: to m/s only with the travel per revolution (a record's scale)
    with pytest.raises(DataError) as err:
        parse_units("velocity=rpm")
    assert str(err.value) == (
        "units: velocity='rpm': unit 'rpm' gives rpm, which is not m/s ([length] / [time]); an "
        "angle is left over: give the travel per revolution, e.g. '20 mm/rev'"
    )


@pytest.mark.parametrize(
    ("units", "si"),
    [
        ("force=m", "N ([mass] * [length] / [time] ** 2)"),
        ("time=mm", "s ([time])"),
        ("position=s", "m ([length])"),
        ("command=N", "V ([mass] * [length] ** 2 / [time] ** 3 / [current])"),
        ("velocity=m", "m/s ([length] / [time])"),
        ("position=MM", "m ([length])"),  # units are case-sensitive: MM is not mm
    ],
)
def test_a_unit_of_the_wrong_kind_is_refused_naming_the_column(units, si):
    name, unit = units.split("=")
    with pytest.raises(DataError) as err:
        parse_units(units)
    assert str(err.value).startswith(f"units: {name}={unit!r}: unit {unit!r} gives {unit}, "
                                     f"which is not {si}")  # fmt: skip


def test_an_unknown_unit_is_refused_naming_the_column():
    with pytest.raises(DataError) as err:
        parse_units("position=bananas")
    assert str(err.value) == (
        "units: position='bananas': unit: 'bananas' is not a unit pint knows ('bananas' is not "
        "defined in the unit registry)"
    )


@pytest.mark.parametrize(
    ("columns", "units", "message"),
    [
        ("tme=t", None, "'tme' is not a documented column; the columns are time, position, "
                        "command, velocity, force"),
        (None, "length=mm", "'length' is not a documented column"),
        ("time=t,time=s", None, "'time' is given twice ('t' and 's')"),
        ("time=t,position=t", None, "'time' and 'position' are both mapped to 't'"),
        ("time:t", None, "entry 1 ('time:t') is not name=column"),
        ("time=", None, "'time' has an empty value"),
        (None, 3, "must be text like"),
    ],
)  # fmt: skip
def test_bad_column_map_or_units_is_an_error_naming_it(columns, units, message):
    with pytest.raises(DataError) as err:
        column_spec(columns, units)
    assert message in str(err.value)


# --- CSV --------------------------------------------------------------------------------


def test_mapped_columns_and_units_load_as_the_si_values(tmp_path):
    si = _record()
    _write_csv(tmp_path / "si.csv", si)
    _write_csv(tmp_path / "mapped.csv", _mapped(si))
    ref = load_data(tmp_path / "si.csv")
    got = load_data(
        tmp_path / "mapped.csv",
        columns=MAP + ",velocity=v,force=f",
        units=UNITS_TEXT + ",velocity=mm/s,force=mN",
    )
    for name in COLUMNS:
        if getattr(ref, name) is None:  # a closed-loop record's columns: not in this one
            assert getattr(got, name) is None, name
            continue
        # x * 1e3 printed with 17 digits, read and divided by 1e3: within 1 ulp
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=3e-16, atol=0,
                                   err_msg=name)  # fmt: skip


def test_units_without_a_map_convert_the_documented_columns(tmp_path):
    si = _record()[["time", "position", "command"]]
    scaled = si.assign(time=si["time"] * 1e6, position=si["position"] * 1e9)
    got = load_data(_write_csv(tmp_path / "d.csv", scaled), units="time=us,position=nm")
    np.testing.assert_allclose(got.time, si["time"], rtol=3e-16, atol=0)
    np.testing.assert_allclose(got.position, si["position"], rtol=3e-16, atol=0)
    # unconverted, and unmapped names are looked up as they are
    np.testing.assert_array_equal(got.command, si["command"])


def test_plant_fit_of_the_mapped_mm_ms_file_equals_the_si_file(plant_data, tmp_path):
    si = plant_data.to_frame()
    plant_data.to_csv(tmp_path / "si.csv")
    _write_csv(tmp_path / "mapped.csv", _mapped(si))
    ref = fit_plant(load_data(tmp_path / "si.csv"))
    got = fit_plant(load_data(tmp_path / "mapped.csv", experiment="plant", columns=MAP,
                              units=UNITS_TEXT))  # fmt: skip
    _assert_same_estimates(_estimates(ref), _estimates(got))
    # and the fit is a fit: the true inertia of the virtual stage, to 0.1 %
    assert got["M"].value == pytest.approx(plant_data.metadata["true"]["axis"]["M"], rel=1e-3)


def test_mapped_column_missing_from_the_file_is_an_error_listing_its_columns(tmp_path):
    path = _write_csv(tmp_path / "d.csv", _mapped(_record()))
    with pytest.raises(DataError) as err:
        load_data(path, columns="time=t,position=x,command=u", units=UNITS_TEXT)
    assert flat(str(err.value)) == flat(
        "d.csv: no column 'x' for position (columns: t, pos, u, v, f, other); map it with "
        "--columns position=COLUMN (#N for the N-th column)"
    )


def test_unmapped_required_column_missing_is_the_usual_missing_column_error(tmp_path):
    path = _write_csv(tmp_path / "d.csv", _mapped(_record()))
    with pytest.raises(DataError, match=r"missing column\(s\) 'command or force'; required col"):
        load_data(path, columns="time=t,position=pos", units="time=ms,position=mm")


def test_unit_for_a_column_the_file_lacks_is_an_error(tmp_path):
    path = _write_csv(tmp_path / "d.csv", _record()[["time", "position", "command"]])
    with pytest.raises(DataError) as err:
        load_data(path, units="force=mN")
    assert str(err.value) == (
        "d.csv: no column 'force' for force (columns: time, position, command); map it with "
        "--columns force=COLUMN (#N for the N-th column)"
    )


def test_non_numeric_value_in_a_converted_column_names_its_line(tmp_path):
    frame = _mapped(_record()).astype({"pos": object})
    frame.loc[5, "pos"] = "abc"
    path = _write_csv(tmp_path / "d.csv", frame)
    # the header is line 1, row 0 line 2: row 5 is line 7, as an editor shows it
    assert path.read_text().splitlines()[7 - 1].split(",")[1] == "abc"
    with pytest.raises(DataError) as err:
        load_data(path, columns=MAP, units=UNITS_TEXT)
    assert str(err.value) == (
        "d.csv: line 7, column 'pos' has 'abc': expected a number (decimal '.')"
    )


@pytest.mark.parametrize(
    ("units", "message"),
    [("time=m", "which is not s"), ("time=bananas", "is not a unit pint knows")],
)
def test_bad_map_fails_before_the_file_is_read(tmp_path, units, message):
    # the file does not exist: the map's error comes first
    with pytest.raises(DataError, match=message):
        load_data(tmp_path / "absent.csv", units=units)


# --- MATLAB ------------------------------------------------------------------------------


def test_mat_file_gives_the_same_estimates_as_the_csv(plant_data, tmp_path):
    plant_data.to_csv(tmp_path / "plant.csv")
    si = plant_data.to_frame()
    # MATLAB-style: column vectors, other names, a scalar and a text variable beside them
    savemat(tmp_path / "plant.mat", {
        "t": si["time"].to_numpy()[:, None], "y": si["position"].to_numpy(),
        "u": si["command"].to_numpy(), "Ts": 1e-4, "note": "run 1",
    })  # fmt: skip
    ref = load_data(tmp_path / "plant.csv")
    got = load_data(
        tmp_path / "plant.mat", experiment="plant", columns="time=t,position=y,command=u"
    )
    for name in ("time", "position", "command"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    assert got.source == "plant.mat"
    # float64 stored exactly in both files: identical data, identical fit
    _assert_same_estimates(_estimates(fit_plant(ref)), _estimates(fit_plant(got)))


def test_mat_file_with_documented_names_and_units_needs_no_map(tmp_path):
    si = _record()
    savemat(tmp_path / "d.mat", {"time": si["time"].to_numpy() * 1e3,
                                 "position": si["position"].to_numpy().astype(np.float32),
                                 "command": si["command"].to_numpy()})  # fmt: skip
    got = load_data(tmp_path / "d.mat", units="time=ms")
    np.testing.assert_allclose(got.time, si["time"], rtol=3e-16, atol=0)
    # single precision is read, to its precision
    np.testing.assert_allclose(got.position, si["position"], rtol=1e-7, atol=0)
    assert got.velocity is None


@pytest.mark.parametrize(
    ("variables", "message"),
    [
        # command is one of command or force: the usual missing-column error
        ({"time": np.arange(20.0), "position": np.zeros(20)},
         "missing column(s) 'command or force'; required columns: time [s]; position [m] or "
         "velocity [m/s]; command [V] or force [N] (found: time, position)"),
        ({"time": np.arange(20.0), "position": np.zeros((20, 2)), "command": np.zeros(20)},
         "variable 'position' (column 'position') is 20x2 double: must be a real numeric vector"),
        ({"time": np.arange(20.0), "position": "abc", "command": np.zeros(20)},
         "variable 'position' (column 'position') is text: must be a real numeric vector"),
        ({"time": np.arange(20.0), "position": np.zeros(19), "command": np.zeros(20)},
         "the column vectors differ in length (time: 20, position: 19, command: 20)"),
    ],
)  # fmt: skip
def test_bad_mat_variables_are_errors_naming_them(tmp_path, variables, message):
    savemat(tmp_path / "d.mat", variables)
    with pytest.raises(DataError) as err:
        load_data(tmp_path / "d.mat")
    assert message in str(err.value)
    assert str(err.value).startswith("d.mat: ")


def test_a_file_that_is_not_mat_is_refused(tmp_path):
    path = tmp_path / "d.mat"
    path.write_text("time,position,command\n" + "0,0,0\n" * 50)
    with pytest.raises(DataError, match=r"^d\.mat: (not a MATLAB \.mat file|cannot read as a)"):
        load_data(path)


def _fake_v73(path):
    """The 128-byte header MATLAB writes before the HDF5 data of a v7.3 file."""
    text = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5"
    path.write_bytes(text.ljust(116, b" ") + b"\0" * 8 + b"\x00\x02IM" + b"\0" * 384)
    return path


def test_v73_mat_without_h5py_is_refused_clearly(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "h5py", None)  # import h5py fails, installed or not
    path = _fake_v73(tmp_path / "run.mat")
    with pytest.raises(DataError) as err:
        load_data(path)
    assert flat(str(err.value)) == flat(
        "run.mat: a MATLAB v7.3 (HDF5) .mat file, which needs the optional package h5py: "
        "install it (pip install h5py), or save the file as v7 in MATLAB (save(..., '-v7'))"
    )


def test_v73_mat_is_read_with_h5py(tmp_path):
    import h5py  # a test dependency (pyproject: test extras)

    si = _record()
    path = tmp_path / "run.mat"
    with h5py.File(path, "w", userblock_size=512) as f:
        for name in ("time", "position", "command"):
            ds = f.create_dataset(name, data=si[name].to_numpy()[None, :])  # MATLAB: 1 x n
            ds.attrs["MATLAB_class"] = np.bytes_("double")
    with path.open("r+b") as fh:  # the MATLAB header in the user block
        fh.write(_fake_v73(tmp_path / "hdr").read_bytes()[:128])
    got = load_data(path)
    for name in ("time", "position", "command"):
        np.testing.assert_array_equal(getattr(got, name), si[name].to_numpy(), err_msg=name)


# --- command line ------------------------------------------------------------------------


def _axis(path) -> dict:
    return yaml.safe_load(path.read_text())["axis"]


def test_cli_identify_with_columns_and_units_writes_the_si_parameters(runner, plant_data,
                                                                      tmp_path):  # fmt: skip
    plant_data.to_csv(tmp_path / "si.csv")
    _write_csv(tmp_path / "mapped.csv", _mapped(plant_data.to_frame()))
    done = runner.invoke(app, ["identify", "plant", str(tmp_path / "si.csv"), "--no-figures",
                               "--out", str(tmp_path / "si.yaml")])  # fmt: skip
    assert done.exit_code == 0, done.output
    done = runner.invoke(app, ["identify", "plant", str(tmp_path / "mapped.csv"), "--no-figures",
                               "--columns", MAP, "--units", UNITS_TEXT,
                               "--out", str(tmp_path / "mapped.yaml")])  # fmt: skip
    assert done.exit_code == 0, done.output
    ref, got = _axis(tmp_path / "si.yaml"), _axis(tmp_path / "mapped.yaml")
    assert set(got) >= {"M", "C", "K"}
    for key in ("M", "C", "K"):
        assert got[key] == pytest.approx(ref[key], rel=REL), key


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--units", "time=m"], "--units: time='m': unit 'm' gives m, which is not s ([time])"),
        (["--units", "velocity=rpm"], "--units: velocity='rpm': unit 'rpm' gives rpm, which is "
                                      "not m/s ([length] / [time]); an angle is left over"),
        (["--columns", "tim=t"], "--columns: 'tim' is not a documented column"),
        (["--columns", "time=t,position=x,command=u", "--units", "time=ms"],
         "d.csv: no column 'x' for position (columns: t, pos, u, v, f, other)"),
    ],
)  # fmt: skip
def test_cli_bad_columns_or_units_exit_2_with_the_message(runner, tmp_path, args, message):
    path = _write_csv(tmp_path / "d.csv", _mapped(_record()))
    done = runner.invoke(app, ["identify", "plant", str(path), "--no-figures",
                               "--out", str(tmp_path / "p.yaml"), *args])  # fmt: skip
    assert done.exit_code == 2, done.output
    assert message in flat(done.output)
    assert not (tmp_path / "p.yaml").exists()
