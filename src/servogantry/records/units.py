"""Logged units and sensor gains to SI, through pint.

A column's logged unit (``ms``, ``rpm``, ``in``, ``µm``, ``kN``, ``mV``, ``%``,
``count``, anything pint knows, plus ``rev`` for a revolution) and an optional
gain (``physical = scale x logged``: a number, or a quantity with sign and units
such as ``"-200 N/V"`` or ``"-20 mm/rev"``) combine into one factor to the
quantity's SI unit. The combination must have exactly the SI unit's root
units: pint takes angles and counts as dimensionless, so a speed in ``rpm``
times ``20 mm`` (not ``mm/rev``) would silently be off by 2 pi; here the
revolution left over refuses it. The unit registry is built on first use
(about 0.4 s), so a record without units never builds it.
"""

from __future__ import annotations

import functools
import math

from servogantry.records.errors import DataError

__all__ = ["conversion_factor", "parse_gain", "registry"]


@functools.cache
def registry():
    """The shared :class:`pint.UnitRegistry` (``rev`` defined as a revolution)."""
    import pint

    try:
        reg = pint.UnitRegistry(cache_folder=":auto:")
    except Exception:  # an unwritable cache folder: build without it
        reg = pint.UnitRegistry()
    reg.define("rev = revolution")
    return reg


def _unit(text: str, where: str):
    import pint

    reg = registry()
    if not isinstance(text, str) or not text.strip():
        raise DataError(f"{where}: {text!r}: a unit must be non-empty text such as 'ms' or 'mm'")
    try:
        q = reg.Quantity(1.0, text.strip())
    except (pint.PintError, AttributeError, TypeError, ValueError, SyntaxError) as err:
        raise DataError(f"{where}: {text!r} is not a unit pint knows ({err})") from None
    return q


def parse_gain(text: str | float | int, where: str):
    """A gain as a pint quantity: a number (dimensionless) or ``"-200 N/V"``.

    Parameters
    ----------
    text : str or float
        The gain; a number, or a number followed by units.
    where : str
        How messages name the field (``"a3NI.csv: scale.force"``).

    Returns
    -------
    pint.Quantity

    Raises
    ------
    DataError
        Not a finite non-zero number with optional units.
    """
    import pint

    reg = registry()
    if isinstance(text, bool):
        raise DataError(f"{where}: {text!r}: a gain is a number with optional units")
    if isinstance(text, int | float):
        q = reg.Quantity(float(text))
    elif isinstance(text, str):
        try:
            q = reg.Quantity(text.strip())
        except (pint.PintError, AttributeError, TypeError, ValueError, SyntaxError) as err:
            raise DataError(
                f"{where}: {text!r} is not a gain such as '-200 N/V' or 0.001 ({err})"
            ) from None
        if not isinstance(q, reg.Quantity):  # a plain number parses to a float
            q = reg.Quantity(float(q))
    else:
        raise DataError(f"{where}: {text!r}: a gain is a number or text such as '-200 N/V'")
    if not math.isfinite(float(q.magnitude)) or q.magnitude == 0:
        raise DataError(f"{where}: {text!r}: a gain must be finite and non-zero")
    return q


def conversion_factor(unit: str | None, gain, si: str, where: str) -> float:
    """The factor from logged values to the quantity's SI unit.

    Parameters
    ----------
    unit : str or None
        Logged unit of the column (None: the SI unit when no gain or a plain
        number is given, dimensionless when the gain has units).
    gain : str, float or None
        ``physical = gain x logged`` (:func:`parse_gain`); None: 1.
    si : str
        The quantity's SI unit (``"m"``, ``"m/s"``, ``"N"``, ``"V"``, ``"s"``).
    where : str
        How messages name the column.

    Returns
    -------
    float
        ``SI value = factor x logged value``.

    Raises
    ------
    DataError
        An unknown unit or gain, or a combination that is not of the SI
        unit's kind (naming both and what they give).
    """
    if unit is None and gain is None:
        return 1.0
    reg = registry()
    g = None if gain is None else parse_gain(gain, f"{where}: scale")
    if unit is not None:
        logged = _unit(unit, f"{where}: unit")
    elif g is not None and g.dimensionless:
        logged = reg.Quantity(1.0, si)  # a plain gain on an SI column (a sign flip, a factor)
    else:
        logged = reg.Quantity(1.0)
    q = logged if g is None else g * logged
    target = reg.Quantity(1.0, si)
    _, root = reg.get_root_units(q.units)
    _, root_si = reg.get_root_units(target.units)
    shown = (f"unit {unit!r}" if unit is not None else "no unit") + (
        f" x scale {gain!r}" if gain is not None else ""
    )
    if root != root_si:
        hint = ""
        if "radian" in dict(root._units):
            hint = "; an angle is left over: give the travel per revolution, e.g. '20 mm/rev'"
        elif gain is None and (logged.dimensionless or "[current]" in logged.dimensionality):
            hint = "; a sensor's raw signal needs a gain (a record file's scale, e.g. '-200 N/V')"
        raise DataError(
            f"{where}: {shown} gives {f'{q.units:~P}' or 'a plain number'}, which is not {si} "
            f"({target.dimensionality}){hint}"
        )
    return float(q.to(si).magnitude)
