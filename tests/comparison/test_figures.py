"""Comparison figures: one colour per controller everywhere, no hidden curve, units on every
axis, the friction figure's true and estimated force from the same run, the gantry's figures;
and the drawing shortcuts (reused figures, texts rasterised once) change no pixel that
matters."""

from __future__ import annotations

import re

import matplotlib.colors as mcolors
import numpy as np
import pytest
from PIL import Image

import servogantry.comparison.figures as figures
import servogantry.comparison.plotting as plotting
from servogantry.comparison import run_comparison
from servogantry.simulation.scenario import load_scenario
from servogantry.simulation.style import FigureCache, controller_style, new_figure, save_png

NAMES = ["pid", "smc", "asmc"]


def _snapshot(fig) -> list[dict]:
    """What a saved figure shows, panel by panel (figures are reused once saved)."""
    panels = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        panels.append({
            "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(), "ylim": ax.get_ylim(),
            "title": ax.get_title(loc="left") or ax.get_title(),
            "yticklabels": ax.yaxis.get_tick_params().get("labelleft", True),
            "lines": [(ln.get_label(), mcolors.to_hex(ln.get_color()),
                       np.asarray(ln.get_ydata(), dtype=float)) for ln in ax.get_lines()],
        })  # fmt: skip
    return panels


def _draw(monkeypatch, comparison, out):
    captured = {}
    original = plotting.save_png

    def keep(fig, path):
        captured[path.stem] = _snapshot(fig)
        return original(fig, path)

    monkeypatch.setattr(plotting, "save_png", keep)
    written = figures.write_figures(comparison, out)
    return written, captured


@pytest.fixture(scope="module")
def sine():
    scenario = load_scenario("sine").model_copy(update={"duration": 1.5, "steady_after": 0.5})
    return run_comparison(scenario, NAMES)


@pytest.fixture(scope="module")
def drawn(sine, tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        written, captured = _draw(mp, sine, tmp_path_factory.mktemp("fig"))
    return sine, written, captured


@pytest.fixture(scope="module")
def gantry(tmp_path_factory):
    scenario = load_scenario("circle").model_copy(update={"duration": 1.6, "steady_after": 0.3})
    comparison = run_comparison(scenario, NAMES)
    with pytest.MonkeyPatch.context() as mp:
        written, captured = _draw(mp, comparison, tmp_path_factory.mktemp("gantry"))
    return comparison, written, captured


def test_the_figures_of_a_run(drawn):
    _, written, _ = drawn
    assert [p.stem for p in written] == ["tracking", "error", "command", "reversal", "friction",
                                         "estimates", "sliding", "spectrum",
                                         "summary"]  # fmt: skip
    for path in written:
        with Image.open(path) as image:
            assert image.format == "PNG" and image.mode == "P"  # palette PNG
            assert image.size[0] >= 900 and image.size[1] > 300


def test_each_controller_has_one_colour_in_every_figure(drawn):
    _, _, figs = drawn
    for name in NAMES:
        expected = mcolors.to_hex(controller_style(name)["color"])
        seen = {colour for panels in figs.values() for p in panels
                for label, colour, _ in p["lines"] if label.startswith(name)}  # fmt: skip
        assert seen == {expected}, (name, seen)


def test_every_axis_has_units_and_no_um(drawn, gantry):
    for figs in (drawn[2], gantry[2]):
        for stem, panels in figs.items():
            for p in panels:
                for label in (p["xlabel"], p["ylabel"]):
                    if label:
                        assert re.search(r"\[[^\]]+\]", label), (stem, label)  # a unit
                        assert "um" not in label.replace("µm", ""), (stem, label)
                assert p["ylabel"] or not p["yticklabels"], (stem, p["title"])


def test_no_curve_is_hidden_or_off_scale(drawn):
    _, _, figs = drawn
    for stem in ("error", "command"):
        panels = figs[stem]
        assert len(panels) == len(NAMES)  # a panel each: nothing drawn over another curve
        for p in panels:
            ((label, _, y),) = p["lines"]
            lo, hi = p["ylim"]
            inside = (y >= lo) & (y <= hi)
            assert inside.mean() > 0.9, (stem, label)  # only the transient clips
            assert np.ptp(y[inside]) > 0.2 * (hi - lo), (stem, label)


def test_friction_panels_compare_each_run_with_itself(drawn):
    comparison, _, figs = drawn
    for p, name in zip(figs["friction"], NAMES, strict=True):
        r = comparison.results[name]
        lines = {label: y for label, _, y in p["lines"]}
        assert set(lines) == ({f"true F_f ({name} run)", f"{name} estimate"} if name == "asmc"
                              else {f"true F_f ({name} run)"})  # fmt: skip
        np.testing.assert_array_equal(
            lines[f"true F_f ({name} run)"], figures.envelope(r.time, r["friction_force"])[1]
        )
        if name == "asmc":
            np.testing.assert_array_equal(
                lines["asmc estimate"], figures.envelope(r.time, r["friction_estimate"])[1]
            )


def test_envelope_keeps_the_range_of_every_pixel_column():
    t = np.linspace(0.0, 1.0, 100_001)
    y = np.sin(40 * t) + 0.01 * np.random.default_rng(0).standard_normal(t.size)
    te, ye = figures.envelope(t, y, buckets=500)
    assert te.size <= 2 * 500 + 200 and np.all(np.diff(te) >= 0)
    assert ye.min() == y.min() and ye.max() == y.max()


def test_gantry_figures(gantry):
    comparison, written, figs = gantry
    stems = [p.stem for p in written]
    for base in ("tracking", "error", "command", "friction", "estimates", "sliding", "spectrum"):
        assert f"{base}_x" in stems and f"{base}_y" in stems
    assert {"summary", "path", "contour", "reversals"} <= set(stems)
    # the path: a panel per controller, each with the desired path under its own
    assert [p["title"] for p in figs["path"]] == NAMES
    for p, name in zip(figs["path"], NAMES, strict=True):
        assert [label for label, _, _ in p["lines"]] == ["desired", name]
    # the contour error: the same numbers as the run's own
    for p, name in zip(figs["contour"], NAMES, strict=True):
        ce = comparison.results[name].contour_error * 1e6
        assert p["lines"][0][2].max() == pytest.approx(ce.max())
    # reversals in the steady window, named by the axis that reverses
    titles = [p["title"] for p in figs["reversals"]]
    assert titles and all(" reverses at " in t for t in titles)
    assert all(float(t.split(" at ")[1].split()[0]) >= 0.3 for t in titles)


def _pixels(path) -> np.ndarray:
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"), dtype=np.int16)


def test_a_reused_figure_draws_what_a_fresh_one_does(drawn, tmp_path):
    """The command figure drawn on its own (fresh axes) and after other figures (time
    series, a log scale, bar charts with fixed ticks) on the same axes: the same picture."""
    comparison, _, _ = drawn
    fresh = plotting.Sheets(tmp_path, "caption")
    res = comparison.results
    path = figures._signal_panels(fresh, res, "command", 1.0, "u [V]", "t", 0.5, 1.5, "a.png")
    reused = plotting.Sheets(tmp_path, "caption")
    for signal in ("error", "friction_force", "reference"):  # other contents first
        figures._signal_panels(reused, res, signal, 1e6, "y [µm]", "other", 0.0, 1.5, "x.png")
    figures._friction_figure(reused, res, 0.5, 1.5, "other", "")
    figures.summary_figure(comparison, tmp_path / "summary.png", reused)  # bars, fixed ticks
    reused.caption = "caption"  # (the summary put the run's own)
    again = figures._signal_panels(reused, res, "command", 1.0, "u [V]", "t", 0.5, 1.5, "b.png")
    np.testing.assert_array_equal(_pixels(path), _pixels(again))


@pytest.mark.parametrize(
    ("text", "size", "rotation"),
    [("asmc: RMS 0.1226 µm, steady 0.1226 µm", 9, 0), ("e [µm]", 10, 90), ("θ̂ ≥ 1, 0.0001", 10, 0),
     ("sine, Ts = 100 µs, encoder resolution 100 nm; gains: protocol 1", 6.5, 0)],
)  # fmt: skip
def test_texts_look_as_matplotlib_draws_them(tmp_path, text, size, rotation):
    """A text rasterised once and reused (style.py) against matplotlib's own drawing: the
    same ink in the same box (glyphs may sit a fraction of a pixel apart)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    def ink(canvas_class, name):
        fig = new_figure(6, 2)
        if canvas_class is not None:
            canvas_class(fig)
        fig.text(0.1, 0.5, text, fontsize=size, rotation=rotation, va="center")
        darkness = 255 - _pixels(save_png(fig, tmp_path / name)).mean(axis=2)
        ys, xs = np.nonzero(darkness > 60)
        return np.array([ys.min(), ys.max(), xs.min(), xs.max()]), darkness.sum()

    (box, amount), (box0, amount0) = ink(None, "ours.png"), ink(FigureCanvasAgg, "mpl.png")
    assert np.abs(box - box0).max() <= 2, (box, box0)
    assert amount == pytest.approx(amount0, rel=0.05)


def test_figure_cache_hands_back_blank_panels():
    cache = FigureCache()
    fig, axes = cache.stack(3, 9, 5.4)
    axes[0].plot([0, 1], [0, 1], label="x")
    axes[0].legend()
    axes[1].set_yscale("log")
    axes[2].set(title="t", ylabel="y [m]", ylim=(0, 5))
    fig.suptitle("s")
    fig.text(0, 0, "caption")
    cache.release(fig)
    again, panels = cache.stack(2, 9, 3.8)
    assert again is fig and len(panels) == 2 and not fig.axes[2].get_visible()
    assert tuple(fig.get_size_inches()) == (9, 3.8)
    for ax in panels:
        assert not ax.get_lines() and ax.get_legend() is None and ax.get_yscale() == "linear"
        assert ax.get_title() == "" and ax.get_ylabel() == "" and ax.get_autoscaley_on()
    assert fig.get_suptitle() == "" and [t.get_text() for t in fig.texts] == [""]
    # the bottom visible panel carries the time axis' tick labels
    assert [ax.xaxis.get_tick_params()["labelbottom"] for ax in panels] == [False, True]
    # a grid of other panels, fixed ticks and all, then panels again: default ticks
    cache.release(again)
    fig, grid = cache.grid(1, 3, 9, 3.4, width_ratios=(2, 1, 1))
    assert fig is again and grid.shape == (1, 3) and all(ax.get_visible() for ax in grid[0])
    grid[0, 0].bar([0, 1], [1, 2])
    grid[0, 0].set_xticks([0, 1], ["a", "b"])
    cache.release(fig)
    _, panels = cache.stack(3, 9, 5.4)
    assert all(type(ax.xaxis.get_major_locator()).__name__ == "AutoLocator" for ax in panels)
    assert all(not ax.patches and not ax.containers for ax in panels)


def test_figures_drawn_in_two_processes_are_the_figures_drawn_in_one(drawn, tmp_path, monkeypatch):
    """draw_in_two: the second process draws about half the figures, and the folder holds the
    same files with the same pixels as one process drawing them all; a second process
    that fails leaves nothing missing (this one draws everything)."""
    import os

    comparison, _, _ = drawn
    one = tmp_path / "one"
    one.mkdir()
    expected = figures.write_figures(comparison, one)
    original = plotting.save_png

    def signed(fig, path):  # which process wrote it
        path.with_suffix(".pid").write_text(str(os.getpid()))
        return original(fig, path)

    monkeypatch.setattr(plotting, "save_png", signed)
    monkeypatch.setattr(plotting.threading, "active_count", lambda: 1)  # a fork is allowed here

    def draw(out):
        return plotting.draw_in_two(lambda sheets: figures.write_figures(comparison, out, sheets),
                                    out)()  # fmt: skip

    two = tmp_path / "two"
    two.mkdir()
    written = draw(two)
    assert [p.name for p in written] == [p.name for p in expected]
    writers = {p.name: (two / p.name).with_suffix(".pid").read_text() for p in expected}
    assert len(set(writers.values())) == 2 and str(os.getpid()) in writers.values()
    # the shares are about equal in drawing time: the two costliest figures go apart (the
    # summary to the second process), and the figure counts weighted by
    # plotting.FIGURE_COST differ by at most one figure's
    assert writers["summary.png"] != writers["tracking.png"] == str(os.getpid())
    loads = {}
    for name, pid in writers.items():
        cost = plotting.FIGURE_COST.get(name.split(".")[0], 1.0)
        loads[pid] = loads.get(pid, 0.0) + cost
    assert (
        abs(loads[str(os.getpid())] - sum(loads.values()) / 2)
        <= max(plotting.FIGURE_COST.values()) / 2
    )
    for p in expected:
        np.testing.assert_array_equal(_pixels(two / p.name), _pixels(p), err_msg=p.name)

    parent = os.getpid()

    def fails_in_the_child(fig, path):
        if os.getpid() != parent:
            raise RuntimeError("the second process fails")
        return signed(fig, path)

    monkeypatch.setattr(plotting, "save_png", fails_in_the_child)
    three = tmp_path / "three"
    three.mkdir()
    assert [p.name for p in draw(three)] == [p.name for p in expected]
    for p in expected:
        assert (three / p.name).with_suffix(".pid").read_text() == str(parent)
        np.testing.assert_array_equal(_pixels(three / p.name), _pixels(p), err_msg=p.name)
