"""Simulated records written the way vendors' tools write them (shared by tests/records).

A short virtual experiment (:func:`plant_record`, :func:`static_record`) is the
truth; the builders below write it as a DAQ export, a drive's trace, two
loggers on two clocks, inches, inverted gains, rpm, semicolons with decimal
commas, tabs, TDMS, MDF 4, Parquet or MATLAB, each with the record file
(``record.yaml``) that describes it. Every number is written with ``%.17g``,
which round-trips a float64 exactly, so a file differs from the clean SI
record only by the unit conversions it was written with and read back with:
a few ulps per value.

In a module of its own, under a name no other test folder uses, so that the
test files import it by name (``pythonpath = ["tests"]``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from servogantry import LuGre
from servogantry.identification import (
    ExperimentData,
    FitReport,
    PlantExperiment,
    StaticExperiment,
    load_data,
    run_plant_experiment,
    run_static_experiment,
)

#: A 1 s multisine at 2 kHz (2000 samples; the fade-in dropped, the record starts at 0.2 s).
PLANT = PlantExperiment(f_min=1.0, f_max=20.0, n_tones=8, periods=1, fade_time=0.2, Ts=5e-4)
#: Six speeds both ways at 2 kHz (about 21 000 samples). Plateaus of 0.3 s, not the
#: default 0.15 s: at 2 kHz the fit's 200 samples after its 50 ms of settling take
#: 0.15 s, which a 0.15 s plateau with its transitions does not hold (only the slow,
#: travel-limited plateaus and the fastest would be usable: three speeds, too few for
#: the curve's four parameters).
STATIC = StaticExperiment(n_speeds=6, Ts=5e-4, min_duration=0.3)
#: Viscous friction on top of the plant's C, as in the identification tests.
FRICTION = LuGre(sigma2=0.4)
#: The true K_F K_u of the virtual stage (Axis() defaults) [N/V]: force = K_FKU x command.
K_FKU = 10.0

#: How closely the fits of two files that hold the same samples (to a few ulps) agree:
#: ``|got - ref| <= REL |ref| + SE_FRACTION x standard error``. The fit is iterative:
#: ``scipy.optimize.least_squares`` stops when a step is below ``xtol = 1e-8`` of the
#: parameters, so data that differ by rounding give estimates that differ by about that
#: (measured: 2e-8 relative at worst, the viscous C of a force-only fit, which is 4e-8 of
#: its standard error; 4e-7 of a standard error at worst over all estimates, F0 included,
#: which is about 0 and so has no relative scale). A clock off by one sample moves C by
#: more than a standard error and a gain off by 2 ppm fails the tolerance too
#: (test_records_vendor_files.py shows both).
REL = 1e-8
SE_FRACTION = 1e-5
#: Sample-level agreement: a unit conversion there and back is within 2 ulps of each
#: value (rtol); the mean a tare subtracts, the sum of an integrated velocity and the
#: interpolation between two loggers whose stamps agree to a few ulps (neighbour weights
#: < 1e-11) stay below SAMPLE_ATOL of a signal's range (atol; measured: 4e-13 at worst, the
#: load cell interpolated onto the encoder's 9 s grid).
SAMPLE_RTOL = 1e-15
SAMPLE_ATOL = 1e-11


def assert_same_samples(ref: ExperimentData, got: ExperimentData) -> None:
    """Every column of ``got`` equal to ``ref``'s (SAMPLE_RTOL, SAMPLE_ATOL x range)."""
    for name in ("time", "position", "command", "force"):
        a, b = getattr(ref, name), getattr(got, name)
        assert (a is None) == (b is None), name
        if a is not None:
            np.testing.assert_allclose(b, a, rtol=SAMPLE_RTOL, atol=SAMPLE_ATOL * np.ptp(a),
                                       err_msg=name)  # fmt: skip


# --- the simulated truth ---------------------------------------------------------------


def plant_record() -> ExperimentData:
    """The short plant experiment (time, measured position, command)."""
    return run_plant_experiment(PLANT, friction=FRICTION)


def static_record() -> ExperimentData:
    """The short static experiment (time, measured position, command)."""
    return run_static_experiment(STATIC, friction=FRICTION)


def force_record(data: ExperimentData) -> ExperimentData:
    """The same record with a load cell instead of the command: force = K_F K_u u [N]."""
    return replace(data, command=None, force=K_FKU * data.command)


def zeroed_record(data: ExperimentData) -> ExperimentData:
    """The same record with the position starting at 0 m (as a position integrated from
    a velocity does: the absolute position is unknown)."""
    return replace(data, position=data.position - data.position[0])


def trapezoid_velocity(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The velocity whose trapezoidal integral passes through every sample of ``y``.

    ``v[k+1] = 2 (y[k+1] - y[k]) / (t[k+1] - t[k]) - v[k]``, from the first difference:
    the one velocity, linear between samples, that is exactly consistent with the encoder
    (a drive that integrates its speed log with the trapezoidal rule gets the encoder
    back). The quantisation of ``y`` shows as a bounded oscillation at the Nyquist rate.
    """
    v = np.empty_like(y)
    v[0] = (y[1] - y[0]) / (t[1] - t[0])
    dy = np.diff(y) / np.diff(t)
    for k in range(y.size - 1):
        v[k + 1] = 2.0 * dy[k] - v[k]
    return v


# --- fits and their comparison ---------------------------------------------------------


def assert_same_fit(ref: FitReport, got: FitReport, rel: float = REL) -> None:
    """The same samples used and every estimate equal to ``rel`` (module constants)."""
    assert got.n_used == ref.n_used
    assert got.estimates.keys() == ref.estimates.keys()
    for name, e in ref.estimates.items():
        value = got.estimates[name].value
        tol = rel * abs(e.value) + (SE_FRACTION * e.stderr if math.isfinite(e.stderr) else 0.0)
        assert abs(value - e.value) <= tol, (name, value, e.value, (value - e.value) / e.value)


# --- writing files ---------------------------------------------------------------------


def write_rows(
    path: Path,
    head: list[str],
    columns: list[np.ndarray],
    *,
    sep: str = ",",
    decimal: str = ".",
    newline: str = "\n",
) -> Path:
    """``head`` lines, then one line per sample of ``columns`` (``%.17g``)."""
    lines = list(head)
    for row in zip(*columns, strict=True):
        text = sep.join(f"{x:.17g}" for x in row)
        lines.append(text.replace(".", decimal) if decimal != "." else text)
    path.write_text(newline.join(lines) + newline, encoding="utf-8", newline="")
    return path


def write_record(folder: Path, *files: dict, name: str = "record.yaml") -> Path:
    """A record file listing ``files`` (FileSpec mappings)."""
    path = folder / name
    path.write_text(yaml.safe_dump({"files": list(files)}, sort_keys=False))
    return path


def si_file(folder: Path, data: ExperimentData, name: str = "si.csv") -> Path:
    """The clean SI record as servogantry writes it (documented columns, ``# {json}`` line)."""
    return data.write(folder / name)


# --- vendor-style variants -------------------------------------------------------------
# Each builder writes a variant of ``data`` into ``folder`` and returns its record file;
# BUILDERS says which clean record it must fit like: "si" (the data), "force" (its
# force_record) or "zeroed" (its zeroed_record).


def daq_export(folder: Path, data: ExperimentData) -> Path:
    """A DAQ's export: four metadata lines as wide as the data, no header row.

    Each channel comes with its own time column; the load cell (``Force``) and the
    encoder's analog output (``Input 1``) are logged in volts, converted by the
    record's gains: ``-200 N/V`` (the load cell pushes back) and ``0.5 mm/V``.
    """
    t, f = data.time, K_FKU * data.command
    stamp = "2020-03-16 17:04:51"
    head = [
        f"Timestamp,{stamp},Timestamp,{stamp}",
        f"Interval,{data.Ts:.6g},Interval,{data.Ts:.6g}",
        'Channel name,"Force",Channel name,"Input 1"',
        'Unit,"V",Unit,"V"',
    ]
    write_rows(folder / "daq.csv", head, [t, f / -200.0, t, data.position / 0.5e-3])
    return write_record(folder, {
        "path": "daq.csv",
        "columns": {"time": "#1", "force": "#2", "position": "#4"},
        "units": {"force": "V", "position": "V"},
        "scale": {"force": "-200 N/V", "position": "0.5 mm/V"},
    })  # fmt: skip


def drive_trace(folder: Path, data: ExperimentData) -> Path:
    """A servo drive's trace: three short metadata lines, a names row, a row of labels
    (``ms``, ``mm``: units pint reads; ``Servo command``: not one, so SI), time in ms."""
    head = [
        "Title,Graph data",
        "Date,2020/03/16 17:04:51",
        f"Sampling cycle,{data.Ts * 1e3:g},ms",
        "Time,Motor position,Analog 1,Motor speed",
        "ms,mm,Servo command,Servo motor speed",
    ]
    speed = np.gradient(data.position, data.time) / 0.02 * 60.0  # rpm, not used here
    write_rows(folder / "drive.csv", head,
               [data.time * 1e3, data.position * 1e3, data.command, speed])  # fmt: skip
    return write_record(folder, {
        "path": "drive.csv",
        "columns": {"time": "Time", "position": "Motor position", "command": "Analog 1"},
    })  # fmt: skip


def inches(folder: Path, data: ExperimentData) -> Path:
    """A US bench: the position in inches, named columns with their units in brackets."""
    write_rows(folder / "bench.csv", ["Time [s],Position [in],Command [V]"],
               [data.time, data.position / 0.0254, data.command])  # fmt: skip
    return write_record(folder, {
        "path": "bench.csv",
        "columns": {"time": "Time [s]", "position": "Position [in]", "command": "Command [V]"},
        "units": {"position": "in"},
    })  # fmt: skip


def inverted_sign(folder: Path, data: ExperimentData) -> Path:
    """An encoder counting the other way: the file holds -position [m], ``scale: "-1"``."""
    write_rows(folder / "neg.csv", ["time,position,command"],
               [data.time, -data.position, data.command])  # fmt: skip
    return write_record(folder, {"path": "neg.csv", "scale": {"position": "-1"}})


def inverted_sign_in_metres(folder: Path, data: ExperimentData) -> Path:
    """The same with the logged unit stated: ``units: {position: m}``, ``scale: "-1"``."""
    write_rows(folder / "neg.csv", ["time,position,command"],
               [data.time, -data.position, data.command])  # fmt: skip
    return write_record(folder, {"path": "neg.csv", "units": {"position": "m"},
                                 "scale": {"position": "-1"}})  # fmt: skip


def inverted_inches(folder: Path, data: ExperimentData) -> Path:
    """Inches counted the other way: the gain ``-25.4 mm/in`` on a column logged in in."""
    write_rows(folder / "neg_in.csv", ["t,x,u"],
               [data.time, -data.position / 0.0254, data.command])  # fmt: skip
    return write_record(folder, {
        "path": "neg_in.csv",
        "columns": {"time": "t", "position": "x", "command": "u"},
        "units": {"position": "in"},
        "scale": {"position": "-25.4 mm/in"},
    })  # fmt: skip


def rpm_speed(folder: Path, data: ExperimentData) -> Path:
    """A drive logging only the motor speed in rpm of a 20 mm/rev ball screw (the
    position is integrated from it; :func:`trapezoid_velocity`)."""
    v = trapezoid_velocity(data.time, data.position)
    write_rows(folder / "speed.csv", ["Time,Speed,Analog 1", "ms,r/min,V"],
               [data.time * 1e3, v / 0.02 * 60.0, data.command])  # fmt: skip
    return write_record(folder, {
        "path": "speed.csv",
        "columns": {"time": "Time", "velocity": "Speed", "command": "#3"},
        "units": {"velocity": "rpm"},
        "scale": {"velocity": "20 mm/rev"},
    })  # fmt: skip


def semicolon_decimal_comma(folder: Path, data: ExperimentData) -> Path:
    """A German locale: ``;`` separated, decimal comma, a metadata line, names and units."""
    head = ["Messung;16.03.2020 17:04", "Zeit;Weg;Spannung", "s;mm;V"]
    write_rows(folder / "messung.csv", head,
               [data.time, data.position * 1e3, data.command], sep=";", decimal=",")  # fmt: skip
    return write_record(folder, {
        "path": "messung.csv",
        "columns": {"time": "Zeit", "position": "Weg", "command": "Spannung"},
    })  # fmt: skip


def tab_separated(folder: Path, data: ExperimentData) -> Path:
    """A tab-separated export with Windows line ends and a units row in µm and µs."""
    head = ["time\tposition\tcommand", "µs\tµm\tV"]
    write_rows(folder / "log.tsv", head, [data.time * 1e6, data.position * 1e6, data.command],
               sep="\t", newline="\r\n")  # fmt: skip
    return write_record(folder, {"path": "log.tsv"})


def tdms_waveforms(folder: Path, data: ExperimentData) -> Path:
    """NI TDMS: two waveform channels (time from ``wf_start_offset`` and ``wf_increment``),
    the encoder in µm (``unit_string``), addressed as ``channel`` and ``group/channel``."""
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    wf = {"wf_increment": data.Ts, "wf_start_offset": float(data.time[0]),
          "wf_samples": len(data)}  # fmt: skip
    with TdmsWriter(folder / "run.tdms") as writer:
        writer.write_segment([
            RootObject({"name": "run 1"}),
            GroupObject("Analog", {"rate": 1 / data.Ts}),
            ChannelObject("Analog", "Encoder", data.position * 1e6,
                          properties={**wf, "unit_string": "um"}),
            ChannelObject("Analog", "Drive in", data.command,
                          properties={**wf, "unit_string": "V"}),
        ])  # fmt: skip
    return write_record(folder, {
        "path": "run.tdms", "columns": {"position": "Encoder", "command": "Analog/Drive in"},
    })  # fmt: skip


def mdf4_signals(folder: Path, data: ExperimentData) -> Path:
    """ASAM MDF 4: two signals of one data group, position in mm (channel unit), time
    from the master channel."""
    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    mdf.append([Signal(data.position * 1e3, data.time, name="Lage", unit="mm"),
                Signal(data.command, data.time, name="Stellgroesse", unit="V")])  # fmt: skip
    mdf.save(folder / "run.mf4", overwrite=True)
    mdf.close()
    return write_record(folder, {
        "path": "run.mf4", "columns": {"position": "Lage", "command": "Stellgroesse"},
    })  # fmt: skip


def parquet_table(folder: Path, data: ExperimentData) -> Path:
    """Parquet with other names and the position in µm."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({"t_s": data.time, "pos_um": data.position * 1e6, "u_V": data.command})
    pq.write_table(table, folder / "run.parquet")
    return write_record(folder, {
        "path": "run.parquet",
        "columns": {"time": "t_s", "position": "pos_um", "command": "u_V"},
        "units": {"position": "um"},
    })  # fmt: skip


def matlab_vectors(folder: Path, data: ExperimentData) -> Path:
    """MATLAB: column vectors, time in ms, beside a scalar and a text variable."""
    from scipy.io import savemat

    savemat(folder / "run.mat", {
        "t": data.time[:, None] * 1e3, "y": data.position[:, None], "u": data.command,
        "Ts": data.Ts, "note": "run 1",
    })  # fmt: skip
    return write_record(folder, {
        "path": "run.mat", "columns": {"time": "t", "position": "y", "command": "u"},
        "units": {"time": "ms"},
    })  # fmt: skip


def tared_load_cell(folder: Path, data: ExperimentData) -> Path:
    """The encoder on the DAQ (the grid) and a load cell on its own logger: started
    50 ms before the experiment (at rest, reading its bias of 0.37 N), clock from 0,
    ``offset: 0.15`` s; the tare window over the samples at rest removes the bias."""
    t0, Ts, bias = float(data.time[0]), data.Ts, 0.37
    write_rows(folder / "encoder.csv", ["time,position"], [data.time, data.position])
    rest = 100  # samples at rest before the experiment
    force = np.r_[np.zeros(rest), K_FKU * data.command] + bias
    clock = np.arange(force.size) * Ts  # the logger's own clock: 0 at its start
    write_rows(folder / "cell.csv", ["t [s],F [V]"], [clock, force / -200.0])
    offset = t0 - rest * Ts
    return write_record(
        folder,
        {"path": "encoder.csv"},
        {
            "path": "cell.csv",
            "columns": {"time": "t [s]", "force": "F [V]"},
            "units": {"force": "V"},
            "scale": {"force": "-200 N/V"},
            "offset": offset,
            # samples 0 to 89 of the 100 at rest (clear of the window's ends)
            "tare": {"force": [offset, offset + (rest - 10.5) * Ts]},
        },
    )


#: Variant -> (builder, the clean record it must fit like).
BUILDERS: dict[str, tuple[Callable[[Path, ExperimentData], Path], str]] = {
    "daq-export": (daq_export, "force"),
    "drive-trace": (drive_trace, "si"),
    "inches": (inches, "si"),
    "inverted-sign": (inverted_sign, "si"),
    "inverted-sign-in-metres": (inverted_sign_in_metres, "si"),
    "inverted-inches": (inverted_inches, "si"),
    "rpm-speed": (rpm_speed, "zeroed"),
    "semicolon-decimal-comma": (semicolon_decimal_comma, "si"),
    "tab-separated": (tab_separated, "si"),
    "tdms": (tdms_waveforms, "si"),
    "mdf4": (mdf4_signals, "si"),
    "parquet": (parquet_table, "si"),
    "matlab": (matlab_vectors, "si"),
    "tared-load-cell": (tared_load_cell, "force"),
}

REFERENCES = {"si": lambda d: d, "force": force_record, "zeroed": zeroed_record}


def clean_reference(folder: Path, data: ExperimentData, kind: str) -> ExperimentData:
    """The clean SI record of ``kind`` written as servogantry writes it and read back."""
    return load_data(si_file(folder, REFERENCES[kind](data), f"clean-{kind}.csv"))
