"""Plant experiment design (identification/experiments/plant.py)."""

from __future__ import annotations

import numpy as np
import pytest

from servogantry import Axis
from servogantry.identification import PlantExperiment


def test_plant_experiment_tones_are_whole_harmonics():
    exp = PlantExperiment()
    ks = exp.harmonics()
    assert ks[0] == 1 and ks[-1] == round(exp.f_max / exp.f_min)
    assert np.all(np.diff(ks) > 0)
    ref = exp.reference(Axis())
    # each tone completes a whole number of cycles in the recorded periods
    cycles = np.array(ref.frequencies) * exp.periods / exp.f_min
    np.testing.assert_allclose(cycles, np.round(cycles), atol=1e-9)
    assert max(ref.amplitudes) <= exp.max_amplitude
    assert exp.duration == pytest.approx(exp.fade_time + exp.periods / exp.f_min)
