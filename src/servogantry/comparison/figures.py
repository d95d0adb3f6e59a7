"""PNG figures of a comparison, meant for a report (matplotlib Agg, no pyplot state).

Every figure draws each controller with :func:`~servogantry.simulation.style.controller_style`
(one colour and line style per controller name, in every command), gives each
controller its own panel where curves would hide one another, scales on the
steady window (shaded) so the start transient does not set the scale, shows µm
and units on every axis, and carries a caption line with Ts, the encoder
resolution and where the gains came from.

Drawing is most of the time ``servogantry run`` spends writing, so it is kept
cheap without changing what is drawn: dense traces become a min/max envelope per
pixel column (the same picture as every sample), every figure is drawn in turn on
the same axes (laid out again), and texts are rasterised once per process
(:mod:`servogantry.simulation.style`).
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from servogantry.comparison.gantry_plots import path_figures
from servogantry.comparison.plotting import (
    ENVELOPE_BUCKETS,
    Sheets,
    caption,
    envelope,
    legend_right,
    reversal_instants,
    shade,
    steady_limits,
)
from servogantry.simulation.metrics import METRIC_NAMES
from servogantry.simulation.motion_metrics import cumulative_spectrum
from servogantry.simulation.style import (
    MM,
    TRUE_COLOUR,
    UM,
    line_style,
    new_figure,
    plain_log_axis,
    save_png,
    styled,
)

__all__ = ["comparison_figures", "envelope", "gantry_figures", "summary_figure", "warm_up",
           "write_figures"]  # fmt: skip

#: The error metrics drawn side by side in the summary [m, shown in µm].
ERROR_METRICS = tuple(k for k in METRIC_NAMES if "error" in k)
CONTOUR_METRICS = ("contour_rms", "contour_max", "reversal_peak")


@styled
def warm_up() -> None:
    """Draw and encode a small figure in memory: matplotlib's first drawing loads fonts and
    builds caches (about 0.1 s), here once, before the processes that share the figures
    are forked (they inherit it)."""
    import io

    fig = new_figure(2.0, 1.0)
    ax = fig.add_subplot()
    ax.plot([0.0, 1.0], [0.0, 1.0])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("e [µm]")
    save_png(fig, io.BytesIO())


@styled
def write_figures(comparison, out_dir: Path, sheets: Sheets | None = None) -> list[Path]:
    """Every figure of a comparison: :func:`comparison_figures`, and for a gantry
    :func:`gantry_figures` too (drawn on the same reused figures)."""
    sheets = sheets or Sheets(out_dir, "")
    written = comparison_figures(comparison, out_dir, sheets=sheets)
    if comparison.is_gantry:
        written += gantry_figures(comparison, out_dir, sheets=sheets)
    return written


@styled
def comparison_figures(comparison, out_dir: Path, sheets: Sheets | None = None) -> list[Path]:
    """The figures of a comparison (one set per axis for a gantry, ``*_x.png``, ``*_y.png``),
    then ``summary.png``, the metrics across controllers."""
    sheets = sheets or Sheets(out_dir, "")
    title = f"{comparison.scenario.name} ({comparison.protocol} protocol)"
    written = []
    if not comparison.is_gantry:
        sheets.caption = caption(comparison, next(iter(comparison.results.values())))
        written += _axis_figures(comparison, comparison.results, title, sheets, "")
    else:
        for axis in ("x", "y"):
            per_axis = {name: r.axis(axis) for name, r in comparison.results.items()}
            sheets.caption = caption(comparison, next(iter(per_axis.values())))
            written += _axis_figures(comparison, per_axis, f"{title}, {axis} axis", sheets,
                                     f"_{axis}")  # fmt: skip
    summary = partial(summary_figure, comparison, Path(out_dir) / "summary.png", sheets)
    written.append(sheets.draw("summary.png", summary))
    return written


@styled
def gantry_figures(comparison, out_dir: Path, sheets: Sheets | None = None) -> list[Path]:
    """``path.png`` (magnified contour error), ``contour.png``, ``reversals.png``."""
    first = next(iter(comparison.results.values()))
    sheets = sheets or Sheets(out_dir, "")
    sheets.caption = caption(comparison, first.x)
    return path_figures(comparison, sheets)


def _axis_figures(comparison, res: dict, title: str, sheets: Sheets, suffix: str) -> list[Path]:
    start = comparison.scenario.steady_after
    t_end = max(float(r.time[-1]) for r in res.values())
    reversals = reversal_instants(next(iter(res.values())))
    span = (start, t_end)
    jobs = [(f"tracking{suffix}.png", partial(_tracking_figure, sheets, res, title, span,
                                              reversals, suffix))]  # fmt: skip
    panels = (("error", UM, "e [µm]", "tracking error", True),
              ("command", 1.0, "u [V]", "command", False))  # fmt: skip
    for signal, scale, ylabel, what, rms in panels:
        name = f"{signal}{suffix}.png"
        jobs.append((name, partial(_signal_panels, sheets, res, signal, scale, ylabel,
                                   f"{title}: {what}", start, t_end, name, rms)))  # fmt: skip
    if reversals.size:
        jobs.append((f"reversal{suffix}.png", partial(_reversal_figure, sheets, res, reversals,
                                                      start, title, suffix)))  # fmt: skip
    jobs.append((f"friction{suffix}.png", partial(_friction_figure, sheets, res, start, t_end,
                                                  title, suffix)))  # fmt: skip
    adaptive = {n: r for n, r in res.items() if r.params["controller"].get("adapt")}
    if adaptive:
        jobs.append((f"estimates{suffix}.png", partial(_estimates_figure, sheets, adaptive,
                                                       start, t_end, title, suffix)))  # fmt: skip
    sliding = {n: r for n, r in res.items() if "s" in r.signal_names}
    if sliding:
        name = f"sliding{suffix}.png"
        jobs.append((name, partial(_signal_panels, sheets, sliding, "s", MM, "s [mm/s]",
                                   f"{title}: sliding variable", start, t_end, name)))  # fmt: skip
    jobs.append((f"spectrum{suffix}.png", partial(_spectrum_figure, sheets, res, start, title,
                                                  suffix)))  # fmt: skip
    return [sheets.draw(name, job) for name, job in jobs]


def _spectrum_figure(sheets, res, start, title, suffix) -> Path:
    """Cumulative power spectrum of e over the steady window: the RMS [µm] of e up to each
    frequency [Hz, log]; one line per controller (they end at their steady RMS)."""
    fig, grid = sheets.figure(3.6)
    ax = grid[0, 0]
    for name, r in res.items():
        f, rms = cumulative_spectrum(r, start)
        if f.size > 1:
            # a rising curve on a log axis: points evenly spaced in log f, about two per pixel
            # column, draw what every point would (the curve between them does not fall)
            keep = np.unique(np.geomspace(1, f.size - 1, 2 * ENVELOPE_BUCKETS).astype(int))
            ax.plot(f[keep], rms[keep] * UM, lw=1.0, label=name, **line_style(name))
    ax.set_xscale("log")
    plain_log_axis(ax.xaxis)
    ax.set(xlabel="frequency [Hz] (log)", ylabel="RMS of e below f [µm]",
           title=f"{title}: cumulative power spectrum of e (t ≥ {start:g} s)")  # fmt: skip
    legend_right(ax)
    note = (
        "periodogram; the lowest frequency includes the mean of e (0 Hz); each curve "
        "ends at the steady RMS e; a step marks a frequency carrying error"
    )
    return sheets.save(fig, f"spectrum{suffix}.png", note)


def _tracking_figure(sheets, res, title, span, reversals, suffix) -> Path:
    """What the scenario asks (reference and its velocity) and |e| of every controller on a
    log scale."""
    any_run = next(iter(res.values()))
    fig, (a, v, e) = sheets.panels(3)
    t = any_run.time
    a.plot(*envelope(t, any_run["reference"] * MM), color=TRUE_COLOUR, lw=1.0)
    a.set(ylabel="yd [mm]", title=f"{title}: reference yd, yd' and |tracking error e|")
    v.plot(*envelope(t, any_run["reference_velocity"] * MM), color=TRUE_COLOUR, lw=1.0)
    v.set(ylabel="yd' [mm/s]")
    for ax in (a, v, e):
        shade(ax, *span)
        if reversals.size:  # one artist for all of them
            ax.vlines(reversals, 0, 1, transform=ax.get_xaxis_transform(), colors="0.6",
                      lw=0.5, linestyles=":")  # fmt: skip
    for name, r in res.items():
        ae = np.maximum(np.abs(r["error"]) * UM, 1e-4)  # floor 0.1 nm: log scale
        e.plot(*envelope(r.time, ae), lw=0.8, label=name, **line_style(name))
    e.set_yscale("log")
    plain_log_axis(e.yaxis)
    e.set(xlabel="time [s]", ylabel="|e| [µm] (log)")
    legend_right(e)
    return sheets.save(fig, f"tracking{suffix}.png", "dotted: reversals")


def _signal_panels(sheets, res, signal, scale, ylabel, title, start, t_end, name, rms=False):
    fig, axes = sheets.panels(len(res))
    for ax, (controller, r) in zip(axes, res.items(), strict=True):
        y = r[signal] * scale
        shade(ax, start, t_end)
        label = controller
        if rms:
            m = r.time >= start
            steady = np.sqrt(np.mean(y[m] ** 2)) if m.any() else np.nan
            label = f"{controller}: RMS {np.sqrt(np.mean(y**2)):.4g} µm, steady {steady:.4g} µm"
        ax.plot(*envelope(r.time, y), lw=0.7, label=label, **line_style(controller))
        limits = steady_limits(r.time, [y], start)
        if limits is not None:
            ax.set_ylim(*limits)
        ax.set_ylabel(ylabel)
        ax.set_title(label, fontsize=9, loc="left")
    fig.suptitle(f"{title} (scaled on the steady window)", fontsize=10)
    axes[-1].set_xlabel("time [s]")
    return sheets.save(fig, name)


def _reversal_figure(sheets, res, reversals, start, title, suffix) -> Path:
    """Zoom on the first velocity reversal in the steady window (else the first one)."""
    steady = reversals[reversals >= start]
    tr = float(steady[0] if steady.size else reversals[0])
    gaps = np.diff(reversals)
    half = 0.1 * (float(gaps.min()) if gaps.size else 0.5)
    fig, axes = sheets.panels(len(res))
    for ax, (name, r) in zip(axes, res.items(), strict=True):
        m = (r.time >= tr - half) & (r.time <= tr + half)
        ax.plot((r.time[m] - tr) * 1e3, r["error"][m] * UM, lw=1.0, label=name, **line_style(name))
        ax.axvline(0.0, color="0.5", lw=0.6, ls=":")
        ax.set_ylabel("e [µm]")
        ax.set_title(name, fontsize=9, loc="left")
    axes[-1].set_xlabel(f"t - {tr:.4g} s [ms] (velocity reversal at 0)")
    fig.suptitle(f"{title}: tracking error at a velocity reversal", fontsize=10)
    return sheets.save(fig, f"reversal{suffix}.png")


def _friction_figure(sheets, res, start, t_end, title, suffix) -> Path:
    """Each controller's own true friction against its own estimate (same run)."""
    fig, axes = sheets.panels(len(res))
    for ax, (name, r) in zip(axes, res.items(), strict=True):
        shade(ax, start, t_end)
        true = r["friction_force"]
        ax.plot(*envelope(r.time, true), color=TRUE_COLOUR, lw=1.0, label=f"true F_f ({name} run)")
        shown = [true]
        if "friction_estimate" in r.signal_names and np.any(r["friction_estimate"] != 0.0):
            estimate = r["friction_estimate"]
            ax.plot(*envelope(r.time, estimate), lw=0.8, label=f"{name} estimate",
                    **line_style(name))  # fmt: skip
            shown.append(estimate)
        limits = steady_limits(r.time, shown, start)
        if limits is not None:
            ax.set_ylim(*limits)
        ax.set_ylabel("F_f [N]")
        ax.set_title(name, fontsize=9, loc="left")
        legend_right(ax)
    fig.suptitle(f"{title}: friction force, true and estimated (same run; scaled on the "
                 "steady window)", fontsize=10)  # fmt: skip
    axes[-1].set_xlabel("time [s]")
    return sheets.save(fig, f"friction{suffix}.png")


def _estimates_figure(sheets, adaptive, start, t_end, title, suffix) -> Path:
    """The adaptive controllers' θ̂ (over their nominal values) and D̂."""
    fig, (a1, a2) = sheets.panels(2)
    for name, r in adaptive.items():
        nominal = _nominal_thetas(r.params)
        colour = line_style(name)["color"]
        for i, ls in enumerate(("-", "--", ":")):
            a1.plot(*envelope(r.time, r[f"theta{i + 1}_hat"] / nominal[i]), lw=0.9,
                    color=colour, ls=ls, label=f"{name} θ{i + 1}_hat / nominal")  # fmt: skip
        a2.plot(*envelope(r.time, r["D_hat"]), lw=0.8, label=f"{name} D_hat", **line_style(name))
    a1.set(ylabel="θ_hat / nominal [-]")
    a2.set(xlabel="time [s]", ylabel="D_hat [m/s²]")
    for ax in (a1, a2):
        shade(ax, start, t_end)
        legend_right(ax)
    fig.suptitle(f"{title}: adaptive estimates", fontsize=10)
    return sheets.save(fig, f"estimates{suffix}.png")


def _nominal_thetas(params: dict) -> np.ndarray:
    """theta1..3 of eq. (7) from a run's nominal model."""
    f, M = params["nominal_friction"], params["nominal_axis"]["M"]
    return np.array([f["beta0"] / M, f["beta1"] / M, f["beta1"] * f["sigma0"] / M])


def _bars(ax, groups: list[str], values: dict[str, list[float]], log: bool = False) -> None:
    """Grouped bars: one group per entry of ``groups``, one bar per controller in it, in
    the controller's colour, each labelled with its value (upright when a bar is narrower
    than its label; one group: no group label). ``log``: a logarithmic value axis when the
    values span more than :data:`LOG_SPAN` (one controller far off the others)."""
    n = max(len(values), 1)
    width = 0.8 / n
    pixels = ax.get_position().width * ax.figure.bbox.width * width / max(len(groups), 1)
    labels = [f"{v:.3g}" for vals in values.values() for v in vals]
    upright = pixels < LABEL_CHAR_PIXELS * max((len(t) for t in labels), default=1)
    for j, (name, vals) in enumerate(values.items()):
        x = np.arange(len(groups)) + (j - (n - 1) / 2) * width
        bars = ax.bar(x, vals, width=width, color=line_style(name)["color"], label=name)
        ax.bar_label(bars, fmt="%.3g", fontsize=6.5, padding=1, rotation=90 if upright else 0)
    if len(groups) > 1:
        ax.set_xticks(np.arange(len(groups)), groups, fontsize=8)
    else:
        ax.set_xticks([])
    finite = [v for vals in values.values() for v in vals if np.isfinite(v) and v > 0]
    if log and finite and max(finite) > LOG_SPAN * min(finite):
        ax.set_yscale("log")
        ax.set_ylim(min(finite) / 3, max(finite) * 30)  # room for the labels and legend
    else:
        ax.margins(y=0.45 if upright else 0.3)


#: Width of one character of a bar's label at 6.5 points [pixels at 100 dpi].
LABEL_CHAR_PIXELS = 4.5
#: Largest over smallest error above which the error panel's axis is logarithmic.
LOG_SPAN = 100.0


#: Summary labels of the error metrics (their names are in the table of the report).
_SHORT = {"rms_error": "RMS", "max_error": "max", "mean_abs_error": "mean\n|e|",
          "rms_error_steady": "RMS\nsteady", "max_error_steady": "max\nsteady",
          "contour_rms": "RMS", "contour_max": "max",
          "reversal_peak": "reversal\npeak"}  # fmt: skip


@styled
def summary_figure(comparison, path: Path, sheets: Sheets | None = None) -> Path:
    """The metrics across controllers: the tracking errors side by side [µm], the RMS
    command [V] and its total variation per second [V/s]; a gantry has the errors of each
    axis, the contour error, and the command metrics of both axes side by side."""
    names = list(comparison.results)
    gantry = comparison.is_gantry
    first = next(iter(comparison.results.values()))
    sheets = sheets or Sheets(Path(path).parent, "")
    sheets.caption = caption(comparison, first.x if gantry else first)
    rows = 2 if gantry else 1
    ratios = (2.1, 1.45, 1.45) if gantry else (2.2, 1, 1)
    fig, grid = sheets.figure(0.9 + 2.5 * rows, rows, 3, width_ratios=ratios)
    ax = {"x": grid[0, 0], "u": grid[0, 1], "tv": grid[0, 2]}
    if gantry:
        ax |= {"y": grid[1, 0], "c": grid[1, 1]}
        grid[1, 2].set_visible(False)

    def metric(name, axis, key):
        return comparison.metrics[name][axis][key] if gantry else comparison.metrics[name][key]

    axes = ("x", "y") if gantry else ("x",)
    for axis in axes:
        _bars(ax[axis], [_SHORT[k] for k in ERROR_METRICS],
              {n: [metric(n, axis, k) * UM for k in ERROR_METRICS] for n in names},
              log=True)  # fmt: skip
        ax[axis].set(title=f"{axis} axis: tracking error" if gantry else "tracking error",
                     ylabel="error [µm]")  # fmt: skip
    groups = [f"{a} axis" for a in axes] if gantry else [""]
    _bars(ax["u"], groups, {n: [metric(n, a, "rms_u") for a in axes] for n in names})
    ax["u"].set(title="rms_u", ylabel="RMS command [V]")
    _bars(ax["tv"], groups,
          {n: [metric(n, a, "u_total_variation_per_s") for a in axes] for n in names})  # fmt: skip
    ax["tv"].set(title="u_total_variation_per_s", ylabel="command activity [V/s]")
    if gantry:
        _bars(ax["c"], [_SHORT[k] for k in CONTOUR_METRICS],
              {n: [comparison.metrics[n]["xy"][k] * UM for k in CONTOUR_METRICS]
               for n in names})  # fmt: skip
        ax["c"].set(title="contour error (distance to the path)", ylabel="contour error [µm]")
    ax["x"].legend(fontsize=7, frameon=False, loc="upper left", ncols=min(len(names), 2))
    for a in ax.values():
        a.title.set_fontsize(9)
    fig.suptitle(f"{comparison.scenario.name} ({comparison.protocol} protocol): metrics",
                 fontsize=10)  # fmt: skip
    return sheets.save(fig, Path(path).name, wspace=0.45)
