"""Bad arguments of simulate (engine/checks.py, axis_run.py)."""

from __future__ import annotations

import math

import pytest

from servogantry import PD, ParameterError, simulate


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration": 0.0}, "duration = 0.0"),
        ({"duration": -1.0}, "duration = -1.0"),
        ({"duration": math.nan}, "duration = nan"),
        ({"duration": math.inf}, "duration = inf"),
        ({"duration": "1"}, "duration = '1'"),
        ({"duration": 1e-5}, "shorter than one period"),
        ({"Ts": 0.0}, "Ts = 0.0"),
        ({"Ts": -1e-4}, "Ts = -0.0001"),
        ({"Ts": math.nan}, "Ts = nan"),
        ({"position_limit": 0.0}, "position_limit = 0.0"),
        ({"initial_state": (0.0, 0.0)}, "initial_state"),
        ({"initial_state": (0.0, math.nan, 0.0)}, "initial_state"),
        ({"controller": None}, "give a controller"),
        ({"controller": "pd"}, "must be a Controller"),
        ({"controller": None, "open_loop_force": ([0.0], [1.0])}, "length >= 2"),
        ({"controller": None, "open_loop_force": ([0.0, 0.0], [1.0, 1.0])}, "increasing"),
        ({"controller": None, "open_loop_force": ([0.0, 1.0], [1.0, math.nan])}, "finite"),
        pytest.param(
            {"duration": True},
            "duration = True",
        ),
    ],
)
def test_simulate_rejects_bad_arguments(kwargs, match):
    kwargs = {"controller": PD(), **kwargs}
    with pytest.raises(ParameterError, match=match):
        simulate(**kwargs)
