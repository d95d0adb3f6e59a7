"""The estimates of a fit as the terminal shows them: a table and the notes under it."""

from __future__ import annotations

import math

from rich.markup import escape
from rich.table import Table

__all__ = ["notes", "table"]

#: How a unit is printed.
_DISPLAY_UNITS = {"1/s": "s^-1", "1/s^2": "s^-2"}
#: Relative difference of the interval's two sides up to which it is shown as +-.
_SYMMETRIC = 0.01


def _quantity(value: float, unit: str) -> str:
    """``value`` with ``unit`` in engineering notation (:func:`servogantry.formatting.engineering`):
    an SI prefix on the unit where one reads right (``583.7 µm``, ``24.70 kg``,
    ``500.0 g``), plain notation before a unit that takes none (``0.4 s^-1``)."""
    from servogantry.formatting import engineering

    if unit == "kg" and math.isfinite(value) and value != 0.0:
        return engineering(value * 1e3, "g")
    if unit in _DISPLAY_UNITS or unit[:1].isdigit():
        return f"{engineering(value)} {_DISPLAY_UNITS.get(unit, unit)}".strip()
    return engineering(value, unit)


def _interval(e) -> str:
    """The 95 % interval about the estimate: ``± half-width`` when symmetric, else
    ``-below +above``; ``-`` when the data do not bound it."""
    if not (math.isfinite(e.stderr) and math.isfinite(e.low)):
        return "-"
    below, above = e.value - e.low, e.high - e.value
    if math.isfinite(above) and abs(above - below) <= _SYMMETRIC * max(abs(above), abs(below)):
        return f"± {_quantity(0.5 * (above + below), e.unit)}"
    return f"-{_quantity(below, e.unit)} +{_quantity(above, e.unit)}"


def table(report) -> Table:
    """The estimates: parameter, estimate with its unit, 95 % interval, status; no
    cell is ever cut (columns fold), so the table reads at 80 columns."""
    table = Table(title=f"{report.experiment} fit: {report.source}", title_justify="left")
    for col in ("parameter", "estimate", "95 % interval", "status"):
        right = col in {"estimate", "95 % interval"}
        table.add_column(escape(col), justify="right" if right else "left", overflow="fold")
    for e in report.estimates.values():
        status = "nuisance" if e.nuisance else e.status
        if not e.nuisance and not e.identified:
            status = f"[red]{escape(status)}"
        table.add_row(escape(e.name), _quantity(e.value, e.unit), _interval(e), status)
    return table


def notes(report) -> list[str]:
    """``name: note`` of each estimate with a note, printed under the table."""
    return [f"  {e.name}: {e.note}" for e in report.estimates.values() if e.note]
