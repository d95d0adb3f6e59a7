"""The X-Y gantry: decoupled axes equal single-axis runs, coupling, the circle."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import servogantry as sg
from servogantry.comparison import run_comparison
from servogantry.controllers import ASMC, PID
from servogantry.models.base import ParameterError
from servogantry.models.parameters import y_axis
from servogantry.simulation.gantry import Coupling, gantry_step_rk4, simulate_gantry
from servogantry.simulation.paths import Circle
from servogantry.simulation.scenario import BUILTIN_SCENARIOS
from servogantry.simulation.trajectories import Trajectory

CIRCLE = Circle(radius=2e-3, frequency=0.5)


class AxisOf(Trajectory):
    """One axis of a 2-D trajectory as a 1-D reference (test helper)."""

    axis: int = 0

    def sample(self, t):
        return CIRCLE.sample(np.asarray(t))[:, self.axis, :]


def test_decoupled_axes_equal_single_axis_runs_exactly():
    g = simulate_gantry((ASMC(), PID()), CIRCLE, duration=0.5)
    start = CIRCLE.sample(np.zeros(1))[0, :, 0]
    x = sg.simulate(ASMC(), trajectory=AxisOf(axis=0), duration=0.5,
                    initial_state=(start[0], 0.0, 0.0))  # fmt: skip
    y = sg.simulate(PID(), trajectory=AxisOf(axis=1), duration=0.5, axis=y_axis(),
                    sensor=sg.Sensor(seed=1), initial_state=(start[1], 0.0, 0.0))  # fmt: skip
    # same kernels, same order of operations, independent ODEs: bit-identical
    np.testing.assert_array_equal(g.x.signals, x.signals)
    np.testing.assert_array_equal(g.y.signals, y.signals)


def test_coupled_step_matches_solve_ivp():
    ax, ay = sg.Axis().to_array(), y_axis().to_array()
    fp = sg.LuGre().to_array()
    dp = sg.Disturbance.none().to_array()
    cxy, cyx = 0.3, 0.2
    fx, fy = 2.0, -1.0
    xx, xy = np.zeros(3), np.zeros(3)
    work = np.empty((10, 3))
    Ts, n = 1e-4, 2000
    for k in range(n):
        gantry_step_rk4(k * Ts, Ts, xx, xy, fx, fy, ax, fp, dp, ay, fp, dp, cxy, cyx, 10, work)

    def rhs(t, s):
        # independent: both LuGre axes of eqs. (1), (4)-(6), coupled mass matrix solved
        out = np.empty(6)
        acc = np.empty(2)
        for i, (M, C, K) in enumerate(((1.0, 0.4, 100.0), (0.5, 0.3, 100.0))):
            x1, v, z = s[3 * i : 3 * i + 3]
            g = 1.0 + 0.5 * np.exp(-((v / 1e-3) ** 2))
            zd = v - 1e5 * abs(v) / g * z
            acc[i] = ((fx, fy)[i] - C * v - K * x1 - (1e5 * z + 316.2 * zd)) / M
            out[3 * i], out[3 * i + 2] = v, zd
        Mx, My = 1.0, 0.5
        bx, by = Mx * acc[0], My * acc[1]
        det = Mx * My - cxy * cyx
        out[1] = (My * bx - cxy * by) / det
        out[4] = (Mx * by - cyx * bx) / det
        return out

    ref = solve_ivp(rhs, (0, n * Ts), np.zeros(6), method="Radau", rtol=1e-10, atol=1e-14)
    got = np.concatenate([xx, xy])
    scale = np.max(np.abs(ref.y[[0, 3]]))
    # RK4 at 10 sub-steps per 100 us against Radau: far below 1e-6 of the motion
    np.testing.assert_allclose(got[[0, 3]], ref.y[[0, 3], -1], atol=1e-6 * scale)


def test_coupling_moves_the_other_axis():
    hold = Circle(radius=2e-3, frequency=0.5)
    free = simulate_gantry((PID(), PID()), hold, duration=1.0)
    coupled = simulate_gantry((PID(), PID()), hold, duration=1.0, coupling=Coupling(xy=0.2, yx=0.2))
    assert coupled.success
    diff = np.max(np.abs(coupled.y["error"] - free.y["error"]))
    assert diff > 1e-8  # the X acceleration pushes Y: a visible but bounded change
    assert np.max(np.abs(coupled.y["error"])) < 1e-4


def test_coupling_must_keep_the_mass_matrix_positive():
    with pytest.raises(ParameterError, match="positive definite"):
        simulate_gantry((PID(), PID()), CIRCLE, duration=0.1, coupling=Coupling(xy=1.0, yx=1.0))


@pytest.mark.slow
def test_asmc_contours_the_circle_best():
    comparison = run_comparison(BUILTIN_SCENARIOS["circle"], ["pid", "smc", "asmc"])
    m = {name: comparison.metrics[name]["xy"] for name in comparison.metrics}
    # the acceptance: default sensing, protocol 1
    for other in ("pid", "smc"):
        assert m["asmc"]["contour_rms"] < m[other]["contour_rms"], m
        assert m["asmc"]["reversal_peak"] < m[other]["reversal_peak"], m
    doc = comparison.to_json()
    assert [r["axis"] for r in doc["runs"]] == ["x", "y"] * 3
    # contour metrics have their own block, one entry per controller
    assert [c["controller"] for c in doc["contour"]] == ["pid", "smc", "asmc"]
    assert doc["contour"][2]["metrics"]["contour_rms"] == m["asmc"]["contour_rms"]
