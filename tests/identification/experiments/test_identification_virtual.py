"""The virtual stage (identification/experiments/virtual.py): open-loop runs."""

from __future__ import annotations

import numpy as np

from servogantry import Axis, LuGre, Sensor
from servogantry.identification import simulate_open_loop


def test_simulate_open_loop_holds_the_command():
    # friction-free mass with a constant 1 V: y = b t^2 / 2 exactly (ZOH, constant command)
    axis = Axis(C=0.0, K=0.0)
    r = simulate_open_loop(
        np.ones(100), 1e-3, axis, LuGre(Fc=1e-9, Fs=1e-9), sensor=Sensor(resolution=0.0)
    )
    t = r.time
    # Fc = 1e-9 N leaves a 1e-9 relative error; RK4 on a polynomial is exact
    np.testing.assert_allclose(r["position"], 0.5 * axis.b * t**2, rtol=1e-6, atol=1e-15)
