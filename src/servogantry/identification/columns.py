"""Measured data in your own layout: a column map and units, converted to SI.

A file need not use the documented column names and SI units
(:data:`~servogantry.identification.schema.COLUMNS`): a *column map* names
the file's column for each documented one, and *units* give the unit each
is in; :meth:`ColumnSpec.apply` renames and converts to SI before the data
are validated. Both are ``name=value`` lists separated by commas (the
``--columns`` and ``--units`` options of ``servogantry identify``) or
mappings::

    columns = "time=t,position=pos,command=u,force=f"
    units = "time=ms,position=mm,force=mN"

A documented name left out of the map is looked up as it is (``time``
when ``time`` is not mapped); a column left out of the units is SI. The
units (:data:`UNITS`; ``µ`` or ``μ`` may be written for ``u``):

========== ==================== ====
column     units                SI
========== ==================== ====
time       s, ms, us            s
position   m, mm, um, nm        m
command    V, mV                V
velocity   m/s, mm/s, um/s      m/s
force      N, mN                N
========== ==================== ====
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import pandas as pd

from servogantry.identification.schema import COLUMNS, DataError

__all__ = ["UNITS", "ColumnSpec", "column_spec", "parse_columns", "parse_units"]

#: Per documented column: unit -> how many of it make one SI unit (1 mm: 1e3 per m).
#: Values are divided by it, exactly rounded since powers of ten are exact floats.
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e3, "us": 1e6},
    "position": {"m": 1.0, "mm": 1e3, "um": 1e6, "nm": 1e9},
    "command": {"V": 1.0, "mV": 1e3},
    "velocity": {"m/s": 1.0, "mm/s": 1e3, "um/s": 1e6},
    "force": {"N": 1.0, "mN": 1e3},
}
_MICRO = ("\u00b5", "\u03bc")  # micro sign, Greek mu


def _known_names() -> str:
    return ", ".join(COLUMNS)


def _known_units(name: str) -> str:
    return ", ".join(f"{u} (µ{u[1:]})" if u.startswith("u") else u for u in UNITS[name])


def _pairs(value: str | Mapping[str, str] | None, what: str, form: str, example: str) -> dict:
    """``name=value`` entries (text or mapping) with the documented names checked."""
    if value is None:
        return {}
    if isinstance(value, Mapping):
        items = list(value.items())
    elif isinstance(value, str):
        items = []
        for i, entry in enumerate(value.split(",") if value.strip() else [], start=1):
            key, eq, val = entry.partition("=")
            if not eq:
                raise DataError(
                    f"{what} {value!r}: entry {i} ({entry.strip()!r}) is not {form}; "
                    f"write a comma-separated list like {example}"
                )
            items.append((key, val))
    else:
        raise DataError(
            f"{what}: must be text like {example} or a mapping, not {type(value).__name__}"
        )
    out: dict[str, str] = {}
    for key, val in items:
        if not isinstance(key, str) or not isinstance(val, str):
            raise DataError(f"{what}: {key!r}: {val!r}: names and values must be text")
        name, val = key.strip().lower(), val.strip()
        if name not in COLUMNS:
            raise DataError(
                f"{what}: {key.strip()!r} is not a documented column; the columns are "
                f"{_known_names()}"
            )
        if name in out:
            raise DataError(f"{what}: {name!r} is given twice ({out[name]!r} and {val!r})")
        if not val:
            raise DataError(f"{what}: {name!r} has an empty value; write {form}")
        out[name] = val
    return out


def parse_columns(columns: str | Mapping[str, str] | None, what: str = "columns") -> dict[str, str]:
    """The column map: documented name -> the file's column name.

    Parameters
    ----------
    columns : str or mapping or None
        ``"time=t,position=pos,command=u[,velocity=v][,force=f]"`` or
        ``{"time": "t", ...}``; names are the documented columns
        (case-insensitive), values the file's column (or MATLAB variable)
        names, exact. None or ``""``: no map.
    what : str
        How messages name the map (``"--columns"`` on the command line).

    Returns
    -------
    dict

    Raises
    ------
    DataError
        An entry without ``=``, an unknown or repeated name (listing the
        documented ones), an empty value, two names mapped to one column.
    """
    out = _pairs(columns, what, "name=column", "'time=t,position=pos,command=u'")
    seen: dict[str, str] = {}
    for name, col in out.items():
        if col in seen:
            raise DataError(f"{what}: {seen[col]!r} and {name!r} are both mapped to {col!r}")
        seen[col] = name
    return out


def parse_units(units: str | Mapping[str, str] | None, what: str = "units") -> dict[str, str]:
    """The units of the file's columns: documented name -> unit (:data:`UNITS`).

    Parameters
    ----------
    units : str or mapping or None
        ``"time=ms,position=mm"`` or ``{"time": "ms", ...}``; units are
        case-sensitive, ``µ``/``μ`` is read as ``u``. None or ``""``: SI.
    what : str
        How messages name the units (``"--units"`` on the command line).

    Returns
    -------
    dict
        Units spelt as the keys of :data:`UNITS` (``"um"``, not ``"µm"``).

    Raises
    ------
    DataError
        As :func:`parse_columns`, or a unit not known for its column (the
        message lists the known ones).
    """
    out = _pairs(units, what, "name=unit", "'time=ms,position=mm'")
    for name, unit in out.items():
        spelt = "u" + unit[1:] if unit.startswith(_MICRO) else unit
        if spelt not in UNITS[name]:
            raise DataError(
                f"{what}: {name}={unit!r}: unknown unit for {name}; the known units are "
                f"{_known_units(name)}"
            )
        out[name] = spelt
    return out


@dataclass(frozen=True)
class ColumnSpec:
    """A parsed column map and units (:func:`column_spec`).

    Parameters
    ----------
    columns : dict
        Documented name -> the file's column name (only mapped ones).
    units : dict
        Documented name -> unit, a key of :data:`UNITS` (only non-SI ones).
    """

    columns: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)

    def source(self, name: str) -> str:
        """The file's column for documented column ``name``."""
        return self.columns.get(name, name)

    def sources(self) -> dict[str, str]:
        """Documented name -> the file's column, for every documented column."""
        return {name: self.source(name) for name in COLUMNS}

    def apply(self, df: pd.DataFrame, source: str = "data") -> pd.DataFrame:
        """The table with documented column names and SI values.

        Parameters
        ----------
        df : pandas.DataFrame
            The file's table.
        source : str
            Name used in messages (e.g. the file name).

        Returns
        -------
        pandas.DataFrame
            With a column map: only the documented columns found; without:
            ``df`` with its unit-converted columns replaced. Non-numeric
            values are left for :func:`~servogantry.identification.data.validate_frame`
            to report.

        Raises
        ------
        DataError
            A mapped column missing from the file, or a unit given for a
            column the file does not have (listing the file's columns).
        """
        if not self.columns and not self.units:
            return df
        found = ", ".join(map(str, df.columns)) or "none"
        missing = [f"{n}={c!r}" for n, c in self.columns.items() if c not in df.columns]
        if missing:
            raise DataError(
                f"{source}: column map {', '.join(missing)}: no such column in the file "
                f"(found: {found}); map each documented column to one of the file's columns"
            )
        unused = [n for n in self.units if self.source(n) not in df.columns]
        if unused:
            raise DataError(
                f"{source}: units given for {', '.join(unused)}, but the file has no column "
                f"{', '.join(repr(self.source(n)) for n in unused)} (found: {found})"
            )
        if self.columns:
            out = pd.DataFrame({n: df[c] for n, c in self.sources().items() if c in df.columns})
        else:
            out = df.copy()
        for name, unit in self.units.items():
            raw = out[name]
            values = pd.to_numeric(raw, errors="coerce")
            if not (values.isna() & raw.notna()).any():  # else validate_frame names the row
                out[name] = values.to_numpy(dtype=float) / UNITS[name][unit]
        return out


def column_spec(
    columns: str | Mapping[str, str] | None = None,
    units: str | Mapping[str, str] | None = None,
    *,
    what: tuple[str, str] = ("columns", "units"),
) -> ColumnSpec:
    """Parse a column map and units (see the module docstring).

    Parameters
    ----------
    columns : str or mapping or None
        Column map, as :func:`parse_columns`.
    units : str or mapping or None
        Units, as :func:`parse_units`.
    what : tuple of str
        How messages name the two (``("--columns", "--units")`` on the command line).

    Returns
    -------
    ColumnSpec

    Raises
    ------
    DataError
        As :func:`parse_columns` and :func:`parse_units`.
    """
    return ColumnSpec(parse_columns(columns, what[0]), parse_units(units, what[1]))
