"""Tracking metrics against closed forms (metrics.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from servogantry import SimulationResult, tracking_metrics
from servogantry.simulation import CORE_SIGNALS, Status


def hand_made_result(error: np.ndarray, command: np.ndarray, Ts: float) -> SimulationResult:
    n = len(error)
    signals = np.zeros((n, len(CORE_SIGNALS)))
    signals[:, CORE_SIGNALS.index("error")] = error
    signals[:, CORE_SIGNALS.index("command")] = command
    return SimulationResult(
        time=np.arange(n) * Ts,
        signals=signals,
        signal_names=CORE_SIGNALS,
        status=Status.OK,
        params={"Ts": Ts},
        stats={},
    )


def test_tracking_metrics_closed_form():
    n, Ts, c, a = 1000, 1e-3, 2e-6, 0.5
    k = np.arange(n)
    error = c * (k - 600)  # ramp from -1.2 mm to +0.8 mm; error >= 1 s when k >= 1000: none
    command = a * (-1.0) ** k  # square wave of amplitude a, toggling every sample
    metrics = tracking_metrics(hand_made_result(error, command, Ts), steady_after=0.4)
    # sum_{j=-600}^{399} j^2 = sum_1^600 j^2 + sum_1^399 j^2, with sum_1^m j^2 = m(m+1)(2m+1)/6
    sq = 600 * 601 * 1201 / 6 + 399 * 400 * 799 / 6
    steady = k >= 400  # t >= 0.4 s: j = -200..399
    sq_steady = 200 * 201 * 401 / 6 + 399 * 400 * 799 / 6
    abs_sum = 600 * 601 / 2 + 399 * 400 / 2
    expected = {
        "rms_error": c * math.sqrt(sq / n),
        "max_error": c * 600,
        "mean_abs_error": c * abs_sum / n,
        "rms_error_steady": c * math.sqrt(sq_steady / steady.sum()),
        "max_error_steady": c * 399,  # over j = -200..399
        "rms_u": a,
        # n - 1 jumps of 2a over a duration of n Ts
        "u_total_variation_per_s": 2 * a * (n - 1) / (n * Ts),
    }
    assert set(metrics) == set(expected)
    for name, value in expected.items():
        # rtol: float64 summation of 1000 terms, far below 1e-12
        assert metrics[name] == pytest.approx(value, rel=1e-12, abs=0), name


def test_tracking_metrics_steady_window_past_the_end_is_nan():
    metrics = tracking_metrics(hand_made_result(np.ones(10), np.zeros(10), 1e-3), steady_after=1)
    assert math.isnan(metrics["rms_error_steady"])
    assert metrics["rms_error"] == 1.0 and metrics["u_total_variation_per_s"] == 0.0
