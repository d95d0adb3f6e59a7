"""Figures of a fit (identification/figures.py): the shared style of every command, µm and a
unit on every axis, measured data and model told apart, no pyplot state left behind."""

from __future__ import annotations

import re
import sys
import warnings

import matplotlib.colors as mcolors
import pytest
from identification_stages import AXIS, VISCOUS
from PIL import Image

from servogantry.identification import fit_dynamic, fit_plant, fit_static, plot_fit, save_fit_figure
from servogantry.simulation.style import MODEL_COLOUR, TRUE_COLOUR, controller_style


@pytest.fixture(scope="module")
def fits(viscous_plant_data, static_data, dynamic_data):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plant = fit_plant(viscous_plant_data, axis=AXIS)
        static = fit_static(static_data, axis=plant.axis)
        dynamic = fit_dynamic(dynamic_data, axis=plant.axis, friction=static.friction,
                              initial=VISCOUS)  # fmt: skip
    return {"plant": plant, "static": static, "dynamic": dynamic}


@pytest.mark.parametrize("kind", ["plant", "static", "dynamic"])
def test_fit_figures_label_every_axis_with_a_unit(fits, kind):
    fig = plot_fit(fits[kind])
    for ax in fig.axes:
        assert ax.get_ylabel(), (kind, ax.get_title())
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            if label:
                assert re.search(r"\[[^\]]+\]", label), (kind, label)
                assert "um" not in label.replace("µm", ""), (kind, label)
    assert fig.axes[-1].get_xlabel()  # the shared x axis is named at the bottom
    if kind == "dynamic":
        assert [ax.get_ylabel() for ax in fig.axes[:2]] == ["position [µm]", "model - data [µm]"]


@pytest.mark.parametrize("kind", ["plant", "static", "dynamic"])
def test_fit_figures_draw_data_and_model_in_the_shared_colours(fits, kind):
    fig = plot_fit(fits[kind])
    colours = {mcolors.to_hex(ln.get_color()) for ax in fig.axes for ln in ax.get_lines()}
    assert mcolors.to_hex(MODEL_COLOUR) in colours and mcolors.to_hex(TRUE_COLOUR) in colours
    # the model colour is no controller's: a fit is never mistaken for a controller's curve
    palette = {mcolors.to_hex(controller_style(n)["color"]) for n in ("asmc", "pid", "smc", "pd")}
    assert mcolors.to_hex(MODEL_COLOUR) not in palette


def test_saved_fit_figure_is_a_palette_png_and_leaves_no_pyplot_figure(fits, tmp_path):
    path = save_fit_figure(fits["static"], tmp_path / "p-static.png")
    with Image.open(path) as image:
        assert image.format == "PNG" and image.mode == "P" and image.size == (800, 700)
    pyplot = sys.modules.get("matplotlib.pyplot")
    assert pyplot is None or not pyplot.get_fignums()


def test_every_axis_with_ticks_names_its_unit(fits):
    """Every axis that shows tick labels, of every fit figure and of the validation figure,
    has a label with a bracketed unit (the shared x axis: on the panel that shows it)."""
    from figure_axes import axes_without_units

    from servogantry.identification import (
        PlantExperiment,
        parameter_file,
        plot_validation,
        run_plant_experiment,
        validate_model,
    )

    record = run_plant_experiment(PlantExperiment(periods=1, fade_time=0.3), axis=AXIS,
                                  friction=VISCOUS)  # fmt: skip
    validation = validate_model(parameter_file(list(fits.values())), record)
    figures = {kind: plot_fit(report) for kind, report in fits.items()}
    figures["validation"] = plot_validation(validation)
    missing = {kind: axes_without_units(fig) for kind, fig in figures.items()}
    assert not any(missing.values()), missing
