"""Figures of a fit: data against model, residuals, and the Stribeck curve.

Drawn with the figures of every other command (:mod:`servogantry.simulation.style`):
measured data in the colour of true signals, the fitted or simulated model in the
model colour (outside the controllers' palette), µm and a unit on every axis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from servogantry.identification.fitting.report import FitReport
from servogantry.simulation.style import (
    MODEL_COLOUR,
    TRUE_COLOUR,
    UM,
    new_figure,
    plain_log_axis,
    save_png,
    styled,
)

__all__ = ["plot_fit", "save_fit_figure"]

#: The two directions of the static experiment: marker, face colour, label.
_DIRECTIONS = ((1, "o", TRUE_COLOUR, "v > 0"), (-1, "s", "white", "v < 0 (|F| shown)"))


@styled
def plot_fit(report: FitReport, dpi: int = 100):
    """A matplotlib Figure of a fit (layout per experiment).

    - plant: filtered force ``F`` [N] against the fitted eq. (1), and the
      residual [mN], over time;
    - static: plateau forces against speed (log scale, both directions)
      with the fitted Stribeck curve (eq. (6) plus viscous), and residuals;
    - dynamic: measured and simulated presliding position [µm], residual
      [µm], and the applied force [N];
    - inverse: the force less spring and inertia against the fitted friction
      curve and offset, and the residual [mN], over time;
    - output_error: measured and simulated position (segments) [µm],
      residual [µm], and the force [N].

    Parameters
    ----------
    report : FitReport
        A result of ``fit_plant``, ``fit_static`` or ``fit_dynamic``.
    dpi : int
        Resolution of the figure.

    Returns
    -------
    matplotlib.figure.Figure
        A plain Figure (no pyplot state) on an Agg canvas.
    """
    c = report.curves
    if report.experiment == "static":
        fig = new_figure(8, 7, dpi)
        a, b = fig.subplots(2, 1, height_ratios=(2, 1))
        offset = float(c.get("offset", 0.0))
        for sign, marker, face, label in _DIRECTIONS:
            sel = np.sign(c["v"]) == sign
            a.errorbar(np.abs(c["v"][sel]), sign * (c["force"][sel] - offset),
                       yerr=1.96 * c["stderr"][sel], fmt=marker, ms=5, capsize=2,
                       color=TRUE_COLOUR, mfc=face, label=label)  # fmt: skip
            b.plot(np.abs(c["v"][sel]), c["residual"][sel] * 1e3, marker, ms=5,
                   color=TRUE_COLOUR, mfc=face)  # fmt: skip
        sel = c["curve_v"] > 0
        a.plot(c["curve_v"][sel], c["curve_force"][sel] - offset, color=MODEL_COLOUR, lw=1.2,
               label="fit (Stribeck + viscous)")  # fmt: skip
        a.set(xscale="log", xlabel="|v| [m/s]", ylabel="steady-state friction |F| - F0 [N]",
              title=f"static fit (Stribeck curve): {report.source}")  # fmt: skip
        a.legend()
        b.set_xscale("log")
        b.axhline(0.0, color="0.4", lw=0.8)
        b.set(xlabel="|v| [m/s]", ylabel="model - data [mN]")
        for ax in (a, b):
            plain_log_axis(ax.xaxis)
    elif report.experiment in ("plant", "inverse"):
        fig = new_figure(9, 6, dpi)
        a, b = fig.subplots(2, 1, sharex=True)
        t = c["time"]
        what = "K_F K_u u" if report.experiment == "plant" else "F - K y - M a"
        model = "eq. (1)" if report.experiment == "plant" else "friction curve + F0"
        dots = {"ls": "none", "marker": ".", "ms": 1.5} if report.experiment == "inverse" else {}
        a.plot(t, c["measured"], **{"color": TRUE_COLOUR, "lw": 0.8, **dots},
               label=f"force {what} (filtered)")  # fmt: skip
        a.plot(t, c["model"], **{"color": MODEL_COLOUR, "lw": 0.8, "ls": "--", **dots},
               label=f"fit, {model}")  # fmt: skip
        a.set(ylabel="force [N]", title=f"{report.experiment} fit: {report.source}")
        a.legend(loc="upper right")
        b.plot(t, c["residual"] * 1e3, color=TRUE_COLOUR, lw=0.5)
        b.axhline(0.0, color="0.4", lw=0.8)
        b.set(xlabel="time [s]", ylabel="model - data [mN]")
    else:
        fig = new_figure(9, 8, dpi)
        a, b, f = fig.subplots(3, 1, sharex=True)
        t = c["time"]
        a.plot(t, c["measured"] * UM, color=TRUE_COLOUR, lw=1.0, label="measured")
        a.plot(t, c["model"] * UM, color=MODEL_COLOUR, lw=0.9, ls="--",
               label="simulated LuGre fit")  # fmt: skip
        title = "dynamic (presliding)" if report.experiment == "dynamic" else "output-error"
        a.set(ylabel="position [µm]", title=f"{title} fit: {report.source}")
        a.legend(loc="upper left")
        b.plot(t, c["residual"] * UM, color=TRUE_COLOUR, lw=0.5)
        b.axhline(0.0, color="0.4", lw=0.8)
        b.set(ylabel="model - data [µm]")
        f.plot(t, c["force"], color=TRUE_COLOUR, lw=0.8)
        f.set(xlabel="time [s]", ylabel="applied force [N]")
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def save_fit_figure(report: FitReport, path: str | Path, dpi: int = 100) -> Path:
    """Write :func:`plot_fit` of ``report`` as PNG to ``path``.

    Parameters
    ----------
    report : FitReport
        The fit.
    path : str or Path
        Output file (``.png``).
    dpi : int
        Resolution.

    Returns
    -------
    Path
    """
    return save_png(plot_fit(report, dpi), Path(path))
