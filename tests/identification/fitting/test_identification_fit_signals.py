"""Records a fit can learn nothing from are refused before the fit runs.

Each fit (plant, static, dynamic) raises ``DataError`` naming the signal when
the excitation is constant (an all-zero or a constant command, a constant force
when the fit uses the force), the position never changes, a signal is NaN or
inf (a record built in Python skips ``validate_frame``), the signals' lengths
differ or are not numbers, or there are fewer than 10 samples
(identification/fitting/signals.py).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import servogantry.identification.fitting.dynamic as dynamic_module
import servogantry.identification.fitting.plant as plant_module
import servogantry.identification.fitting.static as static_module
from servogantry.identification import DataError, fit_dynamic, fit_plant, fit_static

FITS = {"plant": fit_plant, "static": fit_static, "dynamic": fit_dynamic}


@pytest.fixture
def records(plant_data, static_data, dynamic_data):
    return {"plant": plant_data, "static": static_data, "dynamic": dynamic_data}


@pytest.fixture
def no_fit(monkeypatch):
    """The fits' first long step fails the test: the checks come before it."""

    def ran(*args, **kwargs):
        raise AssertionError("the fit ran")

    monkeypatch.setattr(plant_module, "_gaussian_kernels", ran)
    monkeypatch.setattr(static_module, "_plateaus", ran)
    monkeypatch.setattr(dynamic_module, "simulate_open_loop", ran)


def _refused(kind, data, message):
    with pytest.raises(DataError) as err:
        FITS[kind](data)
    text = str(err.value)
    assert text.startswith(f"{kind} fit: {data.source}: ") and message in text, text


@pytest.mark.parametrize("kind", FITS)
def test_a_constant_command_carries_no_excitation(records, no_fit, kind):
    data = records[kind]
    n = len(data)
    zero = dataclasses.replace(data, command=np.zeros(n))
    _refused(kind, zero, f"command is constant (0 V in all {n} samples): the record carries no "
             "excitation")  # fmt: skip
    held = dataclasses.replace(data, command=np.full(n, 0.7))
    _refused(kind, held, "command is constant (0.7 V in all")


@pytest.mark.parametrize("kind", FITS)
def test_a_constant_force_is_refused_where_the_fit_uses_it(records, no_fit, kind):
    data = records[kind]
    forced = dataclasses.replace(data, command=None, force=np.full(len(data), 2.5))
    _refused(kind, forced, "force is constant (2.5 N in all")


@pytest.mark.parametrize("kind", FITS)
def test_a_position_that_never_changes_is_refused(records, no_fit, kind):
    data = records[kind]
    still = dataclasses.replace(data, position=np.full(len(data), 1e-3))
    _refused(kind, still, f"position never changes (0.001 m in all {len(data)} samples)")


@pytest.mark.parametrize("kind", FITS)
@pytest.mark.parametrize("column", ["position", "command"])
def test_nan_columns_are_refused(records, no_fit, kind, column):
    data = records[kind]
    all_nan = dataclasses.replace(data, **{column: np.full(len(data), np.nan)})
    _refused(kind, all_nan, f"{column} is NaN or inf in every value (first at sample 0)")
    one = getattr(data, column).copy()
    one[5] = np.inf
    _refused(kind, dataclasses.replace(data, **{column: one}), "in 1 values (first at sample 5)")


@pytest.mark.parametrize("kind", FITS)
def test_too_few_or_mismatched_samples_are_refused(records, no_fit, kind):
    data = records[kind]
    few = dataclasses.replace(data, time=data.time[:4], position=data.position[:4],
                              command=data.command[:4])  # fmt: skip
    _refused(kind, few, "4 samples; at least 10 are needed")
    short = dataclasses.replace(data, command=data.command[:-1])
    _refused(kind, short, f"command has shape ({len(data) - 1},), time ({len(data)},)")
    neither = dataclasses.replace(data, command=None, force=None)
    _refused(kind, neither, "no command and no force")
    text = dataclasses.replace(data, command=np.array(["1 V"] * len(data)))
    _refused(kind, text, "command is not numeric: one number per sample")
