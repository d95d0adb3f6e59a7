"""A record read, converted, aligned and combined: :func:`read_record`.

For each file of the record (:mod:`~servogantry.records.spec`): read its
columns (:mod:`~servogantry.records.formats`), check its time (finite,
strictly increasing, no gap longer than :data:`GAP_FACTOR` median periods,
naming the line), convert each column to SI (``SI = factor x logged``,
:mod:`~servogantry.records.units`; the unit from the record, else the file's
label when pint reads it, else SI), add the file's ``offset`` to its clock and
subtract its tares. Then the first file's time stamps are the grid: every
other file's columns are linearly interpolated onto it (:func:`numpy.interp`,
between the two neighbouring samples); where another file does not cover the
grid, the grid is cut to the common span (no extrapolation) and the cut is
reported. The :class:`Record` keeps a provenance entry (files, SHA-256,
layout, columns, conversions, offsets, tares, grid) that parameter files carry.
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from servogantry.records.errors import DataError, DataWarning
from servogantry.records.formats import FORMATS, OWN_TIME_FORMATS, FileColumns, read_columns
from servogantry.records.spec import (
    RECORD_SUFFIXES,
    FileSpec,
    RecordSpec,
    read_record_file,
    single_file,
)

__all__ = ["GAP_FACTOR", "INTERPOLATION", "Record", "read_record", "record_spec"]

#: A time step longer than this many median periods is a gap.
GAP_FACTOR = 2.5
#: How files are combined, as provenance states it.
INTERPOLATION = (
    "linear interpolation (numpy.interp) of every other file onto the first file's time "
    "stamps; no extrapolation: the grid is cut to the span all files cover"
)
#: Other names a quantity is looked up under when the record does not map it.
ALIASES = {"time": ("t",)}


@dataclass
class Record:
    """A measurement on one time grid, SI units.

    Attributes
    ----------
    columns : dict
        Quantity -> float64 samples on the grid (``time`` [s] included).
    metadata : dict
        A servogantry file's own metadata (first file), else empty.
    provenance : dict
        Files, checksums, layouts, conversions, offsets, tares, grid.
    source : str
        The record's name for messages.
    """

    columns: dict[str, np.ndarray]
    metadata: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)
    source: str = "record"

    def to_frame(self):
        """The columns as a :class:`pandas.DataFrame`."""
        import pandas as pd

        return pd.DataFrame(self.columns)


def record_spec(
    source: str | Path | RecordSpec,
    columns: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
) -> RecordSpec:
    """The record that ``source`` names: a record file, a data file, or a spec.

    Parameters
    ----------
    source : str, Path or RecordSpec
        A record file (``.yaml``/``.yml``), a data file, or a record already built.
    columns, units : mapping, optional
        A data file's column map and logged units (the shorthand).

    Returns
    -------
    RecordSpec

    Raises
    ------
    DataError
        A record file together with a column map or units (they belong in it).
    """
    if isinstance(source, RecordSpec):
        return source
    path = Path(source)
    if path.suffix.lower() in RECORD_SUFFIXES:
        if columns or units:
            raise DataError(f"{path.name}: a record file names its own columns and units; "
                            "drop --columns/--units, or put them in the file")  # fmt: skip
        return read_record_file(path)
    return single_file(path, columns, units)


def _sha256(path: Path) -> str:
    with path.open("rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def _label_unit(label: str) -> str | None:
    """The file's label as a unit, if pint reads it (else None)."""
    if not label or not label.strip() or len(label) > 40:
        return None
    from servogantry.records.units import registry

    try:
        registry().Unit(label.strip())
    except Exception:  # any text may stand in a units row
        return None
    return label.strip()


def _disagree(unit: str, label: str, si: str) -> bool:
    """Both are units of the quantity's kind, and of different sizes."""
    from servogantry.records.units import conversion_factor

    try:
        mine = conversion_factor(unit, None, si, "unit")
        theirs = conversion_factor(label, None, si, "label")
    except DataError:  # a unit that needs a gain, or a label of another kind
        return False
    return not np.isclose(mine, theirs, rtol=1e-12, atol=0.0)


def _check_time(t: np.ndarray, fc: FileColumns, where: str) -> None:
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise DataError(f"{where}: time at {fc.where(int(bad[0]))} is {float(t[bad[0]])}: every "
                        "time stamp must be finite")  # fmt: skip
    dt = np.diff(t)
    back = np.flatnonzero(dt <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise DataError(
            f"{where}: time is not strictly increasing at {fc.where(i)} ({float(t[i])!r} s "
            f"after {float(t[i - 1])!r} s): sort the samples and remove duplicates"
        )
    period = float(np.median(dt))
    gaps = np.flatnonzero(dt > GAP_FACTOR * period)
    if gaps.size:
        i = int(gaps[0]) + 1
        raise DataError(
            f"{where}: a gap of {dt[i - 1]:.6g} s ({dt[i - 1] / period:.3g} median periods of "
            f"{period:.6g} s) before {fc.where(i)} at t = {t[i]:.6g} s"
            + (f" (and {gaps.size - 1} more)" if gaps.size > 1 else "")
            + ": samples are missing; cut the record into the parts without gaps"
        )


def _convert(
    f: FileSpec, fc: FileColumns, quantities: Mapping[str, str], where: str
) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
    """The file's columns in SI, and what was done to each."""
    from servogantry.records.units import conversion_factor

    out, done = {}, {}
    for q, values in fc.values.items():
        here = f"{where}: {q} (column {fc.names.get(q, q)!r})"
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise DataError(f"{here} at {fc.where(int(bad[0]))} is {values[bad[0]]}: every "
                            "value must be finite (no NaN or inf)")  # fmt: skip
        label = _label_unit(fc.labels.get(q, ""))
        unit = f.units.get(q, label)
        if q in f.units and label is not None and _disagree(f.units[q], label, quantities[q]):
            raise DataError(f"{here}: the record says unit {f.units[q]!r}, the file labels "
                            f"the column {label!r}: correct one of them")  # fmt: skip
        gain = f.scale.get(q)
        factor = conversion_factor(unit, gain, quantities[q], here)
        out[q] = values * factor if factor != 1.0 else values.copy()
        if factor != 1.0 or unit is not None:
            done[q] = {"unit": unit, "scale": gain, "factor": factor, "to": quantities[q]}
            if unit is not None and q not in f.units:
                done[q]["unit_from"] = "the file's label"
    return out, done


def _read_file(
    spec: RecordSpec, i: int, quantities: Mapping[str, str], required: set[str],
    names: Mapping[str, tuple[str, ...]],
) -> tuple[dict[str, np.ndarray], dict]:  # fmt: skip
    f = spec.files[i]
    path = spec.file_path(f)
    # one way to name the file in every message: the record, the entry, the file
    where = path.name if spec.from_options else f"{spec.source}: files[{i}]: {path.name}"
    # a quantity another file maps is not looked up here by its name
    elsewhere = {q for j, g in enumerate(spec.files) if j != i for q in g.columns} - {"time"}
    refs: dict[str, tuple[str, ...]] = {}
    for q in quantities:
        if q in f.columns:
            refs[q] = (f.columns[q],)
        elif (i == 0 and q not in elsewhere) or q == "time":
            refs[q] = names.get(q, (q, *ALIASES.get(q, ())))
    # a unit, gain or tare given names a column that must be there
    must = set(f.columns) | set(f.units) | set(f.scale) | set(f.tare)
    must |= (required - {"time"}) if len(spec.files) == 1 else set()
    if f.sample_period is not None:
        must.discard("time")
    if f.sample_period is None and FORMATS.get(path.suffix.lower()) not in OWN_TIME_FORMATS:
        must.add("time")
    try:
        fc = read_columns(path, refs, must, skip_rows=f.skip_rows, header_rows=f.header_rows,
                          hint="options" if spec.from_options else "record")  # fmt: skip
    except DataError as err:  # the readers name the file itself
        if spec.from_options:
            raise
        raise DataError(f"{spec.source}: files[{i}]: {err}") from None
    n = next(iter(fc.values.values())).size if fc.values else 0
    if f.sample_period is not None:
        fc.values.pop("time", None)
    values, done = _convert(f, fc, quantities, where)
    if "time" not in values:
        if f.sample_period is not None:
            values["time"] = np.arange(n) * f.sample_period
        elif fc.own_time is not None:
            values["time"] = fc.own_time.copy()
        else:
            raise DataError(f"{where}: no time column: name it (columns: time: NAME or #N), or "
                            "give sample_period [s]")  # fmt: skip
    if values["time"].size < 2:
        raise DataError(f"{where}: {values['time'].size} samples; a record needs more")
    _check_time(values["time"], fc, where)
    values["time"] = values["time"] + f.offset
    tares = {}
    for q, (t0, t1) in f.tare.items():
        if q not in values:
            raise DataError(f"{where}: tare.{q}: the file has no {q} column")
        inside = (values["time"] >= t0) & (values["time"] < t1)
        if not inside.any():
            raise DataError(
                f"{where}: tare.{q} = [{t0}, {t1}] s holds no sample (the file's time runs "
                f"{values['time'][0]:.6g} to {values['time'][-1]:.6g} s, after its offset)"
            )
        mean = float(values[q][inside].mean())
        values[q] = values[q] - mean
        tares[q] = {"window": [t0, t1], "subtracted": mean, "samples": int(inside.sum())}
    entry = {
        "path": f.path,
        "sha256": _sha256(path),
        "bytes": path.stat().st_size,
        "layout": fc.layout,
        "columns": {
            **{q: fc.names.get(q, q) for q in values},
            **({"time": f"sample_period {f.sample_period} s"} if f.sample_period else {}),
        },
        "samples": int(values["time"].size),
        "span_s": [float(values["time"][0]), float(values["time"][-1])],
    }
    if done:
        entry["conversions"] = done
    if f.offset:
        entry["offset_s"] = f.offset
    if f.sample_period is not None:
        entry["sample_period_s"] = f.sample_period
    if tares:
        entry["tare"] = tares
    return values, {"entry": entry, "metadata": fc.metadata}


def read_record(
    source: str | Path | RecordSpec,
    quantities: Mapping[str, str],
    *,
    required: set[str] | frozenset[str] = frozenset({"time"}),
    columns: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
    names: Mapping[str, tuple[str, ...]] | None = None,
) -> Record:
    """Read a record (file, record file or spec) onto one time grid, SI.

    Parameters
    ----------
    source : str, Path or RecordSpec
        A record file (``.yaml``), or one data file of any format
        (:data:`~servogantry.records.formats.FORMATS`).
    quantities : mapping
        Quantity -> its SI unit (``{"time": "s", "position": "m", ...}``).
    required : set of str
        Quantities that must be found (a one-file record only; with several
        files each mapped column is required).
    columns, units : mapping, optional
        A data file's column map and units (the ``--columns`` and ``--units``
        shorthand); not with a record file.
    names : mapping, optional
        Quantity -> the column names an unmapped quantity is looked up under,
        in order (default: its own name; ``time`` also ``t``).

    Returns
    -------
    Record

    Raises
    ------
    DataError
        Any bad record file, file, column, unit, gain, tare or time
        (naming it), files that do not overlap in time.

    Warns
    -----
    DataWarning
        The grid cut to the span that every file covers.
    """
    spec = record_spec(source, columns, units)
    spec.check_quantities(quantities)
    parts = [_read_file(spec, i, quantities, set(required), names or {})
             for i in range(len(spec.files))]  # fmt: skip
    grid = parts[0][0]["time"]
    lo = max(p[0]["time"][0] for p in parts)
    hi = min(p[0]["time"][-1] for p in parts)
    keep = (grid >= lo) & (grid <= hi)
    if keep.sum() < 2:
        spans = "; ".join(
            "{}: {:.6g} to {:.6g} s".format(p[1]["entry"]["path"], *p[1]["entry"]["span_s"])
            for p in parts
        )
        raise DataError(f"{spec.source}: the files do not overlap in time ({spans}): check "
                        "each file's offset [s]")  # fmt: skip
    cut = int(grid.size - keep.sum())
    grid = grid[keep]
    columns_out: dict[str, np.ndarray] = {"time": grid}
    for k, (values, _) in enumerate(parts):
        for q, v in values.items():
            if q == "time":
                continue
            if q in columns_out:
                raise DataError(f"{spec.source}: {q} is in files[0] and files[{k}]: map it "
                                "in one file only")  # fmt: skip
            columns_out[q] = v[keep] if k == 0 else np.interp(grid, values["time"], v)
    provenance = {
        "record": spec.source,
        "files": [p[1]["entry"] for p in parts],
        "grid": {"from": spec.files[0].path, "samples": int(grid.size)},
    }
    if len(parts) > 1:
        provenance["grid"]["interpolation"] = INTERPOLATION
    if cut:
        provenance["grid"]["cut_samples"] = cut
        provenance["grid"]["span_s"] = [float(grid[0]), float(grid[-1])]
        warnings.warn(
            f"{spec.source}: {cut} samples of {spec.files[0].path} lie outside the span every "
            f"file covers ({lo:.6g} to {hi:.6g} s) and were cut (no extrapolation)",
            DataWarning,
            stacklevel=2,
        )
    return Record(columns=columns_out, metadata=parts[0][1]["metadata"], provenance=provenance,
                  source=spec.source)  # fmt: skip
