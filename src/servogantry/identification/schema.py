"""The documented columns of a data file and the error for unusable data.

Shared by :mod:`~servogantry.identification.data` (validation),
:mod:`~servogantry.identification.columns` (column map, units) and
:mod:`~servogantry.identification.matfile` (MATLAB files).
"""

from __future__ import annotations

__all__ = ["COLUMNS", "OPTIONAL_COLUMNS", "REQUIRED_COLUMNS", "DataError"]

#: Documented columns and their SI units.
COLUMNS: dict[str, str] = {
    "time": "s",
    "position": "m",
    "command": "V",
    "velocity": "m/s",
    "force": "N",
}
REQUIRED_COLUMNS: tuple[str, ...] = ("time", "position", "command")
OPTIONAL_COLUMNS: tuple[str, ...] = ("velocity", "force")


class DataError(ValueError):
    """Unusable data; the message names column, row and remedy."""
