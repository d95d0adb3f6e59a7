"""The single-file shorthand: ``--columns`` and ``--units`` as ``name=value`` lists.

A file need not use the documented column names and SI units
(:data:`~servogantry.identification.schema.COLUMNS`): a *column map* names
the file's column for each documented one, and *units* give the unit each is
logged in. Both are ``name=value`` lists separated by commas (the
``--columns`` and ``--units`` options) or mappings::

    columns = "time=t,position=pos,command=u,force=f"
    units = "time=ms,position=in,velocity=rpm,force=kN"

They mean exactly a one-file record (:func:`servogantry.records.single_file`):
a documented name left out of the map is looked up as it is, a column left out
of the units is SI (or as the file labels it), and the units are any that pint
knows, checked against the column's SI unit here, before a file is read
(:mod:`servogantry.records.units`). Gains, tares, several files and clocks need
a record file (:mod:`servogantry.records.spec`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from servogantry.identification.schema import COLUMNS, DataError

__all__ = ["ColumnSpec", "column_spec", "parse_columns", "parse_units"]


def _known_names() -> str:
    return ", ".join(COLUMNS)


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
    """The units of the file's columns: documented name -> logged unit.

    Parameters
    ----------
    units : str or mapping or None
        ``"time=ms,position=mm"`` or ``{"time": "ms", ...}``; any unit pint
        knows (``rpm`` needs a gain: use a record file). None or ``""``: SI.
    what : str
        How messages name the units (``"--units"`` on the command line).

    Returns
    -------
    dict

    Raises
    ------
    DataError
        As :func:`parse_columns`, or a unit pint does not know or that is not
        of the column's kind (a force in metres).
    """
    from servogantry.records.units import conversion_factor

    out = _pairs(units, what, "name=unit", "'time=ms,position=mm'")
    for name, unit in out.items():
        conversion_factor(unit, None, COLUMNS[name], f"{what}: {name}={unit!r}")
    return out


@dataclass(frozen=True)
class ColumnSpec:
    """A parsed column map and units (:func:`column_spec`).

    Parameters
    ----------
    columns : dict
        Documented name -> the file's column name (only mapped ones).
    units : dict
        Documented name -> logged unit (only the ones given).
    """

    columns: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)

    def source(self, name: str) -> str:
        """The file's column for documented column ``name``."""
        return self.columns.get(name, name)

    def sources(self) -> dict[str, str]:
        """Documented name -> the file's column, for every documented column."""
        return {name: self.source(name) for name in COLUMNS}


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
