"""What every comparison figure shares: the reduction of dense traces to pixel resolution,
steady-window scaling, the caption, the layout and the PNG writing (on reused figures)."""

from __future__ import annotations

import multiprocessing
import os
import textwrap
import threading
from collections.abc import Callable
from pathlib import Path

# matplotlib and PIL load with this package, as the figures' module always did: at start-up
# of ``servogantry run``, not in the middle of writing its outputs
import matplotlib.backends.backend_agg
import matplotlib.figure  # noqa: F401
import numpy as np
import PIL.PngImagePlugin  # noqa: F401

from servogantry.simulation.style import WINDOW_COLOUR, FigureCache, save_png, share_limits

#: Drawing time of a figure relative to a panel-per-controller one (measured with the
#: default comparison; figures not named here count 1), for :class:`Sheets`' shares.
FIGURE_COST = {"summary": 3.0, "tracking": 2.0}
#: The figure drawn last (it changes matplotlib's state for the figures after it), always
#: in the last share.
LAST_SHARE = "summary"
#: Points kept per curve: a min/max pair per bucket (about 2 per pixel column).
ENVELOPE_BUCKETS = 1000
#: Width of the comparison figures [in] (900 pixels at 100 dpi).
WIDTH = 9.0
#: Height of one panel of a panel-per-controller figure [in].
PANEL_HEIGHT = 1.6
CAPTION_SIZE = 6.5


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = ENVELOPE_BUCKETS):
    """``(t, y)`` reduced to the minimum and maximum of each of ``buckets`` spans, in time
    order: the drawn curve covers exactly the range of the full one."""
    n = t.size
    if n <= 4 * buckets:
        return t, y
    k = n // buckets
    m = k * buckets
    block = y[:m].reshape(buckets, k)
    base = np.arange(buckets) * k
    lo, hi = base + block.argmin(axis=1), base + block.argmax(axis=1)
    idx = np.sort(np.concatenate([lo, hi, np.arange(m, n)]))
    return t[idx], y[idx]


def steady_limits(t, ys, start: float, pad: float = 0.08):
    """y limits covering every series of ``ys`` over ``t >= start`` (None: nothing finite)."""
    m = t >= start
    if not m.any():
        m = np.ones_like(t, dtype=bool)
    finite = [y[m][np.isfinite(y[m])] for y in ys]
    finite = [f for f in finite if f.size]
    if not finite:
        return None
    lo, hi = min(float(f.min()) for f in finite), max(float(f.max()) for f in finite)
    span = hi - lo or max(abs(hi), 1e-12)
    return lo - pad * span, hi + pad * span


def caption(comparison, run) -> str:
    """Scenario, Ts, encoder, where the gains came from, what the shading is, and which
    controllers' runs are not OK (their status: saturated, unstable or stopped)."""
    p = run.params
    bad = [f"{n} {comparison.status(n).status}" for n in comparison.results
           if not comparison.status(n).ok]  # fmt: skip
    return (
        f"{comparison.scenario.name}, Ts = {p['Ts'] * 1e6:g} µs, encoder resolution "
        f"{p['sensor']['resolution'] * 1e9:g} nm, noise {p['sensor']['noise_rms'] * 1e9:g} nm "
        f"RMS; gains: {comparison.gains_source}; shaded: steady window "
        f"t ≥ {comparison.scenario.steady_after:g} s"
        + (f"; NOT OK: {', '.join(bad)}" if bad else "")
    )


def reversal_instants(run) -> np.ndarray:
    """Sample instants where the reference velocity changes sign."""
    v = run["reference_velocity"]
    k = np.flatnonzero(np.signbit(v[1:]) != np.signbit(v[:-1]))
    return run.time[k + 1] if k.size else np.array([])


def shade(ax, start: float, end: float) -> None:
    """The steady window, behind the data."""
    ax.axvspan(start, end, color=WINDOW_COLOUR, zorder=0, lw=0)


def legend_right(ax, **kwargs) -> None:
    """The legend beside the panel, off the data (the figure keeps a right margin)."""
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, **kwargs)
    ax.figure.legend_outside = True


class Sheets:
    """Figures of one comparison written into ``out_dir``: blank figures from a
    :class:`~servogantry.simulation.style.FigureCache` (the costly axes are made once and
    laid out again for each figure), fixed margins and the caption at the foot of each.

    Figures go through :meth:`draw`; ``part = (k, n)`` makes only the k-th of n shares of
    them (other processes make the others: see :func:`draw_in_two`). Each figure goes to
    the share with the least drawing so far (:data:`FIGURE_COST`, in the order they are
    drawn), the summary (drawn last) to the last share, counted there from the start: the
    same choice in every process, and shares of about equal time."""

    def __init__(self, out_dir: Path, caption: str, part: tuple[int, int] = (0, 1)):
        self.out_dir = Path(out_dir)
        self.caption = caption
        self.cache = FigureCache()
        self.part = part
        self._loads = [0.0] * part[1]
        self._loads[-1] = FIGURE_COST[LAST_SHARE]

    def draw(self, name: str, build: Callable[[], Path]) -> Path:
        """``build()`` (which saves the figure ``name``) if it is this part's, else nothing;
        the figure's path either way."""
        kind = name.split(".")[0].split("_")[0]
        if kind == LAST_SHARE:
            share = self.part[1] - 1
        else:
            share = self._loads.index(min(self._loads))
            self._loads[share] += FIGURE_COST.get(kind, 1.0)
        return build() if share == self.part[0] else self.out_dir / name

    def figure(self, height, rows=1, cols=1, share="", width=WIDTH, width_ratios=None):
        """A blank figure and its ``(rows, cols)`` axes (``share``: see FigureCache)."""
        return self.cache.grid(rows, cols, width, height, share=share, width_ratios=width_ratios)

    def panels(self, n: int):
        """A blank figure of ``n`` stacked panels sharing the time axis, and the panels."""
        return self.cache.stack(n, WIDTH, 0.6 + PANEL_HEIGHT * n)

    def save(self, fig, name: str, note: str = "", wspace: float = 0.3) -> Path:
        """Lay ``fig`` out (fixed margins: a tight layout costs more than the drawing), put
        the caption (plus ``note``) at its foot, write ``name`` and hand the figure back."""
        height, width = fig.get_figheight(), fig.get_figwidth()
        legend = getattr(fig, "legend_outside", False)
        fig.subplots_adjust(left=1.0 / width, right=1 - (1.8 if legend else 0.27) / width,
                            bottom=0.75 / height, top=1 - 0.55 / height, hspace=0.55,
                            wspace=wspace)  # fmt: skip
        share_limits(fig)
        for ax in fig.axes:
            _place_labels(ax)
        text = self.caption + (f"; {note}" if note else "")
        fig.text(0.01, 0.01, wrap(fig, text, CAPTION_SIZE), fontsize=CAPTION_SIZE, color="0.3",
                 ha="left", va="bottom")  # fmt: skip
        path = save_png(fig, self.out_dir / name)
        self.cache.release(fig)
        return path


def draw_in_two(draw: Callable[[Sheets], list[Path]], out_dir: Path) -> Callable[[], list[Path]]:
    """Start ``draw(sheets)`` (a function saving figures on ``sheets`` into ``out_dir``)
    across two processes; returns ``finish()``, which draws this process's half and
    returns every path written once the other half is done.

    The second process is forked now, before the caller starts other work (the
    comparison's traces); each process makes every other figure (:meth:`Sheets.draw`),
    which about halves the drawing time on two cores. Without ``fork``, on one core or
    with threads running (a fork would copy their locks), everything is drawn here, in
    ``finish()``; so it is if the second process fails (its error is met again here).
    """
    out_dir = Path(out_dir)
    methods = multiprocessing.get_all_start_methods()
    if "fork" not in methods or (os.cpu_count() or 1) < 2 or threading.active_count() > 1:
        return lambda: draw(Sheets(out_dir, ""))
    context = multiprocessing.get_context("fork")
    reader, writer = context.Pipe(duplex=False)
    child = context.Process(target=_draw_part, args=(draw, out_dir, writer), daemon=True)
    child.start()
    writer.close()

    def finish() -> list[Path]:
        paths = draw(Sheets(out_dir, "", part=(0, 2)))
        try:
            done = reader.recv() == "done"
        except EOFError:  # the process died
            done = False
        reader.close()
        child.join()
        return paths if done and child.exitcode == 0 else draw(Sheets(out_dir, ""))

    return finish


def _draw_part(draw, out_dir: Path, conn) -> None:
    try:
        draw(Sheets(out_dir, "", part=(1, 2)))
        conn.send("done")
    except BaseException as error:  # reported, then met again by the parent's own drawing
        conn.send(repr(error))
    finally:
        conn.close()


#: Distance of the axis labels from the spines [in]: fixed, so matplotlib need not measure
#: every tick label of the panel and of the panels sharing its axis to place them (and the
#: labels of stacked panels line up).
YLABEL_OFFSET = 0.62
XLABEL_OFFSET = 0.27


def _place_labels(ax) -> None:
    pos = ax.get_position()
    fig = ax.figure
    ax.yaxis.set_label_coords(-YLABEL_OFFSET / (pos.width * fig.get_figwidth()), 0.5)
    ax.xaxis.set_label_coords(0.5, -XLABEL_OFFSET / (pos.height * fig.get_figheight()))


def wrap(fig, text: str, size: float) -> str:
    """``text`` in lines that fit the width of ``fig`` at ``size`` points, measured once
    (matplotlib's ``wrap=True`` measures it word by word, which is slow)."""
    from matplotlib.font_manager import FontProperties

    renderer = fig.canvas.get_renderer()
    width = renderer.get_text_width_height_descent(text, FontProperties(size=size), False)[0]
    room = 0.95 * fig.bbox.width
    if width <= room:
        return text
    chars = int(0.97 * len(text) * room / width)  # by the text's own mean glyph width
    return "\n".join(textwrap.wrap(text, width=chars))
