"""The documented columns of a data file and the error for unusable data.

Shared by :mod:`~servogantry.identification.data` (validation) and
:mod:`~servogantry.identification.columns` (the ``--columns``/``--units``
shorthand); :class:`DataError` is the reading layer's
(:mod:`servogantry.records`).
"""

from __future__ import annotations

from servogantry.records.errors import DataError

__all__ = ["ALTERNATIVES", "COLUMNS", "OPTIONAL_COLUMNS", "REQUIRED_COLUMNS", "DataError"]

#: Documented columns and their SI units. The last three describe a closed-loop record
#: for validation (docs/validation.md): ``reference`` the position set-point the loop
#: followed, ``disturbance`` a measured force added at the plant, ``injection`` a test
#: signal the drive added to its controller's output before the saturation.
COLUMNS: dict[str, str] = {
    "time": "s",
    "position": "m",
    "command": "V",
    "velocity": "m/s",
    "force": "N",
    "reference": "m",
    "disturbance": "N",
    "injection": "V",
}
#: Always needed; besides, position or velocity, and command or force.
REQUIRED_COLUMNS: tuple[str, ...] = ("time",)
#: Each pair: the first is derived from the second when the record lacks it.
ALTERNATIVES: tuple[tuple[str, str], ...] = (("position", "velocity"), ("command", "force"))
OPTIONAL_COLUMNS: tuple[str, ...] = ("velocity", "force", "reference", "disturbance", "injection")
