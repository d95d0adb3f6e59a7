"""Encoder model of the engine: quantisation, seeded noise, whole-sample delay.

All runs are open loop (``open_loop_force``): the plant trajectory then does
not depend on the sensor, so runs that differ only in the sensor share the
same true position and can be compared sample by sample.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from servogantry import Disturbance, Sensor, simulate

TS = 1e-4
DURATION = 1.0
N = round(DURATION / TS)


def open_loop(sensor: Sensor):
    """Sliding motion over ~1 cm: F(t) = 2 sin(2 pi 0.5 t) N, default disturbance."""
    t = np.arange(N + 1) * TS
    return simulate(
        open_loop_force=(t, 2.0 * np.sin(np.pi * t)),
        duration=DURATION,
        Ts=TS,
        sensor=sensor,
        disturbance=Disturbance(),
    )


@pytest.fixture(scope="module")
def exact_run():
    return open_loop(Sensor(resolution=0.0))


@pytest.mark.parametrize("q", [1e-7, 1e-6, 3e-7, 5e-9])
def test_quantisation_rounds_true_position_to_nearest_count(q, exact_run):
    result = open_loop(Sensor(resolution=q))
    position = result["position"]
    np.testing.assert_array_equal(position, exact_run["position"])  # same open-loop motion
    measured = result["measured_position"]
    counts = measured / q
    # integer-valued: m = q * n rounds to within a few ulp of n (|n| <= 1e7 here)
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-9)
    # round to nearest, reference np.rint: exact, both are q times the same integer
    # (ties x/q = n + 1/2 exactly have probability zero on this trajectory)
    np.testing.assert_array_equal(measured, q * np.rint(position / q))
    assert np.max(np.abs(measured - position)) <= 0.5 * q * (1 + 1e-9)  # 1e-9: rounding of x/q
    assert len(np.unique(measured)) > 100  # the trace spans many counts: the test has teeth


def test_zero_resolution_disables_quantisation(exact_run):
    np.testing.assert_array_equal(exact_run["measured_position"], exact_run["position"])


def test_noise_is_seeded_and_reproducible():
    noisy = {seed: open_loop(Sensor(noise_rms=5e-8, seed=seed)) for seed in (3, 4)}
    again = open_loop(Sensor(noise_rms=5e-8, seed=3))
    np.testing.assert_array_equal(noisy[3]["measured_position"], again["measured_position"])
    differ = noisy[3]["measured_position"] != noisy[4]["measured_position"]
    # sigma = q / 2: nearly every sample moves by a count with some probability
    assert differ.mean() > 0.3, differ.mean()


def test_noise_statistics_and_quantisation_after_noise(exact_run):
    sigma, q = 2e-7, 1e-7
    result = open_loop(Sensor(noise_rms=sigma, resolution=q, seed=12))
    measured = result["measured_position"]
    counts = measured / q
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-9)  # still counts
    residual = measured - exact_run["position"]
    # noise then rounding: variance sigma^2 + q^2 / 12 (rounding error ~ uniform for sigma > q)
    expected_std = math.sqrt(sigma**2 + q**2 / 12)
    # rtol 5 %: the std estimate of 1e4 samples scatters 1/sqrt(2 N) = 0.7 %
    np.testing.assert_allclose(np.std(residual), expected_std, rtol=0.05)
    # atol: 5 standard errors of the mean, 5 sigma / sqrt(N)
    assert abs(np.mean(residual)) < 5 * expected_std / math.sqrt(N)


@pytest.mark.parametrize("d", [1, 3, 17])
def test_delay_is_exactly_d_samples(d):
    sensor = Sensor(noise_rms=3e-8, seed=5)  # noise makes every sample distinct
    base = open_loop(sensor)
    delayed = open_loop(sensor.replace(delay_samples=d))
    np.testing.assert_array_equal(delayed["position"], base["position"])
    y0 = base["measured_position"]
    yd = delayed["measured_position"]
    # exact: the delay line copies values, no arithmetic
    np.testing.assert_array_equal(yd[d:], y0[:-d])
    np.testing.assert_array_equal(yd[:d], np.full(d, y0[0]))
