"""Lissajous figure: contour error and reversals (paths/lissajous.py).

References: points placed at a known distance from the path (offset along
the normal, the distance then known exactly) and the generic sampled
reversal search.
"""

from __future__ import annotations

import numpy as np
from path_offsets import OFFSETS, _normal_offset

from servogantry.simulation.paths import Lissajous, Trajectory2D


def test_lissajous_contour_error_is_the_normal_offset_to_1e_9():
    lis = Lissajous(amplitude_x=2e-3, amplitude_y=1e-3, a=1, b=2, frequency=0.5)
    t = np.linspace(0.0, lis.natural_duration, 2001)
    ref = lis.sample(t)
    np.testing.assert_allclose(lis.contour_error(ref[:, :, 0]), 0.0, atol=1e-17)
    # away from the crossing at the centre (there the other branch is nearer than d); the
    # smallest radius of curvature, Ay b^2 w^2 / v^2 at the x extremes ~ 0.25 mm, exceeds d
    clear = np.hypot(*ref[:, :, 0].T) > 1e-4
    for d in OFFSETS:
        got = lis.contour_error(_normal_offset(ref[clear], d))
        # the brief's bound is 1e-9 m; the Newton refinement reaches rounding (measured 5e-19)
        np.testing.assert_allclose(got, abs(d), rtol=0, atol=1e-15)
    # never above the offset anywhere (the crossing may only make it smaller)
    assert np.all(lis.contour_error(_normal_offset(ref, 1e-5)) <= 1e-5 + 1e-15)


def test_lissajous_reversals_agree_with_the_sampled_search():
    lis = Lissajous(a=3, b=2, delta=0.4)
    t = np.arange(0, 20001) * 1e-4
    exact = lis.reversal_times(t)
    assert exact.size == 2 * (3 + 2)  # 2 a + 2 b zero crossings per base period of 2 s
    np.testing.assert_allclose(Trajectory2D.reversal_times(lis, t), exact, rtol=0, atol=1e-11)
