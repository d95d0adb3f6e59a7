"""One look per controller across every figure of every command, and one way to draw them.

:func:`controller_style` gives the colour, line style and marker of a controller
name; the comparison, sweep and identification figures all draw with it, so the
ASMC is the same blue everywhere. Colours are the Okabe-Ito palette (readable
with the common colour-vision deficiencies); unknown names get a stable pick.

:func:`new_figure` and :func:`save_png` are the figure and the PNG writer of
every command: a plain :class:`~matplotlib.figure.Figure` (no pyplot state) on
an Agg canvas that rasterises each distinct text once per process, written as a
palette PNG; :class:`FigureCache` hands the same figure out again, so its axes and
ticks are made once. Drawing is most of the time a command spends writing its
outputs; these keep it short without drawing anything less.
"""

from __future__ import annotations

import functools
import math
import zlib
from pathlib import Path

#: Display units: m -> µm, m -> mm.
UM = 1e6
MM = 1e3
UM_LABEL = "µm"

_PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
_STYLES = {
    "asmc": ("#0072B2", "-", "o"),
    "pid": ("#D55E00", "--", "s"),
    "smc": ("#009E73", "-.", "^"),
    "asmc-integral": ("#CC79A7", "-", "*"),
    "pd": ("#000000", ":", "v"),
    "pid-lugre": ("#E69F00", (0, (5, 1, 1, 1)), "D"),
    "asmc-fixed": ("#56B4E9", (0, (3, 1, 1, 1, 1, 1)), "P"),
}
_DASHES = ("-", "--", "-.", ":")
#: Colour of true (plant) signals and references.
TRUE_COLOUR = "#333333"
#: Colour of fitted or simulated models against measured data (identification figures):
#: outside the controllers' palette, so it is never mistaken for one.
MODEL_COLOUR = "#882255"
#: Fill of the steady window / reversal windows.
WINDOW_COLOUR = "#e8e8e8"
#: Resolution of every PNG [dots per inch].
DPI = 100
#: rcParams of every figure. Titles sit at a fixed height: matplotlib otherwise
#: measures every tick label of the panel to lift the title clear of them (a fifth of
#: the drawing time), and ours never collide (tick labels are below the panel).
RC = {"axes.titley": 1.0, "axes.titlesize": 10, "figure.titlesize": 11}


def controller_style(name: str) -> dict:
    """Matplotlib keyword arguments (``color``, ``linestyle``, ``marker``) of controller
    ``name``; the same name always gets the same style."""
    key = str(name).lower()
    if key in _STYLES:
        color, linestyle, marker = _STYLES[key]
    else:
        h = zlib.crc32(key.encode())
        color, linestyle, marker = _PALETTE[h % len(_PALETTE)], _DASHES[h % 4], "x"
    return {"color": color, "linestyle": linestyle, "marker": marker}


def line_style(name: str) -> dict:
    """:func:`controller_style` without the marker (dense curves)."""
    style = controller_style(name)
    return {"color": style["color"], "linestyle": style["linestyle"]}


def marker_style(name: str) -> dict:
    """:func:`controller_style` as points (scatter plots): colour and marker, no line."""
    style = controller_style(name)
    return {"color": style["color"], "marker": style["marker"], "linestyle": "none"}


def plain_log_axis(axis) -> None:
    """Label the log-scale ``axis`` (an ``ax.xaxis``/``ax.yaxis``) with plain decimals
    (0.001, 1, 20): matplotlib's own 10^k labels are mathtext, whose parser costs about a
    second to build. Minor ticks sit at 2 and 5 times each power of ten, labelled when the
    axis spans less than two decades."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    def minor(value, _):
        lo, hi = sorted(axis.get_view_interval())
        return f"{value:g}" if lo > 0 and hi / lo < 100 else ""

    axis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    axis.set_minor_formatter(FuncFormatter(minor))


def styled(function):
    """Decorator: run ``function`` under :data:`RC` (settings apply when axes are made)."""

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        import matplotlib

        with matplotlib.rc_context(RC):
            return function(*args, **kwargs)

    return wrapper


def new_figure(width: float, height: float, dpi: int = DPI):
    """An empty ``width`` x ``height`` inch Figure on the fast Agg canvas; make its axes
    under :func:`styled` (or :data:`RC`) to get the shared settings."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi)
    _canvas_class()(fig)
    return fig


class FigureCache:
    """Blank figures handed out again once saved: making axes and their ticks is half
    the time of a small line plot, so every figure of a command is drawn in turn on the
    same axes, laid out again for each.

    ``grid(rows, cols, width, height)`` gives a blank figure and its ``(rows, cols)``
    axes (the axes of the last figure, moved onto a new grid; those not needed hidden,
    more made when it has too few); ``stack(n, ...)`` is ``n`` panels over a common time
    axis. Axes are never matplotlib-shared (that would tie the layouts together);
    ``share="x"``/``"y"``/``"xy"`` instead shows those tick labels on the outer panels
    only, and :func:`share_limits` (before drawing) gives the panels common limits.
    ``release(fig)`` takes a figure back after :func:`save_png` (do not use it after):
    data artists, titles, labels, legends, scales (and so tick locators and formatters),
    margins, limits, aspect and visibility are reset.
    """

    def __init__(self):
        self._free: list = []

    def grid(self, rows: int, cols: int, width: float, height: float, *, share: str = "",
             width_ratios=None):  # fmt: skip
        """A blank ``width`` x ``height`` figure and its ``(rows, cols)`` array of axes."""
        import numpy as np

        n = rows * cols
        if self._free:
            fig = self._free.pop()
            fig.set_size_inches(width, height)
        else:
            fig = new_figure(width, height)
        spec = fig.add_gridspec(rows, cols, width_ratios=width_ratios)
        while len(fig.axes) < n:
            k = len(fig.axes)
            fig.add_subplot(spec[k // cols, k % cols])
        for i, ax in enumerate(fig.axes):
            if i < n:
                ax.set_subplotspec(spec[i // cols, i % cols])
            ax.set_visible(i < n)
            bottom, left = i // cols == rows - 1, i % cols == 0
            ax.xaxis.set_tick_params(which="both", labelbottom=bottom or "x" not in share)
            ax.yaxis.set_tick_params(which="both", labelleft=left or "y" not in share)
        fig.servogantry_share = (share, fig.axes[:n])
        return fig, np.array(fig.axes[:n], dtype=object).reshape(rows, cols)

    def stack(self, n: int, width: float, height: float):
        """A blank figure and its ``n`` panels, stacked over a common x axis (1-D array)."""
        fig, axes = self.grid(n, 1, width, height, share="x")
        return fig, axes[:, 0]

    def release(self, fig) -> None:
        if getattr(fig, "servogantry_share", None) is None:
            return  # not one of ours
        _blank(fig)
        self._free.append(fig)


def share_limits(fig) -> None:
    """Give the panels of a :class:`FigureCache` figure common limits along the axes it
    was asked to share (the union of their own)."""
    share, axes = getattr(fig, "servogantry_share", ("", []))
    for which in share:
        limits = [getattr(ax, f"get_{which}lim")() for ax in axes]
        lo, hi = min(min(lim) for lim in limits), max(max(lim) for lim in limits)
        for ax in axes:
            getattr(ax, f"set_{which}lim")(lo, hi)


def _blank(fig) -> None:
    """Back to a blank figure (as far as :class:`FigureCache` says), its axes kept."""
    import matplotlib

    fig.servogantry_share = ("", [])
    ticks = ("majloc", "majfmt", "minloc", "minfmt")
    for ax in fig.axes:
        for artist in (*ax.lines, *ax.patches, *ax.collections, *ax.texts, *ax.images):
            artist.remove()
        ax.containers.clear()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        for loc in ("left", "center", "right"):
            ax.set_title("", loc=loc)
        ax.set_xlabel("")
        ax.set_ylabel("")
        for axis, set_scale in ((ax.xaxis, ax.set_xscale), (ax.yaxis, ax.set_yscale)):
            if axis.get_scale() != "linear" or not all(
                getattr(axis, f"isDefault_{t}", False) for t in ticks
            ):
                set_scale("linear")  # which also restores the default locators and formatters
        ax.margins(matplotlib.rcParams["axes.xmargin"], matplotlib.rcParams["axes.ymargin"])
        ax.set_aspect("auto")
        ax.relim()
        ax.set_autoscale_on(True)
    title = fig.suptitle("")  # kept, blank: the next suptitle() reuses it
    for artist in (*fig.texts, *fig.legends):
        if artist is not title:
            artist.remove()
    fig.__dict__.pop("legend_outside", None)


def save_png(fig, path: Path, compress_level: int = 3) -> Path:
    """Render ``fig`` and write it as a palette PNG (at most 256 colours: a third of the
    size of an RGB PNG of a line plot, and quicker to write)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    if not isinstance(fig.canvas, FigureCanvasAgg):  # a Figure made without new_figure
        _canvas_class()(fig)
    fig.canvas.draw()
    size = fig.canvas.get_width_height(physical=True)
    rgba = Image.frombuffer("RGBA", size, fig.canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
    image = rgba.convert("RGB").quantize(256, method=Image.Quantize.FASTOCTREE)
    image.save(path, format="PNG", compress_level=compress_level)
    return Path(path)


#: Distinct texts kept rasterised and measured for reuse (tick labels, axis labels and
#: captions repeat across the panels and figures of a command).
TEXT_CACHE_SIZE = 2048


def _font_key(prop) -> tuple:
    return (
        tuple(prop.get_family()), prop.get_style(), prop.get_variant(), prop.get_weight(),
        prop.get_stretch(), prop.get_size_in_points(), prop.get_file(),
    )  # fmt: skip


def _height_metrics(prop, dpi: float) -> tuple:
    """(ascent, descent, line gap) [pixels] of the font of ``prop``, as matplotlib's
    ``Text`` reads them from the font's OS/2 or hhea table; Nones when it has neither."""
    from matplotlib.font_manager import fontManager, get_font

    font = get_font(fontManager._find_fonts_by_props(prop))
    for table_name, gap, ascent, descent in (
        ("OS/2", "sTypoLineGap", "sTypoAscender", "sTypoDescender"),
        ("hhea", "lineGap", "ascent", "descent"),
    ):
        table = font.get_sfnt_table(table_name)
        if table is None:
            continue
        scale = prop.get_size_in_points() * dpi / 72 / font.get_sfnt_table("head")["unitsPerEm"]
        return table[ascent] * scale, -table[descent] * scale, table[gap] * scale
    return None, None, None


@functools.cache
def _canvas_class():
    """FigureCanvasAgg whose renderer lays out, hints and rasterises each distinct plain
    (non-math) text once per process, as one FreeType bitmap, and reuses it (colour and
    angle apply when it is blended in). matplotlib 3.11 lays out and renders every glyph
    of every text apart on every draw, which is most of the time of a line plot; the
    glyphs are the same, placed to within a pixel (whole-pixel advances). Math text, and
    any matplotlib without FreeType's whole-string calls, take matplotlib's own path."""
    import matplotlib
    import numpy as np
    from matplotlib import ft2font
    from matplotlib.backends import backend_agg

    base = backend_agg.RendererAgg
    fast = hasattr(base, "_prepare_font")
    fast = fast and all(
        hasattr(ft2font.FT2Font, a)
        for a in ("set_text", "draw_glyphs_to_bitmap", "get_image", "get_bitmap_offset")
    )
    texts: dict[tuple, tuple] = {}  # (width, height, descent, bitmap, xo, yo) by text
    heights: dict[tuple, tuple] = {}

    def remember(cache: dict, key: tuple, value: tuple) -> tuple:
        if len(cache) >= TEXT_CACHE_SIZE:
            del cache[next(iter(cache))]  # the oldest
        cache[key] = value
        return value

    class Renderer(base):
        def _text(self, s, prop, antialiased: bool) -> tuple:
            """Extent and bitmap of ``s``: one layout, kept (most measured texts are drawn,
            and every drawn text is measured first)."""
            flags = backend_agg.get_hinting_flag()
            key = (s, _font_key(prop), self.dpi, flags, antialiased)
            found = texts.get(key)
            if found is None:
                font = self._prepare_font(prop)
                font.set_text(s, 0.0, flags=flags)
                w, h = font.get_width_height()
                font.draw_glyphs_to_bitmap(antialiased=antialiased)
                xo, yo = font.get_bitmap_offset()
                bitmap = np.array(font.get_image())
                found = (w / 64, h / 64, font.get_descent() / 64, bitmap, xo / 64, yo / 64)
                remember(texts, key, found)
            return found

        def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
            if ismath or not fast:
                return super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)
            _, _, descent, image, xo, yo = self._text(s, prop, bool(gc.get_antialiased()))
            a = math.radians(angle)
            x = round(x + xo + descent * math.sin(a))
            y = round(y + yo + descent * math.cos(a))
            self._renderer.draw_text_image(image, x, y + 1, angle, gc)

        def _get_font_height_metrics(self, prop):
            # matplotlib's Text asks a renderer for this first (else it reads the font's
            # tables for every text it lays out); the same numbers, once per font
            key = (_font_key(prop), self.dpi)
            found = heights.get(key)
            if found is None:
                found = remember(heights, key, _height_metrics(prop, self.dpi))
            return found

        def get_text_width_height_descent(self, s, prop, ismath):
            if ismath or not fast:
                return super().get_text_width_height_descent(s, prop, ismath)
            antialiased = bool(matplotlib.rcParams["text.antialiased"])
            return self._text(s, prop, antialiased)[:3]

    class Canvas(backend_agg.FigureCanvasAgg):
        def get_renderer(self):
            w, h = self.get_width_height(physical=True)
            key = w, h, self.figure.dpi
            if getattr(self, "_lastKey", None) != key:
                self.renderer = Renderer(w, h, self.figure.dpi)
                self._lastKey = key
            return self.renderer

    return Canvas
