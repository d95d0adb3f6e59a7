"""Closed loop through the generated C: the simulator with the compiled C controller in the loop."""

from __future__ import annotations

import numpy as np
import pytest

import servogantry as sg
from servogantry.codegen import simulate_with_c
from servogantry.models import ParameterError
from servogantry.simulation.engine import rebuild_simulation
from servogantry.simulation.scenario import load_scenario


def _runs(scenario: str, name: str, **kwargs):
    sc = load_scenario(scenario)
    python = sg.simulate(sc.controller(name), **sc.simulate_kwargs())
    c = simulate_with_c(sc.controller(name), **sc.simulate_kwargs(), **kwargs)
    return python, c


def test_short_loop_through_c_is_the_python_loop(cc):
    python = sg.simulate(sg.controllers.PID(), duration=1.0)
    c = simulate_with_c("pid", duration=1.0)
    assert c.success and c.signal_names == python.signal_names
    # float64 C is the Python kernel bit for bit, so the whole closed loop is too
    np.testing.assert_array_equal(c.signals, python.signals)
    assert c.params["controller"] == python.params["controller"]
    assert c.params["metadata"]["controller_implementation"].startswith("generated C (float64)")
    # the record rebuilds the (Python) run
    again = sg.simulate(**rebuild_simulation(c.params))
    np.testing.assert_array_equal(again.signals, python.signals)


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "name"), [("sine", "pid"), ("sine", "smc"), ("sine", "asmc"),
                                                 ("mismatch", "asmc")])  # fmt: skip
def test_full_scenario_with_c_in_the_loop_gives_the_same_metrics(cc, scenario, name):
    python, c = _runs(scenario, name)
    assert c.success
    expected, got = sg.tracking_metrics(python), sg.tracking_metrics(c)
    assert set(got) == set(expected)
    for key, value in expected.items():
        # the float64 bound; measured identical (the traces are equal bit for bit)
        np.testing.assert_allclose(got[key], value, rtol=1e-12, atol=0.0, err_msg=key)
    np.testing.assert_array_equal(c.signals, python.signals)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["pid", "smc", "asmc"])
def test_float32_loop_metrics_close_to_float64(cc, name):
    python, c = _runs("sine", name, float32=True)
    assert c.success
    expected, got = sg.tracking_metrics(python), sg.tracking_metrics(c)
    for key in ("rms_error", "max_error", "rms_u"):
        # float32 rounding (about 5e-4 of u) feeds back through a loop that the encoder
        # makes chaotic at the 1e-3 level (benchmarks/README.md); measured <= 1e-3 relative
        np.testing.assert_allclose(got[key], expected[key], rtol=1e-2, err_msg=key)


def test_open_loop_is_refused():
    with pytest.raises(ParameterError, match="no open loop"):
        simulate_with_c("pid", open_loop_force=(np.array([0.0, 1.0]), np.array([0.0, 0.0])))
