"""Static friction experiment design (identification/experiments/static.py)."""

from __future__ import annotations

import numpy as np
import pytest

from servogantry.identification import StaticExperiment


def test_static_experiment_speeds_and_both_directions():
    exp = StaticExperiment()
    v = exp.speeds()
    np.testing.assert_allclose(v[[0, -1]], [exp.v_min, exp.v_max])
    # log-spaced: constant ratio
    np.testing.assert_allclose(v[1:] / v[:-1], v[1] / v[0], rtol=1e-12)
    ref = exp.reference()
    np.testing.assert_allclose(ref.velocities[0::2], v)
    np.testing.assert_allclose(ref.velocities[1::2], -v)
    # slow plateaus last min_distance / v, fast ones min_duration
    assert ref.durations[0] == pytest.approx(exp.min_distance / exp.v_min)
    assert ref.durations[-1] == pytest.approx(exp.min_duration)
