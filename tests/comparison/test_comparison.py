"""Baselines and the protocol-1 comparison of the issue (realistic sensing)."""

from __future__ import annotations

import numpy as np
import pytest

import servogantry as sg
from servogantry.comparison import run_comparison
from servogantry.controllers import PID, PIDLuGre
from servogantry.simulation.scenario import BUILTIN_SCENARIOS


def test_pid_matches_independent_c_anchor():
    """closed_loop.c PID, triple pole at 40 Hz (benchmarks/README.md: RMS e 0.6208 µm)."""
    m = sg.tracking_metrics(sg.simulate(PID()))
    # benchmarks/README.md: implementations agree to about 1e-3 relative (quantiser floor)
    np.testing.assert_allclose(m["rms_error"], 0.6208e-6, rtol=2e-3)
    np.testing.assert_allclose(m["rms_u"], 0.1090, rtol=2e-3)
    np.testing.assert_allclose(m["u_total_variation_per_s"], 222.4, rtol=5e-3)


def test_pid_gains_are_the_triple_pole():
    w = 2 * np.pi * 40
    np.testing.assert_allclose(PID().gains(), (3 * w * w, w**3, 3 * w), rtol=1e-15)
    np.testing.assert_allclose(np.roots([1, 3 * w, 3 * w * w, w**3]), -w, rtol=1e-4)


def test_pid_integrator_freezes_while_clipped():
    result = sg.simulate(PID(), axis=sg.Axis(u_max=0.12), duration=2.0)
    clipped = np.abs(result["command"]) >= 0.12
    assert clipped.sum() > 10
    step = np.diff(result["integral"], prepend=0.0)
    assert np.all(step[clipped] == 0.0)


def test_lugre_compensation_helps_the_pid():
    pid = sg.tracking_metrics(sg.simulate(PID(), duration=4.0))
    comp = sg.tracking_metrics(sg.simulate(PIDLuGre(), duration=4.0))
    assert comp["rms_error"] < 0.5 * pid["rms_error"]  # measured 0.16 vs 0.62 µm


@pytest.mark.parametrize("scenario", ["sine", "mismatch"])
def test_asmc_beats_pid_and_smc_at_equal_bandwidth(scenario):
    m = run_comparison(BUILTIN_SCENARIOS[scenario], ["pid", "smc", "asmc"]).metrics
    # the acceptance bounds, with a 0.1 µm encoder and estimated velocity
    assert m["asmc"]["rms_error"] <= 0.5 * m["pid"]["rms_error"], m
    assert m["asmc"]["rms_error"] < m["smc"]["rms_error"], m
