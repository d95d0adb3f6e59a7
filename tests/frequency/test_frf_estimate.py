"""The FRF estimator and the excitation on synthetic signals of a known discrete loop.

Reference: a discrete plant ``P(z)`` (zero-order hold of a mass-spring-damper)
in a loop with a discrete PD ``C(z)``, driven at the plant input by the
multisine ``r``: ``u = S r``, ``y = P S r`` computed by
``control.forced_response``, independently of the estimator.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from servogantry.frequency.frf import (
    Traverse,
    detect_period,
    estimate_periodic,
    frf_from_log,
    shaped_multisine,
    tone_bins,
)
from servogantry.frequency.frf.excitation import refine_phases, schroeder_phases
from servogantry.models.base import ParameterError

TS = 1e-4
N = 2000  # 0.2 s periods: 5 Hz grid


def _loop():
    P = control.c2d(control.tf([10.0], [1.0, 2.0, 100.0]), TS, "zoh")
    zi = control.tf([1.0], [1.0, 0.0], TS)
    w = 2 * np.pi * 20
    C = (w * w + 2 * w * (1 - zi) / TS) / 10.0
    S = control.feedback(control.tf([1.0], [1.0], TS), C * P)
    return P, C, S, control.minreal(P * S, verbose=False)


@pytest.fixture(scope="module")
def synthetic():
    P, C, S, PS = _loop()
    bins = tone_bins(N, TS, 5.0, 4000.0, 60)
    exc = shaped_multisine(N, TS, bins, np.ones(bins.size), 1.0, 1.0)
    periods, transient = 4, 2
    r = exc.signal((periods + transient) * N)
    t = np.arange(r.size) * TS
    u = control.forced_response(S, t, r).outputs
    y = control.forced_response(PS, t, r).outputs
    return P, C, S, bins, r, u, y, periods, transient


def test_loop_quantities_match_the_discrete_loop(synthetic):
    # tolerance: 1e-6 relative (a settled, noise-free linear loop; the transient of the
    # loop's slowest pole, exp(-2 pi 20 * 0.4 s), is far below)
    P, C, S, bins, r, u, y, periods, transient = synthetic
    est = estimate_periodic(u, y, r, N, TS, bins, transient, periods)
    z = np.exp(2j * np.pi * est.frequencies_hz * TS)
    np.testing.assert_allclose(est.plant, P(z), rtol=1e-6)
    np.testing.assert_allclose(est.sensitivity, S(z), rtol=1e-6)
    np.testing.assert_allclose(est.open_loop, (C * P)(z), rtol=1e-5)
    np.testing.assert_allclose(est.complementary, 1 - S(z), rtol=1e-5, atol=1e-9)
    assert np.all(est.coherence > 1 - 1e-9)


def test_a_linear_trend_does_not_leak(synthetic):
    # tolerance: 1e-6 relative; a 1 mm/s drift of y and a 0.5 V/s one of u (a traverse)
    P, _, _, bins, r, u, y, periods, transient = synthetic
    t = np.arange(r.size) * TS
    est = estimate_periodic(u + 0.3 + 0.5 * t, y + 1e-3 * t, r, N, TS, bins, transient, periods)
    np.testing.assert_allclose(
        est.plant, P(np.exp(2j * np.pi * est.frequencies_hz * TS)), rtol=1e-6
    )


def test_the_coherence_of_unrelated_noise_is_about_one_over_the_periods():
    # tolerance: the mean over 300 bins of the estimate (expected value 1 / periods = 0.125
    # for independent Gaussian signals), within +-0.04
    rng = np.random.default_rng(3)
    periods = 8
    u, y = rng.standard_normal((2, periods * N))
    bins = np.arange(10, 310)
    est = estimate_periodic(u, y, None, N, TS, bins, 0, periods)
    assert abs(est.coherence.mean() - 1 / periods) < 0.04
    with pytest.raises(ParameterError, match="excitation r"):
        _ = est.sensitivity


def test_the_period_is_detected_from_the_excitation(synthetic):
    r = synthetic[4]
    assert detect_period(r) == N
    delayed = np.concatenate((np.zeros(700), r))  # a log starting before the excitation
    assert detect_period(delayed) == N
    with pytest.raises(ParameterError, match="period"):
        detect_period(np.random.default_rng(0).standard_normal(4 * N))


def test_tones_sit_on_the_grid_and_skip_a_disturbance_bin():
    bins = tone_bins(10000, TS, 2.0, 4500.0, 300, exclude_hz=(5.0, 1.0))
    assert bins[0] == 2 and bins[-1] == 4500
    assert 5 not in bins and np.all(np.diff(bins) > 0)
    with pytest.raises(ParameterError, match="no tone"):
        tone_bins(100, TS, 60.0, 80.0, 10)  # 100 Hz grid


def test_schroeder_phases_of_a_flat_spectrum_are_the_closed_form():
    # phi_k = -pi k (k + 1) / n for equal amplitudes (Schroeder 1970), k = 0..n-1
    n = 37
    k = np.arange(n)
    expected = np.mod(-np.pi * k * (k + 1) / n, 2 * np.pi)
    got = schroeder_phases(np.ones(n))
    np.testing.assert_allclose(np.angle(np.exp(1j * (got - expected))), 0, atol=1e-9)


def test_the_refined_phases_lower_the_peak():
    # log-spaced tones: Schroeder's rule alone leaves a crest factor near 4
    bins = tone_bins(10000, TS, 2.0, 4500.0, 300)
    amps = np.ones(bins.size)
    resp = 1 / (2j * np.pi * bins)
    spectrum = np.zeros(5001, complex)

    def peak(phases):
        spectrum[bins] = amps * resp * np.exp(1j * phases)
        return np.abs(np.fft.irfft(spectrum, 10000)).max()

    assert peak(refine_phases(10000, bins, amps, resp)) < 0.7 * peak(schroeder_phases(amps))


def test_the_budgets_bind():
    # tolerance: 1e-9 relative; both peaks at most their budget, one of them equal
    bins = tone_bins(5000, TS, 2.0, 4500.0, 100)
    resp = 10.0 / (2j * np.pi * bins * 2e-4 * 5000)
    exc = shaped_multisine(5000, TS, bins, resp, 0.01, 2.0)
    one = exc.one_period()
    spectrum = np.zeros(2501, complex)
    spectrum[bins] = exc.amplitudes * resp * np.exp(1j * exc.phases) * 2500
    motion = np.abs(np.fft.irfft(spectrum, 5000)).max()
    volts = np.abs(one).max()
    assert volts <= 2.0 * (1 + 1e-9) and motion <= 0.01 * (1 + 1e-9)
    assert max(volts / 2.0, motion / 0.01) == pytest.approx(1.0, rel=1e-9)
    np.testing.assert_allclose(exc.signal(3 * 5000)[5000:10000], one, atol=1e-12)


def test_the_traverse_is_smooth_and_integrates():
    # tolerance: trapezoidal integral of the velocity, 1e-9 m at 0.1 ms steps
    tr = Traverse(velocity=0.02, ramp_time=0.3)
    t = np.arange(0, 1.0, 1e-4)
    s = tr.sample(t)
    assert s[0, 1] == 0 and s[-1, 1] == pytest.approx(0.02)
    # no velocity jump: steps within the largest acceleration v pi / (2 ramp_time) times dt
    assert np.max(np.abs(np.diff(s[:, 1]))) <= 0.02 * np.pi / 0.6 * 1e-4 * (1 + 1e-9)
    integral = np.concatenate(([0.0], np.cumsum((s[1:, 1] + s[:-1, 1]) / 2 * 1e-4)))
    np.testing.assert_allclose(s[:, 0], integral, atol=1e-9)
    assert tr.end_position(1.0) == pytest.approx(0.02 * (1.0 - 0.15))


def test_a_log_gives_the_plant_and_the_loop(synthetic):
    # tolerance: 1e-6 relative, as the estimator; the period detected, tones found from r
    P, _, _, bins, r, u, y, periods, _ = synthetic
    t = np.arange(r.size) * TS
    res = frf_from_log(t, u, y, r, transient_periods=2)
    assert res.context["period"] == pytest.approx(N * TS) and res.context["periods"] == periods
    np.testing.assert_array_equal(res.estimate.bins, bins)
    np.testing.assert_allclose(
        res.plant, P(np.exp(2j * np.pi * res.frequencies_hz * TS)), rtol=1e-6
    )
    assert res.margins is not None and np.isfinite(res.sensitivity_peak_db)
    plant_only = frf_from_log(t, u, y, period=N * TS, transient_periods=2)
    assert not plant_only.has_loop
    np.testing.assert_array_equal(plant_only.estimate.bins, bins)


def test_a_log_is_checked():
    t = np.arange(4000) * TS
    x = np.sin(2 * np.pi * 50 * t)
    with pytest.raises(ParameterError, match="period"):
        frf_from_log(t, x, x)  # neither excitation nor period
    jitter = t.copy()
    jitter[1000] += 0.3 * TS
    with pytest.raises(ParameterError, match="uniformly"):
        frf_from_log(jitter, x, x, period=0.02)
    bad = x.copy()
    bad[7] = np.nan
    with pytest.raises(ParameterError, match="'position' row 7"):
        frf_from_log(t, x, bad, period=0.02)
    with pytest.raises(ParameterError, match="at least 2 must remain"):
        frf_from_log(t, x, x, period=0.2)
