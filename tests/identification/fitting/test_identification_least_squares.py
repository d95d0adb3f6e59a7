"""The least-squares core (identification/fitting/least_squares.py).

The uncertainty machinery is checked against an independent reference: the
textbook covariance of ordinary least squares and the coverage of its
intervals in seeded Monte-Carlo runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from identification_fit_helpers import _quiet

from servogantry.identification import IdentifiabilityWarning, least_squares_fit


def _linear_problem(seed: int, n: int = 200, sigma: float = 0.1):
    rng = np.random.default_rng(seed)
    x = np.linspace(-1.0, 1.0, n)
    X = np.column_stack([np.ones(n), x, x**2])
    truth = np.array([1.0, 2.0, -0.5])
    y = X @ truth + rng.normal(0.0, sigma, n)
    return X, y, truth


def test_core_matches_ordinary_least_squares_covariance():
    X, y, _ = _linear_problem(0)
    names = ["a", "b", "c"]
    est, msgs, _ = least_squares_fit(
        lambda p: X @ np.array([p[n] for n in names]) - y, dict.fromkeys(names, 0.0),
        units=dict.fromkeys(names, "-"),
    )  # fmt: skip
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ beta
    cov = (r @ r) / (len(y) - 3) * np.linalg.inv(X.T @ X)
    for i, n in enumerate(names):
        # same estimator, same formula: agreement to the solver's tolerance
        assert est[n].value == pytest.approx(beta[i], rel=1e-8, abs=1e-10)
        assert est[n].stderr == pytest.approx(math.sqrt(cov[i, i]), rel=1e-6)
    assert msgs == []


def test_core_intervals_cover_95_percent():
    names = ["a", "b", "c"]
    hits = 0
    runs = 300
    for seed in range(runs):
        X, y, truth = _linear_problem(seed, n=50)
        est, _, _ = least_squares_fit(
            lambda p, X=X, y=y: X @ np.array([p[n] for n in names]) - y,
            dict.fromkeys(names, 0.0), units=dict.fromkeys(names, "-"),
        )  # fmt: skip
        hits += est["b"].low <= truth[1] <= est["b"].high
    # binomial(300, 0.95): 3 standard deviations are +-3.8 %
    assert 0.91 <= hits / runs <= 0.99


def test_core_flags_a_parameter_the_residuals_do_not_depend_on():
    X, y, _ = _linear_problem(1)
    with pytest.warns(IdentifiabilityWarning, match="test: d is poorly identifiable: its "
                      "Jacobian column is near zero"):  # fmt: skip
        est, msgs, _ = least_squares_fit(
            lambda p: X @ np.array([p["a"], p["b"], p["c"]]) - y + 0.0 * p["d"],
            {"a": 0.0, "b": 0.0, "c": 0.0, "d": 1.0}, units=dict.fromkeys("abcd", "-"),
            context="test",
        )  # fmt: skip
    assert not est["d"].identified and est["a"].identified
    assert len(msgs) == 1


def test_core_flags_an_interval_wider_than_the_estimate():
    X, y, _ = _linear_problem(2, sigma=5.0)  # noise 50 x the signal of c
    (est, msgs, _), issued = _quiet(
        least_squares_fit, lambda p: X @ np.array([p["a"], p["b"], p["c"]]) - y,
        dict.fromkeys("abc", 0.0), units=dict.fromkeys("abc", "-"),
    )  # fmt: skip
    assert any(m.startswith("c is poorly identifiable: its 95% interval [") for m in issued)
    assert issued == msgs  # what is warned is what is reported
    assert not est["c"].identified
    assert est["c"].high - est["c"].low > abs(est["c"].value)


def test_core_flags_a_parameter_at_its_bound():
    X, y, _ = _linear_problem(3)
    (est, _, _), issued = _quiet(
        least_squares_fit, lambda p: X @ np.array([p["a"], p["b"], p["c"]]) - y,
        {"a": 0.0, "b": 0.5, "c": 0.0}, units=dict.fromkeys("abc", "-"), bounds={"b": (0.0, 1.0)},
    )  # fmt: skip
    assert any(m.startswith("b is poorly identifiable: it ended at a bound") for m in issued)
    # the truth 2 is outside [0, 1]: the search stops at the bound (to its margin)
    assert est["b"].value == pytest.approx(1.0, abs=1e-6)


def test_core_log_parameters_get_positive_intervals():
    rng = np.random.default_rng(4)
    t = np.linspace(0, 1, 100)
    y = 3.0 * np.exp(-t / 0.2) + rng.normal(0, 0.01, t.size)
    est, _, _ = least_squares_fit(
        lambda p: p["A"] * np.exp(-t / p["tau"]) - y, {"A": 6.0, "tau": 0.4},
        units={"A": "-", "tau": "s"}, positive=("A", "tau"),
    )  # fmt: skip
    # noise 0.01 on 100 samples: the estimate is within 2 % of the truth
    assert est["tau"].value == pytest.approx(0.2, rel=0.02)
    assert 0 < est["tau"].low < est["tau"].value < est["tau"].high


def test_a_trial_step_beyond_the_float_range_is_rejected_not_raised():
    # a log-searched parameter whose optimum sits near the largest double: the first
    # trust-region step (about |x0| = 700 in log) overshoots exp's range; the search
    # must reject it (non-finite residuals) and converge, not raise OverflowError
    def residuals(p):
        return np.array([p["a"] / 1.7e308 - 1.0, 0.0])

    (est, _, res), _ = _quiet(least_squares_fit, residuals, {"a": math.exp(700.0)},
                              units={"a": "N"}, positive=["a"], x_scale=1.0)  # fmt: skip
    assert res.success
    assert est["a"].value == pytest.approx(1.7e308, rel=1e-9)
