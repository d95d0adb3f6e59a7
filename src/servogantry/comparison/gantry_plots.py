"""The gantry's own figures: the path with the contour error magnified, the contour error
over time, and the quadrant glitches at the axes' velocity reversals."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from servogantry.comparison.plotting import Sheets, envelope, shade, steady_limits
from servogantry.simulation.style import MM, TRUE_COLOUR, UM, WINDOW_COLOUR, line_style

#: Points drawn of the desired path and of each magnified actual path (the error is smooth
#: at this spacing; more points only cost drawing time).
PATH_POINTS = 8000
#: Samples of the desired path searched for each actual point's nearest neighbour.
DENSE_SAMPLES = 200_001


def nice_factor(x: float) -> float:
    """The largest of 1, 2, 5 x 10^k not above ``x`` (at least 1)."""
    if not np.isfinite(x) or x <= 1.0:
        return 1.0
    exponent = np.floor(np.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10**exponent <= x:
            return float(m * 10**exponent)
    return float(10**exponent)


def path_figures(comparison, sheets: Sheets) -> list[Path]:
    """``path.png``, ``contour.png`` and (when the path has reversals) ``reversals.png``."""
    res = comparison.results
    scenario = comparison.scenario
    title = f"{scenario.name} ({comparison.protocol} protocol)"
    t = next(iter(res.values())).time
    contour = {name: r.contour_error for name, r in res.items()}  # a property: computed once
    written = [sheets.draw("path.png", partial(_path_figure, comparison, contour, sheets, title))]
    written.append(sheets.draw("contour.png", partial(_contour_figure, comparison, contour,
                                                      sheets, title)))  # fmt: skip
    start = scenario.steady_after
    reversals = np.asarray(scenario.trajectory.reversal_times(t))
    steady = reversals[reversals >= start]
    reversals = (steady if steady.size else reversals)[:4]
    if reversals.size:
        written.append(sheets.draw("reversals.png", partial(
            _reversals_figure, comparison, contour, reversals, sheets, title)))  # fmt: skip
    return written


def _contour_figure(comparison, contour: dict, sheets: Sheets, title: str) -> Path:
    """The contour error over time, a panel per controller."""
    res = comparison.results
    start = comparison.scenario.steady_after
    t = next(iter(res.values())).time
    fig, axes = sheets.panels(len(res))
    for ax, (name, r) in zip(axes, res.items(), strict=True):
        ce = contour[name] * UM
        shade(ax, start, float(t[-1]))
        ax.plot(*envelope(r.time, ce), lw=0.7, **line_style(name))
        limits = steady_limits(r.time, [ce], start)
        if limits is not None:
            ax.set_ylim(*limits)
        ax.set_ylabel("e_c [µm]")
        m = r.time >= start
        steady = np.sqrt(np.mean(ce[m] ** 2)) if m.any() else np.nan
        ax.set_title(f"{name}: RMS {np.sqrt(np.mean(ce**2)):.4g} µm, steady {steady:.4g} µm",
                     fontsize=9, loc="left")  # fmt: skip
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{title}: contour error e_c, the distance to the path (scaled on the "
                 "steady window)", fontsize=10)  # fmt: skip
    return sheets.save(fig, "contour.png")


def _path_figure(comparison, contour: dict, sheets: Sheets, title: str) -> Path:
    """A panel per controller (their paths would hide one another): the desired path and
    the actual one over the steady window, its distance to the path magnified by one
    factor for all."""
    from scipy.spatial import cKDTree

    res = comparison.results
    scenario = comparison.scenario
    t = next(iter(res.values())).time
    steady = t >= scenario.steady_after
    if not steady.any():
        steady = np.ones_like(t, dtype=bool)
    dense = scenario.trajectory.sample(np.linspace(t[0], t[-1], DENSE_SAMPLES))[:, :, 0]
    size = float(np.max(np.ptp(dense, axis=0)))
    worst = max((float(np.nanmax(ce[steady])) for ce in contour.values()), default=0.0)
    factor = nice_factor(0.1 * size / worst) if worst > 0 else 1.0
    tree = cKDTree(dense)
    n = len(res)
    fig, axes = sheets.figure(3.6 if n > 1 else 7.4, 1, n, share="xy",
                              width=9.0 if n > 1 else 7.0)  # fmt: skip
    desired = dense[:: max(1, dense.shape[0] // PATH_POINTS)] * MM
    for ax, name in zip(axes[0], res, strict=True):
        ax.plot(desired[:, 0], desired[:, 1], color=TRUE_COLOUR, ls=":", lw=0.9, label="desired")
        p = res[name].points[steady]
        p = p[:: max(1, p.shape[0] // PATH_POINTS)]
        nearest = dense[tree.query(p)[1]]
        magnified = (nearest + factor * (p - nearest)) * MM
        ax.plot(magnified[:, 0], magnified[:, 1], lw=0.9, label=name, **line_style(name))
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(name, fontsize=9, loc="left")
        ax.set_xlabel("x [mm]")
    axes[0, 0].set_ylabel("y [mm]")
    fig.suptitle(f"{title}: path over the steady window, contour error magnified x{factor:g}",
                 fontsize=10)  # fmt: skip
    return sheets.save(fig, "path.png", f"drawn: desired path (dotted) + {factor:g} x the error")


def _reversals_figure(comparison, contour: dict, reversals, sheets: Sheets, title: str) -> Path:
    """The contour error around each velocity reversal (at most four), every controller."""
    res = comparison.results
    window = comparison.scenario.contour_window
    gaps = np.diff(reversals)
    delta = min(1e-3, 0.25 * float(gaps.min())) if gaps.size else 1e-3
    around = np.column_stack([reversals - delta, reversals + delta]).ravel()
    velocity = comparison.scenario.trajectory.sample(around)[:, :, 1]
    before, after = velocity[0::2], velocity[1::2]
    fig, axes = sheets.figure(3.9, 1, reversals.size, share="y",
                              width=max(9.0, 3.2 * reversals.size))  # fmt: skip
    for k, (ax, tr) in enumerate(zip(axes[0], reversals, strict=True)):
        ax.axvspan(0.0, window * 1e3, color=WINDOW_COLOUR, zorder=0, lw=0)
        for name, r in res.items():
            m = (r.time >= tr - 0.5 * window) & (r.time <= tr + 2.0 * window)
            ax.plot((r.time[m] - tr) * 1e3, contour[name][m] * UM, lw=0.9, label=name,
                    **line_style(name))  # fmt: skip
        ax.axvline(0.0, color="k", lw=0.5)
        ax.set_xlabel(f"t - {tr:.3f} s [ms]")
        axes_reversing = [
            a for i, a in enumerate("xy") if np.sign(before[k, i]) != np.sign(after[k, i])
        ]
        ax.set_title(f"{' and '.join(axes_reversing) or 'an axis'} reverses at {tr:.3f} s",
                     fontsize=9)  # fmt: skip
    axes[0, 0].set_ylabel("contour error e_c [µm]")
    axes[0, -1].legend(fontsize=7, frameon=False)
    fig.suptitle(f"{title}: quadrant glitches at velocity reversals", fontsize=10)
    return sheets.save(fig, "reversals.png", "shaded: the reversal_peak window")
