"""Measured data for identification: the record read, validated, derived.

A record is read by the reading layer (:func:`servogantry.records.read_record`:
a record file, or one CSV/TSV/Parquet/MATLAB/TDMS/MDF file with the
``--columns``/``--units`` shorthand) onto one time grid in SI, then checked here.
Its quantities, SI units:

=========== ====== ======================= ==============================================
column      unit   needed                  meaning
=========== ====== ======================= ==============================================
time        s      yes                     sample instants, strictly increasing
position    m      position or velocity    measured (encoder) position
command     V      command or force        amplifier input ``u`` of eq. (1), as held
velocity    m/s    no                      measured velocity
force       N      no                      actuator force ``K_F K_u u`` if measured
reference   m      no                      position set-point of the loop (validation)
disturbance N      no                      measured force added at the plant (validation)
injection   V      no                      test signal added to the controller output
=========== ====== ======================= ==============================================

Without a position, it is the trapezoidal integral of the velocity from 0 m
(:func:`servogantry.records.integrate`; stated in the metadata under
``derived`` and in a :class:`DataWarning`); without a command the fits use the
measured force. Other columns are ignored. A servogantry CSV's first line
``# {json}`` and a Parquet schema's ``servogantry`` entry are its metadata; how
the record was read is :attr:`ExperimentData.provenance`. :func:`validate_frame` checks, in
this order, each with the message listed in docs/identification.md: missing
columns, too few rows, non-numeric values, NaN/inf (naming column and row),
strictly increasing time, a plausible sample period (seconds), a plausible
position range (metres), then warns about uneven sampling (and resamples), a
constant position, a command beyond 100 V, a force beyond 10 kN and a velocity
column inconsistent with the position. A ``dynamic`` record spans at most 1 mm.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.identification.columns import column_spec
from servogantry.identification.schema import (
    ALTERNATIVES,
    COLUMNS,
    OPTIONAL_COLUMNS,
    REQUIRED_COLUMNS,
    DataError,
)
from servogantry.records import DataWarning, integrate, read_record
from servogantry.simulation.engine.checks import check_work

__all__ = [
    "COLUMNS",
    "OPTIONAL_COLUMNS",
    "REQUIRED_COLUMNS",
    "DataError",
    "DataWarning",
    "ExperimentData",
    "load_data",
    "validate_frame",
]

MIN_ROWS = 10
#: Plausible sample periods [s]: 1 MHz to 100 Hz.
PERIOD_RANGE = (1e-6, 1e-2)
#: Largest plausible position span [m] (stage travel).
MAX_POSITION_SPAN = 10.0
#: Largest plausible position span of a presliding (``dynamic``) record [m].
MAX_PRESLIDING_SPAN = 1e-3
#: Largest plausible amplifier command [V].
MAX_COMMAND = 100.0
#: Largest plausible actuator force [N].
MAX_FORCE = 1e4
#: Relative spread of the sample period tolerated before resampling.
PERIOD_JITTER = 1e-3


def _columns_text() -> str:
    req = ", ".join(f"{c} [{COLUMNS[c]}]" for c in REQUIRED_COLUMNS)
    alt = "; ".join(f"{a} [{COLUMNS[a]}] or {b} [{COLUMNS[b]}]" for a, b in ALTERNATIVES)
    return f"required columns: {req}; {alt}"


@dataclass(frozen=True)
class ExperimentData:
    """One validated record: uniform samples, SI units.

    Parameters
    ----------
    time : array, shape (n,)
        Sample instants [s], uniformly spaced.
    position : array, shape (n,)
        Measured position [m].
    command : array, shape (n,), or None
        Amplifier command ``u`` [V], eq. (1); None when only the force is
        measured.
    velocity : array, shape (n,), optional
        Velocity [m/s].
    force : array, shape (n,), optional
        Measured actuator force ``K_F K_u u`` [N].
    reference : array, shape (n,), optional
        Position set-point the loop followed [m] (closed-loop validation).
    disturbance : array, shape (n,), optional
        Measured force added at the plant [N] (closed-loop validation).
    injection : array, shape (n,), optional
        Test signal added to the controller's output before the clip [V] (validation).
    metadata : dict
        Free-form; virtual experiments store ``experiment``, ``settings``
        and the ``true`` stage here.
    source : str
        Where the data came from (file name), for messages.
    provenance : dict or None
        How it was read: the record's files, checksums and conversions
        (:func:`servogantry.records.read_record`); parameter files carry it.
    """

    time: np.ndarray
    position: np.ndarray
    command: np.ndarray | None
    velocity: np.ndarray | None = None
    force: np.ndarray | None = None
    reference: np.ndarray | None = None
    disturbance: np.ndarray | None = None
    injection: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)
    source: str = "data"
    provenance: dict | None = None

    @property
    def Ts(self) -> float:
        """Sample period [s]."""
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))

    @property
    def experiment(self) -> str | None:
        """The experiment named in the metadata (``plant``, ``static``, ``dynamic``)."""
        return self.metadata.get("experiment")

    def __len__(self) -> int:
        return int(self.time.size)

    def window(self, start: float | None, stop: float | None) -> ExperimentData:
        """The samples with ``start <= time < stop`` [s] (None: open end)."""
        keep = np.ones(self.time.size, dtype=bool)
        if start is not None:
            keep &= self.time >= start - 1e-9 * abs(start)
        if stop is not None:
            keep &= self.time < stop
        cut = {k: getattr(self, k)[keep] for k in ("time", "position")}
        for k in ("command", *OPTIONAL_COLUMNS):
            if getattr(self, k) is not None:
                cut[k] = getattr(self, k)[keep]
        return replace(self, **cut)

    def to_frame(self) -> pd.DataFrame:
        """The documented columns as a DataFrame (optional ones when present)."""
        cols = {k: getattr(self, k) for k in COLUMNS if getattr(self, k) is not None}
        df = pd.DataFrame(cols)
        df.attrs.update(self.metadata)
        return df

    def write(self, path: str | Path) -> Path:
        """Write CSV or Parquet, by the suffix of ``path`` (``.csv``, ``.parquet``)."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix == ".csv":
            return self.to_csv(path)
        if suffix in {".parquet", ".pq"}:
            return self.to_parquet(path)
        raise DataError(f"{path}: unknown data format {suffix!r}; use .csv or .parquet")

    def to_csv(self, path: str | Path) -> Path:
        """Write CSV; the first line is ``# {json metadata}``."""
        path = Path(path)
        with path.open("w", newline="") as fh:
            fh.write("# " + json.dumps(self.metadata) + "\n")
            self.to_frame().to_csv(fh, index=False, float_format="%.17g")
        return path

    def to_parquet(self, path: str | Path) -> Path:
        """Write Parquet; metadata in the schema under ``servogantry``."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = Path(path)
        table = pa.Table.from_pandas(self.to_frame(), preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta[b"servogantry"] = json.dumps(self.metadata).encode()
        pq.write_table(table.replace_schema_metadata(meta), path)
        return path


def load_data(
    path: str | Path, *, experiment: str | None = None, columns: str | dict | None = None,
    units: str | dict | None = None,
) -> ExperimentData:  # fmt: skip
    """Read a record (record file or data file) and validate it.

    Parameters
    ----------
    path : str or Path
        A record file (``.yaml``, :mod:`servogantry.records.spec`) or one data
        file of any format the reading layer knows (CSV, TSV, semicolon text,
        Parquet, MATLAB ``.mat``, TDMS, MDF 4) with the documented columns
        (module docstring) or the ones ``columns`` names.
    experiment : str, optional
        What the data is fitted as, for its unit checks (default: metadata).
    columns : str or dict, optional
        A data file's column map, documented name -> file column (``#N`` for
        the N-th): ``"time=t,position=pos,command=u"`` (:func:`~.columns.parse_columns`).
    units : str or dict, optional
        A data file's logged units, converted to SI: ``"time=ms,position=in"``
        (any unit pint knows); default SI or the file's units row.

    Returns
    -------
    ExperimentData
        Validated, uniformly sampled, SI; ``provenance`` holds how it was read
        (files, checksums, conversions, derived signals).

    Raises
    ------
    DataError
        Unreadable file or record file, bad column map, units or gains, or
        data that fails a check; the message names the file, column (and
        line) and the remedy.

    Warns
    -----
    DataWarning
        Uneven sampling (resampled), a derived position, suspicious units or
        values, a grid cut to the span every file covers.
    """
    spec = column_spec(columns, units)  # bad maps fail before the file is read
    # a servogantry simulation trace: its encoder signal, not the true position
    names = {"position": ("measured_position", "position")}
    record = read_record(path, COLUMNS, columns=spec.columns, units=spec.units, names=names)
    if record.provenance["files"][0]["columns"].get("position") == "measured_position":
        warnings.warn(
            f"{record.source}: looks like a servogantry simulation trace; using its encoder "
            "signal 'measured_position' as position (the true position is not measurable)",
            DataWarning,
            stacklevel=2,
        )
    data = validate_frame(record.to_frame(), source=record.source, metadata=record.metadata,
                          experiment=experiment)  # fmt: skip
    repairs = {k: data.metadata[k] for k in ("derived", "resampled_from") if k in data.metadata}
    return replace(data, provenance={**record.provenance, **repairs})


def _finite_column(df: pd.DataFrame, name: str, source: str) -> np.ndarray:
    values = pd.to_numeric(df[name], errors="coerce")
    bad_text = values.isna() & df[name].notna()
    if bad_text.any():
        row = int(np.flatnonzero(bad_text.to_numpy())[0])
        raise DataError(
            f"{source}: column {name!r} row {row} is not a number ({df[name].iloc[row]!r}): "
            "every value must be numeric"
        )
    arr = values.to_numpy(dtype=np.float64)
    bad = ~np.isfinite(arr)
    if bad.any():
        rows = np.flatnonzero(bad)
        what = "NaN" if np.isnan(arr[rows[0]]) else "inf"
        more = f" (and {rows.size - 1} more rows)" if rows.size > 1 else ""
        raise DataError(
            f"{source}: column {name!r} row {rows[0]} is {what}{more}: every value must be "
            "finite (no NaN or inf); remove or repair those rows"
        )
    return arr


def validate_frame(
    df: pd.DataFrame, *, source: str = "data", metadata: dict | None = None,
    experiment: str | None = None,
) -> ExperimentData:  # fmt: skip
    """Check a table of samples and return :class:`ExperimentData`.

    Parameters
    ----------
    df : pandas.DataFrame
        One row per sample with the documented columns (module docstring);
        a ``time`` index is accepted in place of a ``time`` column. Rows are
        counted from 0 in messages (header excluded).
    source : str
        Name used in messages (e.g. the file name).
    metadata : dict, optional
        Stored as ``ExperimentData.metadata``.
    experiment : str, optional
        ``dynamic``: spans at most 1 mm (default: ``metadata["experiment"]``).

    Returns
    -------
    ExperimentData

    Raises
    ------
    DataError
        Missing columns (listing the allowed ones), fewer than 10 rows,
        non-numeric or non-finite values (naming column and row), time not
        strictly increasing, sample period outside 1 us - 10 ms (time not
        in seconds), position spanning more than 10 m (1 mm if dynamic).

    Warns
    -----
    DataWarning
        Uneven sampling (resampled to the median period by linear
        interpolation), position never changing, ``|command| > 100 V``,
        ``|force| > 10 kN``, velocity disagreeing with the position by more
        than a factor 2.
    """
    meta = dict(metadata or {})
    if "time" not in df.columns and df.index.name == "time":
        df = df.reset_index()
    if "measured_position" in df.columns and "position" in df.columns:
        warnings.warn(
            f"{source}: looks like a servogantry simulation trace; using its encoder signal "
            "'measured_position' as position (the true position is not measurable)",
            DataWarning,
            stacklevel=2,
        )
        df = df.drop(columns=["position"]).rename(columns={"measured_position": "position"})
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    missing += [" or ".join(map(repr, pair)).replace("'", "") for pair in ALTERNATIVES
                if not any(c in df.columns for c in pair)]  # fmt: skip
    if missing:
        raise DataError(
            f"{source}: missing column(s) {', '.join(repr(c) for c in missing)}; "
            f"{_columns_text()} (found: {', '.join(map(str, df.columns)) or 'none'})"
        )
    if len(df) < MIN_ROWS:
        raise DataError(f"{source}: {len(df)} rows; at least {MIN_ROWS} samples are needed")
    present = [c for c in COLUMNS if c in df.columns]
    arrays = {c: _finite_column(df, c, source) for c in present}

    t = arrays["time"]
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0]) + 1
        raise DataError(
            f"{source}: time is not strictly increasing at row {i} ({t[i]!r} s after "
            f"{t[i - 1]!r} s): sort the samples and remove duplicates"
        )
    period = float(np.median(dt))
    lo, hi = PERIOD_RANGE
    if not lo <= period <= hi:
        hint = "milliseconds or microseconds" if period > hi else "a unit other than seconds"
        raise DataError(
            f"{source}: median sample period {period:.6g} s ({1.0 / period:.6g} Hz) is outside "
            f"{lo:g} s to {hi:g} s (1 MHz to 100 Hz): time must be in seconds "
            f"(is it in {hint}?)"
        )
    if "position" not in arrays:
        arrays["position"], how = integrate(t, arrays["velocity"])
        meta.setdefault("derived", {})["position"] = how
        warnings.warn(f"{source}: no position column: {how}", DataWarning, stacklevel=2)
    span = float(np.ptp(arrays["position"]))
    if span > MAX_POSITION_SPAN:
        raise DataError(
            f"{source}: position spans {span:.6g} over the record, more than "
            f"{MAX_POSITION_SPAN:g} m: position must be in metres (is it in mm or µm?)"
        )
    if (experiment or meta.get("experiment")) == "dynamic" and span > MAX_PRESLIDING_SPAN:
        raise DataError(f"{source}: position spans {span:.6g} over the record, more than "
                        f"{MAX_PRESLIDING_SPAN * 1e3:g} mm in a dynamic (presliding) experiment: "
                        "position must be in metres (is it in mm or µm?)")  # fmt: skip

    if np.ptp(dt) > PERIOD_JITTER * period:
        size = math.floor((t[-1] - t[0]) / period + 1e-9) + 1
        check_work(f"{source}: resampling {t[-1] - t[0]:.6g} s at the median period {period:.6g} s",
                   samples=size, values=len(arrays), error=DataError,
                   hint="is a time value wrong (a gap, or a sample far off)?")  # fmt: skip
        grid = t[0] + period * np.arange(size)
        warnings.warn(
            f"{source}: uneven sampling (period from {dt.min():.6g} s to {dt.max():.6g} s, "
            f"median {period:.6g} s); resampled to a uniform grid at {period:.6g} s by linear "
            "interpolation",
            DataWarning,
            stacklevel=2,
        )
        arrays = {c: (grid if c == "time" else np.interp(grid, t, a)) for c, a in arrays.items()}
        meta["resampled_from"] = {
            "n": int(t.size),
            "period_min": float(dt.min()),
            "period_max": float(dt.max()),
        }
    if span == 0.0:
        warnings.warn(
            f"{source}: position never changes: nothing moved (or the encoder is not logged)",
            DataWarning,
            stacklevel=2,
        )
    umax = float(np.max(np.abs(arrays["command"]))) if "command" in arrays else 0.0
    if umax > MAX_COMMAND:
        warnings.warn(
            f"{source}: command reaches {umax:.6g}, more than {MAX_COMMAND:g} V: command must be "
            "the amplifier input in volts (is it in mV or DAC counts?)",
            DataWarning,
            stacklevel=2,
        )
    if "force" in arrays:
        fmax = float(np.max(np.abs(arrays["force"])))
        if fmax > MAX_FORCE:
            warnings.warn(
                f"{source}: force reaches {fmax:.6g}, more than {MAX_FORCE:g} N: force must be "
                "in newtons (is it in mN?)",
                DataWarning,
                stacklevel=2,
            )
    if "velocity" in arrays and "position" in present:
        _check_velocity(arrays, source)
    return ExperimentData(
        time=arrays["time"],
        position=arrays["position"],
        command=arrays.get("command"),
        velocity=arrays.get("velocity"),
        force=arrays.get("force"),
        reference=arrays.get("reference"),
        disturbance=arrays.get("disturbance"),
        injection=arrays.get("injection"),
        metadata=meta,
        source=source,
    )


def _check_velocity(arrays: dict[str, np.ndarray], source: str) -> None:
    """Warn when ``velocity`` is not about ``d position / dt`` (least-squares factor)."""
    v = arrays["velocity"]
    v_pos = np.gradient(arrays["position"], arrays["time"])
    n = max(1, v.size // 200)
    # block means: differentiating a quantised position is noisy sample by sample
    k = (v.size // n) * n
    vb = v[:k].reshape(-1, n).mean(axis=1)
    pb = v_pos[:k].reshape(-1, n).mean(axis=1)
    denom = float(pb @ pb)
    if denom == 0.0 or float(vb @ vb) == 0.0:
        return
    factor = float(vb @ pb) / denom
    if not 0.5 <= factor <= 2.0:
        warnings.warn(
            f"{source}: velocity disagrees with the derivative of position by a factor "
            f"{factor:.3g}: velocity must be in m/s (is it in mm/s, or of opposite sign?)",
            DataWarning,
            stacklevel=3,
        )
