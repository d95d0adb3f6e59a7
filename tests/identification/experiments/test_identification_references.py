"""Reference signals (identification/experiments/references.py).

References: the derivatives of each trajectory against central differences
of its own position (an independent check of the hand-written formulas).
"""

from __future__ import annotations

import numpy as np
import pytest

from servogantry.identification import Multisine, VelocitySweep


def _integral(f: np.ndarray, h: float) -> np.ndarray:
    """Cumulative trapezoid from 0 (robust at the kinks where the jerk jumps)."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * h)])


@pytest.mark.parametrize(
    "traj",
    [
        Multisine(amplitudes=(1e-3, 2e-4), frequencies=(1.0, 7.0), phases=(0.3, -1.0),
                  fade_time=0.4),
        VelocitySweep(velocities=(1e-3, -1e-3, 0.05, -0.05), durations=(0.1, 0.1, 0.05, 0.05),
                      acceleration=2.0, offset=1e-3),
    ],
    ids=["multisine", "velocity-sweep"],
)  # fmt: skip
def test_trajectory_derivatives_integrate_to_the_signal(traj):
    h = 1e-5
    t = np.arange(0.0, 0.6, h)
    s = traj.sample(t)
    assert s.shape == (t.size, 3)
    # trapezoid error ~ T h^2 max|f''| / 12: below 1e-9 m and 1e-6 m/s (0.8 ms ramp)
    np.testing.assert_allclose(s[0, 0] + _integral(s[:, 1], h), s[:, 0], atol=1e-9)
    np.testing.assert_allclose(s[0, 1] + _integral(s[:, 2], h), s[:, 1], atol=1e-6)


def test_velocity_sweep_holds_each_plateau_and_ends_at_rest():
    sweep = VelocitySweep(velocities=(2e-3, -2e-3), durations=(0.2, 0.3), acceleration=1.0)
    t = np.arange(0.0, sweep.total_time + 0.1, 1e-4)
    s = sweep.sample(t)
    segs = sweep._segments()
    plateaus = [seg for seg in segs if not seg[4] and seg[2] != 0.0]
    assert [p[2] for p in plateaus] == [2e-3, -2e-3]
    for t0, length, v, _, _ in plateaus:
        inside = (t > t0 + 1e-9) & (t < t0 + length - 1e-9)
        np.testing.assert_allclose(s[inside, 1], v, rtol=1e-12)
        np.testing.assert_allclose(s[inside, 2], 0.0, atol=1e-12)
    # peak acceleration of a half-cosine transition is acceleration (exactly, at its middle)
    assert np.max(np.abs(s[:, 2])) == pytest.approx(1.0, rel=1e-3)
    after = t >= sweep.total_time
    np.testing.assert_allclose(s[after, 1:], 0.0, atol=1e-15)
    # travel: the plateaus (0.4 mm - 0.6 mm) and the transitions (0 in sum, symmetric)
    assert s[-1, 0] == pytest.approx(2e-3 * 0.2 - 2e-3 * 0.3, abs=1e-12)
