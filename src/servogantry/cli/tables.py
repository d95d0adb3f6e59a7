"""The comparison's tables and verdict as ``servogantry run`` prints them (80 columns).

Every value is in engineering notation with its unit (:func:`~servogantry.formatting.
engineering`): nothing is cut, whatever its size, and a failed run's status is named in
its row (``SATURATED``, ``UNSTABLE`` or the simulator's stop), in red.
"""

from __future__ import annotations

from rich import box
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from servogantry.formatting import engineering


def _status(judged) -> Text:
    return Text(judged.status, style="" if judged.ok else "bold red")


def metrics_table(comparison) -> Table:
    """The metrics per controller (and axis, for a gantry), with each run's status."""
    table = Table(title=f"{comparison.scenario.name}: {comparison.protocol} protocol",
                  caption=escape(f"gains: {comparison.gains_source}"), caption_justify="left",
                  box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False,
                  padding=(0, 0, 0, 1))  # fmt: skip
    for col in ("controller", "RMS e", "max|e|", "steady\nRMS e", "RMS u", "TV u", "status"):
        first = col == "controller"
        table.add_column(escape(col), justify="left" if first else "right", no_wrap=True)
    for name, metrics in comparison.metrics.items():
        axes = ("x", "y") if comparison.is_gantry else ("x",)
        for axis in axes:
            m = metrics[axis] if comparison.is_gantry else metrics
            label = f"{name} {axis}" if comparison.is_gantry else name
            table.add_row(
                label, engineering(m["rms_error"], "m"), engineering(m["max_error"], "m"),
                engineering(m["rms_error_steady"], "m"), engineering(m["rms_u"], "V"),
                engineering(m["u_total_variation_per_s"], "V/s"),
                _status(comparison.assessments[name][axis]),
            )  # fmt: skip
    return table


def contour_table(comparison) -> Table:
    """The contour metrics of a gantry comparison, with each controller's status."""
    table = Table(title=f"{comparison.scenario.name}: contour ({comparison.protocol} protocol)",
                  box=box.SIMPLE_HEAD, pad_edge=False)  # fmt: skip
    for col in ("controller", "contour RMS", "contour max", "reversal peak", "status"):
        table.add_column(escape(col), justify="right" if col != "controller" else "left")
    for name, metrics in comparison.metrics.items():
        m = metrics["xy"]
        cells = [engineering(m[k], "m") for k in ("contour_rms", "contour_max", "reversal_peak")]
        table.add_row(name, *cells, _status(comparison.status(name)))
    return table


def verdict_line(comparison) -> str:
    """``verdict: ...``, the comparison's verdict in one sentence."""
    return f"verdict: {comparison.verdict['text']}"
