"""Contour metrics of a run (simulation/contour.py).

References: synthetic error bumps of known height placed after the
reversals, a perfect run, and a line without reversals offset by a known
distance.
"""

from __future__ import annotations

import numpy as np
import pytest

from servogantry.models.base import ParameterError
from servogantry.simulation.contour import contour_metrics, reversal_peaks
from servogantry.simulation.paths import Circle, SegmentPath


def test_reversal_peak_finds_a_synthetic_bump_after_each_reversal():
    c = Circle(radius=2e-3, frequency=0.5, phase=0.1)
    t = np.arange(0, 20001) * 2e-4  # 4 s: 8 reversals
    times = c.reversal_times(t)
    assert times.size == 8
    heights = np.linspace(1e-6, 8e-6, 8)[::-1]
    bump = np.zeros_like(t)
    for tau, height in zip(times, heights, strict=True):
        bump += height * np.exp(-(((t - tau - 0.01) / 0.003) ** 2))  # peaks 10 ms after
    # a larger bump 0.2 s before the first reversal, outside every window
    bump += 2e-5 * np.exp(-(((t - (times[0] - 0.2)) / 0.003) ** 2))
    ref = c.sample(t)[:, :, 0]
    radial = (ref - np.array(c.center)) / c.radius
    metrics = contour_metrics(c, t, ref + bump[:, None] * radial, window=0.05)
    # the bump's sampled maximum: peaks fall on the grid to within 1e-4 s -> exp(-(1e-4/3e-3)^2)
    # = 1 - 1.1e-3, and neighbouring bumps (0.5 s away) add nothing
    np.testing.assert_allclose(metrics["reversal_peaks"], heights, rtol=1.2e-3)
    assert metrics["reversal_peak"] == pytest.approx(heights.max(), rel=1.2e-3)
    assert metrics["contour_max"] == pytest.approx(2e-5, rel=1.2e-3)
    # RMS of the bumps against a direct sum (same samples)
    assert metrics["contour_rms"] == pytest.approx(np.sqrt(np.mean(bump**2)), rel=1e-12)
    np.testing.assert_allclose(metrics["reversal_times"], times, rtol=0, atol=0)
    # a window too short to reach the peaks (5 ms, bumps at 10 ms) sees their rising flank
    short = contour_metrics(c, t, ref + bump[:, None] * radial, window=0.005)
    assert short["reversal_peak"] < 0.1 * heights.max()


def test_metrics_of_a_perfect_run_and_without_reversals():
    c = Circle()
    t = np.arange(0, 10001) * 2e-4
    m = contour_metrics(c, t, c.sample(t)[:, :, 0])
    assert m["contour_max"] < 2e-18 and m["reversal_peak"] < 2e-18  # rounding only
    # phase 0 over [0, 2] s: reversals at 0.5, 1 and 1.5 s (those at t = 0 and 2 s are ends)
    assert m["reversal_times"] == [0.5, 1.0, 1.5] and len(m["reversal_peaks"]) == 3
    line = SegmentPath(segments=[{"type": "line", "end": [4e-3, 3e-3]}])
    tl = np.arange(0.0, line.natural_duration, 1e-3)
    m = contour_metrics(line, tl, line.sample(tl)[:, :, 0] + [-0.6e-6, 0.8e-6])
    assert m["reversal_times"] == [] and np.isnan(m["reversal_peak"])
    # 1 µm along the normal (-0.6, 0.8): rounding of mm-scale coordinates
    assert m["contour_max"] == pytest.approx(1e-6, abs=1e-17)
    assert m["contour_rms"] == pytest.approx(1e-6, abs=1e-17)
    # windows with no sample give NaN
    assert np.isnan(reversal_peaks(t, np.zeros_like(t), [t[-1] + 1.0], 0.05)[0])


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        pytest.param({"points": np.zeros((5, 2))}, "5 rows but t has 4", id="lengths"),
        pytest.param({"points": np.zeros((4, 3))}, "must be (n, 2)", id="shape"),
        pytest.param({"points": np.full((4, 2), np.nan)}, "points[0]", id="nan"),
        pytest.param({"window": 0.0}, "window = 0.0", id="window"),
        pytest.param({"t": [0.0, 2.0, 1.0, 3.0]}, "non-decreasing", id="time"),
    ],
)
def test_contour_metrics_validates_its_inputs(kwargs, expected):
    args = {"t": np.arange(4.0), "points": np.zeros((4, 2)), "window": 0.05, **kwargs}
    with pytest.raises(ParameterError) as err:
        contour_metrics(Circle(), args["t"], args["points"], window=args["window"])
    assert expected in str(err.value)
    with pytest.raises(ParameterError, match=r"Circle\.contour_error"):
        Circle().contour_error([[0.0, 0.0, 0.0]])
