"""Presliding experiment (identification/experiments/dynamic.py): design and record."""

from __future__ import annotations

import numpy as np
import pytest

from servogantry.identification import EXPERIMENT_SENSOR, DynamicExperiment, run_experiment


def test_dynamic_experiment_profile():
    exp = DynamicExperiment(force_levels=(0.2, -0.3), hold_time=0.01, rest_time=0.005, Ts=1e-3)
    t, f = exp.force_profile()
    np.testing.assert_array_equal(f, [0] * 5 + [0.2] * 10 + [0] * 10 + [-0.3] * 10 + [0] * 10)
    np.testing.assert_allclose(np.diff(t), 1e-3)
    assert exp.duration == pytest.approx(0.045)


def test_dynamic_experiment_records_what_a_machine_records():
    exp = DynamicExperiment(force_levels=(0.3,), hold_time=0.02)
    data = run_experiment("dynamic", exp)
    assert data.experiment == "dynamic" and data.metadata["virtual"]
    assert data.metadata["true"]["sensor"] == EXPERIMENT_SENSOR.model_dump(mode="json")
    # encoder position: whole multiples of the 0.1 µm resolution
    q = EXPERIMENT_SENSOR.resolution
    np.testing.assert_allclose(data.position / q, np.round(data.position / q), atol=1e-6)
    # the command is F / (K_F K_u)
    np.testing.assert_allclose(data.command.max(), 0.3 / 10.0, rtol=1e-12)
