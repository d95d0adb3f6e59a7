"""The experiments by name (identification/experiments/registry.py).

Every experiment's settings are validated; unknown names and settings of
the wrong experiment are refused.
"""

from __future__ import annotations

import pytest

from servogantry import ParameterError
from servogantry.identification import (
    DynamicExperiment,
    PlantExperiment,
    StaticExperiment,
    run_experiment,
)


@pytest.mark.parametrize(
    ("cls", "kwargs", "field"),
    [
        (PlantExperiment, {"f_max": 0.1}, "f_max"),
        (PlantExperiment, {"n_tones": 2}, "n_tones"),
        (PlantExperiment, {"f_max": 5000.0}, "a tenth of the sample rate"),
        (StaticExperiment, {"v_max": 1e-5}, "v_max"),
        (StaticExperiment, {"n_speeds": 3}, "n_speeds"),
        (DynamicExperiment, {"force_levels": ()}, "force_levels"),
        (DynamicExperiment, {"hold_time": 0.0}, "hold_time"),
    ],
)
def test_settings_are_validated(cls, kwargs, field):
    with pytest.raises(ParameterError, match=field):
        cls(**kwargs)


def test_run_experiment_rejects_unknown_kind_and_wrong_settings():
    with pytest.raises(ParameterError, match="must be one of plant, static, dynamic"):
        run_experiment("thermal")
    with pytest.raises(ParameterError, match="settings must be a StaticExperiment"):
        run_experiment("static", PlantExperiment())
