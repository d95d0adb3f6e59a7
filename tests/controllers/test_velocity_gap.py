"""The velocity estimator across a gap of a deployed loop (``bridge_gap``, ``gap_periods``).

Spec: after a stall of a real-time loop (stale periods, a late stream), the first fresh
sample's backward difference spans the gap's periods, not one period; the low-pass
estimator then sees the motion's own velocity. Checked against the closed form of the
estimator on a ramp (constant velocity), where every raw difference is the ramp's speed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from servogantry.controllers.velocity import (
    VelocityEstimator,
    bridge_gap,
    estimate_velocity,
    gap_periods,
)

TS = 1e-4  # s
SPEED = 5e-3  # m/s


def _ramp_state(method: str, samples: int = 50):
    vp = VelocityEstimator(method=method).to_array(TS)
    vs = np.zeros(4)
    for k in range(samples):
        estimate_velocity(vp, vs, SPEED * k * TS, SPEED)
    return vp, vs


@pytest.mark.parametrize("gap", [2, 5, 21])
def test_the_first_sample_after_a_gap_sees_the_ramps_speed(gap):
    vp, vs = _ramp_state("lowpass")
    v_before = vs[1]
    y = SPEED * (49 + gap) * TS  # the ramp `gap` periods after the last sample
    bridge_gap(vp, vs, y, float(gap))
    v = estimate_velocity(vp, vs, y, SPEED)
    # closed form: vraw = SPEED, v = a v_before + (1 - a) SPEED (tolerance: rounding only)
    a = vp[1]
    assert v == pytest.approx(a * v_before + (1 - a) * SPEED, rel=1e-9)
    # without the bridge the raw difference is `gap` times the speed
    vp2, vs2 = _ramp_state("lowpass")
    v_spike = estimate_velocity(vp2, vs2, y, SPEED)
    assert v_spike == pytest.approx(a * v_before + (1 - a) * gap * SPEED, rel=1e-9)


def test_one_period_levant_and_an_unstarted_estimator_are_left_alone():
    vp, vs = _ramp_state("lowpass")
    before = vs.copy()
    bridge_gap(vp, vs, 1.0, 1.0)  # no gap
    np.testing.assert_array_equal(vs, before)
    vp, vs = _ramp_state("levant")
    before = vs.copy()
    bridge_gap(vp, vs, 1.0, 10.0)
    np.testing.assert_array_equal(vs, before)
    vp = VelocityEstimator().to_array(TS)
    vs = np.zeros(4)
    bridge_gap(vp, vs, 1.0, 10.0)
    np.testing.assert_array_equal(vs, np.zeros(4))


def test_gap_periods_rounds_the_sample_times():
    assert gap_periods(0.0021, 0.0001, TS) == 20.0
    assert gap_periods(0.00011, 0.0, TS) == 1.0  # within rounding of one period
    assert gap_periods(1.0, -math.inf, TS) == 1.0  # no last sample
