"""Circle: contour error and reversals (paths/circle.py).

References: points placed at a known distance from the path (offset along
the radius, the distance then known exactly), the analytic reversal
angles of a circle and the generic sampled reversal search.
"""

from __future__ import annotations

import numpy as np
import pytest
from path_offsets import OFFSETS

from servogantry.simulation.paths import Circle, Trajectory2D


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_circle_contour_error_is_the_radial_offset(direction):
    c = Circle(radius=2e-3, frequency=0.5, center=(1e-3, -5e-4), phase=0.2, direction=direction)
    t = np.linspace(0.0, 2.0, 4001)
    on = c.sample(t)[:, :, 0]
    # on the path: rounding of hypot at the mm scale, a few ulp of 2e-3 m (4.3e-19 m each)
    np.testing.assert_allclose(c.contour_error(on), 0.0, atol=2e-18)
    radial = (on - np.array(c.center)) / c.radius
    for d in OFFSETS:
        np.testing.assert_allclose(c.contour_error(on + d * radial), abs(d), rtol=0, atol=2e-18)
    # the centre is R from everywhere on the circle; far points too
    assert c.contour_error([c.center])[0] == pytest.approx(2e-3, rel=1e-15)
    assert c.contour_error([[1e-3 + 7e-3, -5e-4]])[0] == pytest.approx(5e-3, rel=1e-15)


@pytest.mark.parametrize("direction", ["ccw", "cw"])
@pytest.mark.parametrize("phase", [0.0, 0.3, -2.0])
def test_circle_has_four_reversals_per_revolution_at_the_axis_angles(direction, phase):
    c = Circle(radius=2e-3, frequency=0.5, phase=phase, direction=direction)
    t = np.arange(0, 30001) * 2e-4  # 3 revolutions; reversals at the ends are not counted
    times = c.reversal_times(t)
    theta = c.angle(times)
    quarter = np.round(theta / (0.5 * np.pi))
    expected = 12 if phase != 0.0 else 11  # phase 0: the ones at t = 0 and 6 s are ends
    assert times.size == expected
    # at multiples of pi/2 (float rounding of theta ~ 1e-15 rad)
    np.testing.assert_allclose(theta, quarter * 0.5 * np.pi, rtol=0, atol=1e-13)
    assert np.all(np.diff(times) == pytest.approx(0.5, abs=1e-12))  # a quarter period apart
    # x reverses at even multiples (cos theta = +-1), y at odd ones; they alternate
    v = np.stack([c.sample(times - 1e-4)[:, :, 1], c.sample(times + 1e-4)[:, :, 1]])
    axis = (quarter.astype(int) % 2 == 1).astype(int)
    rows = np.arange(times.size)
    assert np.all(v[0, rows, axis] * v[1, rows, axis] < 0)  # that axis changes sign
    assert np.all(v[0, rows, 1 - axis] * v[1, rows, 1 - axis] > 0)  # the other does not
    # the generic sampled search agrees (brentq xtol 1e-13 s)
    np.testing.assert_allclose(Trajectory2D.reversal_times(c, t), times, rtol=0, atol=1e-11)
