"""Data files (identification/data.py): columns, round trips, and every validation case.

Each case of the table "Checks and their messages" in docs/identification.md
gets its documented message (errors: ``DataError``; warnings: ``DataWarning``,
the data still used).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pandas as pd
import pytest
from text import flat

from servogantry.identification import (
    COLUMNS,
    DataError,
    DataWarning,
    ExperimentData,
    load_data,
    validate_frame,
)

N = 400
TS = 1e-4


def _frame(**changes) -> pd.DataFrame:
    """A valid record: 40 ms of a 50 Hz, 1 µm motion at 10 kHz, SI units."""
    t = np.arange(N) * TS
    df = pd.DataFrame(
        {
            "time": t,
            "position": 1e-6 * np.sin(2 * np.pi * 50 * t),
            "command": 0.1 * np.cos(2 * np.pi * 50 * t),
        }
    )
    for key, value in changes.items():
        df[key] = value
    return df


def _no_warnings(df, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return validate_frame(df, **kw)


def test_valid_frame_passes_silently():
    data = _no_warnings(_frame(), source="ok.csv")
    assert isinstance(data, ExperimentData)
    assert len(data) == N
    # the sample period is the grid's, to rounding of the float time stamps
    assert data.Ts == pytest.approx(TS, rel=1e-12)
    assert data.velocity is None and data.force is None


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip_keeps_columns_values_and_metadata(tmp_path, suffix):
    df = _frame(velocity=2 * np.pi * 50e-6 * np.cos(2 * np.pi * 50 * np.arange(N) * TS))
    data = _no_warnings(df, metadata={"experiment": "plant", "note": [1, 2]})
    path = data.write(tmp_path / f"d{suffix}")
    back = load_data(path)
    for name in ("time", "position", "command", "velocity"):
        # %.17g in CSV and float64 in Parquet are exact
        np.testing.assert_array_equal(getattr(back, name), getattr(data, name), err_msg=name)
    assert back.metadata == {"experiment": "plant", "note": [1, 2]}
    assert back.experiment == "plant"
    assert back.source == path.name


def test_csv_first_line_is_json_metadata(tmp_path):
    path = _no_warnings(_frame(), metadata={"experiment": "static"}).to_csv(tmp_path / "d.csv")
    first = path.read_text().splitlines()[0]
    assert first.startswith("# ") and json.loads(first[2:]) == {"experiment": "static"}
    assert path.read_text().splitlines()[1] == "time,position,command"


def test_hand_written_csv_with_comments_and_no_metadata(tmp_path):
    path = tmp_path / "hand.csv"
    df = _frame()
    path.write_text("# logged on the bench\n" + df.to_csv(index=False))
    data = load_data(path)
    assert data.metadata == {} and len(data) == N


def test_time_index_is_accepted():
    data = _no_warnings(_frame().set_index("time"))
    assert len(data) == N


def test_extra_columns_are_ignored():
    data = _no_warnings(_frame(temperature=21.0))
    assert not hasattr(data, "temperature")


def test_window_selects_time_range():
    data = _no_warnings(_frame())
    part = data.window(0.01, 0.02)
    assert part.time[0] == pytest.approx(0.01) and part.time[-1] < 0.02
    assert len(part) == 100


# --- errors -------------------------------------------------------------------------------------


def test_missing_column_lists_the_allowed_ones():
    with pytest.raises(DataError) as err:
        validate_frame(_frame().drop(columns=["command"]), source="bench.csv")
    msg = flat(err.value)
    # command or force: either drives the fit (position or velocity likewise)
    assert msg == (
        "bench.csv: missing column(s) 'command or force'; required columns: time [s]; "
        "position [m] or velocity [m/s]; command [V] or force [N] (found: time, position)"
    )
    with pytest.raises(DataError) as err:
        validate_frame(_frame().drop(columns=["command", "position"]), source="bench.csv")
    assert "missing column(s) 'position or velocity', 'command or force'; " in flat(err.value)
    with pytest.raises(DataError) as err:
        validate_frame(_frame().drop(columns=["time"]), source="bench.csv")
    assert "missing column(s) 'time'; " in flat(err.value)


def test_too_few_rows():
    with pytest.raises(DataError, match="3 rows; at least 10 samples are needed"):
        validate_frame(_frame().iloc[:3])


@pytest.mark.parametrize(
    ("value", "word"),
    [(np.nan, "NaN"), (np.inf, "inf"), (-np.inf, "inf")],
    ids=["nan", "inf", "-inf"],
)
def test_non_finite_value_names_column_and_row(value, word):
    df = _frame()
    df.loc[17, "position"] = value
    df.loc[30, "position"] = value
    with pytest.raises(DataError) as err:
        validate_frame(df, source="bench.csv")
    assert flat(err.value) == (
        f"bench.csv: column 'position' row 17 is {word} (and 1 more rows): every value must be "
        "finite (no NaN or inf); remove or repair those rows"
    )


def test_non_numeric_value_names_column_and_row():
    df = _frame().astype({"command": object})
    df.loc[5, "command"] = "abc"
    with pytest.raises(DataError, match=r"column 'command' row 5 is not a number \('abc'\)"):
        validate_frame(df)


def test_non_monotonic_time_names_the_row():
    df = _frame()
    df.loc[42, "time"] = df.loc[41, "time"]
    with pytest.raises(DataError) as err:
        validate_frame(df)
    msg = flat(err.value)
    assert "time is not strictly increasing at row 42" in msg
    assert "sort the samples and remove duplicates" in msg


@pytest.mark.parametrize(("factor", "hint"), [(1e3, "milliseconds"), (1e6, "milliseconds")])
def test_time_not_in_seconds(factor, hint):
    df = _frame()
    df["time"] *= factor
    with pytest.raises(DataError) as err:
        validate_frame(df)
    msg = flat(err.value)
    assert "is outside 1e-06 s to 0.01 s (1 MHz to 100 Hz): time must be in seconds" in msg
    assert hint in msg


def test_position_in_millimetres():
    df = _frame()
    df["position"] = np.linspace(0.0, 25.0, N)  # a 25 mm move logged in mm
    with pytest.raises(DataError) as err:
        validate_frame(df)
    assert "position spans 25 over the record, more than 10 m: position must be in metres " in (
        flat(err.value)
    )
    assert "(is it in mm or µm?)" in flat(err.value)


def test_unreadable_and_unknown_files(tmp_path):
    with pytest.raises(DataError, match="no such file"):
        load_data(tmp_path / "missing.csv")
    (tmp_path / "d.xlsx").write_text("time,position,command\n")
    with pytest.raises(DataError, match=r"unknown data format '\.xlsx'; the formats are \.asc, "):
        load_data(tmp_path / "d.xlsx")
    # .txt is text now: a header without data lines is refused as such
    (tmp_path / "d.txt").write_text("time,position,command\n")
    with pytest.raises(DataError, match=r"^d\.txt: no block of numeric data lines found"):
        load_data(tmp_path / "d.txt")
    (tmp_path / "bad.parquet").write_text("not parquet")
    with pytest.raises(DataError, match="cannot read as Parquet"):
        load_data(tmp_path / "bad.parquet")


# --- warnings (the data is used) ----------------------------------------------------------------


def test_uneven_sampling_is_resampled_with_a_warning():
    rng = np.random.default_rng(1)
    t = np.arange(N) * TS + rng.uniform(-0.2, 0.2, N) * TS
    t[0] = 0.0
    df = _frame(time=t, position=1e-6 * np.sin(2 * np.pi * 50 * t))
    with pytest.warns(DataWarning, match="uneven sampling") as rec:
        data = validate_frame(df)
    assert "resampled to a uniform grid at" in flat(rec[0].message)
    assert "by linear interpolation" in flat(rec[0].message)
    # uniform now, at the median period; spacing exact to float rounding of the grid
    np.testing.assert_allclose(np.diff(data.time), data.Ts, rtol=1e-9)
    # interpolating a 50 Hz sine sampled at 10 kHz: error below (pi f Ts)^2 / 2 of 1 µm
    t = data.time
    np.testing.assert_allclose(data.position, 1e-6 * np.sin(2 * np.pi * 50 * t), atol=2e-9)
    assert data.metadata["resampled_from"]["n"] == N


def test_constant_position_warns():
    with pytest.warns(DataWarning, match="position never changes: nothing moved"):
        validate_frame(_frame(position=0.0))


def test_command_in_millivolts_warns():
    df = _frame()
    df["command"] *= 5e4
    with pytest.warns(DataWarning, match=r"command reaches 5000, more than 100 V") as rec:
        validate_frame(df)
    assert "(is it in mV or DAC counts?)" in str(rec[0].message)


def test_force_in_millinewtons_warns():
    with pytest.warns(DataWarning, match=r"force reaches 20000, more than 10000 N.*is it in mN"):
        validate_frame(_frame(force=2e4))


def test_velocity_in_mm_per_s_warns():
    t = np.arange(N) * TS
    v_mm = 1e3 * 2 * np.pi * 50e-6 * np.cos(2 * np.pi * 50 * t)
    with pytest.warns(DataWarning) as rec:
        validate_frame(_frame(velocity=v_mm))
    msg = flat(rec[0].message)
    assert "velocity disagrees with the derivative of position by a factor 1e+03" in msg
    assert "velocity must be in m/s (is it in mm/s, or of opposite sign?)" in msg


def test_consistent_velocity_does_not_warn():
    t = np.arange(N) * TS
    _no_warnings(_frame(velocity=2 * np.pi * 50e-6 * np.cos(2 * np.pi * 50 * t)))


def test_simulation_trace_uses_the_encoder_signal():
    df = _frame()
    df["measured_position"] = df["position"] + 1e-7
    with pytest.warns(DataWarning, match="using its encoder signal 'measured_position'"):
        data = validate_frame(df)
    np.testing.assert_array_equal(data.position, df["measured_position"].to_numpy())


def test_documented_columns():
    assert COLUMNS == {"time": "s", "position": "m", "command": "V", "velocity": "m/s",
                       "force": "N", "reference": "m", "disturbance": "N",
                       "injection": "V"}  # fmt: skip
