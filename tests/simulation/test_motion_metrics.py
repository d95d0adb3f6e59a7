"""Motion metrics (motion_metrics.py) against closed forms and direct numpy computations, and
max_error_steady of the batch loop equal to the single run's."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import servogantry as sg
from servogantry import SimulationResult
from servogantry.controllers import PID
from servogantry.simulation import CORE_SIGNALS, Status
from servogantry.simulation.batch import METRIC_NAMES, simulate_batch
from servogantry.simulation.motion_metrics import (
    cumulative_spectrum,
    motion_metrics,
    move_metrics,
    moving_statistics,
)
from servogantry.simulation.trajectories import Hold, PointToPoint


def trace(reference: np.ndarray, error: np.ndarray, Ts: float) -> SimulationResult:
    signals = np.zeros((reference.size, len(CORE_SIGNALS)))
    signals[:, CORE_SIGNALS.index("reference")] = reference
    signals[:, CORE_SIGNALS.index("error")] = error
    signals[:, CORE_SIGNALS.index("position")] = reference + error
    return SimulationResult(time=np.arange(reference.size) * Ts, signals=signals,
                            signal_names=CORE_SIGNALS, status=Status.OK, params={"Ts": Ts},
                            stats={})  # fmt: skip


def step_response(tau: np.ndarray, zeta: float, wn: float) -> np.ndarray:
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), tau >= 0."""
    wd = wn * math.sqrt(1 - zeta**2)
    decay = np.exp(-zeta * wn * tau)
    return 1 - decay * (np.cos(wd * tau) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * tau))


@pytest.mark.parametrize("zeta", [0.2, 0.45, 0.7])
def test_second_order_step_settling_and_overshoot_match_the_closed_form(zeta):
    Ts, wn, d, k0 = 1e-4, 2 * math.pi * 20, 1e-3, 500
    t = np.arange(20_000) * Ts
    t0 = t[k0]
    tau = np.clip(t - t0, 0.0, None)
    reference = np.where(t >= t0, d, 0.0)
    position = d * step_response(tau, zeta, wn)
    (move,) = move_metrics(trace(reference, position - reference, Ts), [(t0, t0, 0.0, d)],
                           settle_fraction=0.02, settle_floor=0.0)  # fmt: skip
    # overshoot: d exp(-pi zeta / sqrt(1 - zeta^2)) at the peak; the nearest sample is within
    # Ts/2 of it, so below it by at most max|x''| (Ts/2)^2 / 2, |x''| <= d wn^2 / sqrt(1-zeta^2)
    exact = d * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    tol = 0.5 * d * wn**2 / math.sqrt(1 - zeta**2) * (Ts / 2) ** 2
    assert 0.0 <= exact - move["overshoot"] <= tol + 1e-18
    assert move["overshoot_percent"] == pytest.approx(100 * move["overshoot"] / d, rel=1e-12)
    # settling time into the 2 % band: the last crossing of |x - d| = 0.02 d of the exact
    # response (grid of 1 µs, refined by brentq); the sampled one is the first sample after
    # it: at most one sample later
    band = 0.02 * d

    def outside(s):
        return abs(d * step_response(np.array([s]), zeta, wn)[0] - d) - band

    grid = np.arange(0.0, 10 / (zeta * wn), 1e-6)
    last = np.flatnonzero(np.abs(d * step_response(grid, zeta, wn) - d) > band)[-1]
    t_exact = brentq(outside, grid[last], grid[last + 1], xtol=1e-12)
    assert move["band"] == band
    assert 0.0 <= move["settling_time"] - t_exact <= Ts + 1e-9


def test_moving_statistics_equal_a_direct_computation():
    rng = np.random.default_rng(7)
    Ts, n, window = 1e-3, 3000, 0.025
    t = np.arange(n) * Ts
    error = 1e-6 * rng.standard_normal(n) + 1e-3 * np.exp(-t / 0.05)  # big start transient
    result = trace(np.zeros(n), error, Ts)
    time, mean, std = moving_statistics(result, window)
    N = 25
    views = np.lib.stride_tricks.sliding_window_view(error, N)
    assert np.all(np.isnan(mean[: N - 1])) and np.all(np.isnan(std[: N - 1]))
    # pandas' rolling sums against the two-pass numpy values: 1e-6 of the 1 µm noise
    # (well above float64 round-off of the transient's 1 mm, below any real difference)
    np.testing.assert_allclose(mean[N - 1 :], views.mean(axis=1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(std[N - 1 :], views.std(axis=1), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(time, t)
    metrics, _ = motion_metrics(result, None, steady_after=1.0, window=window)
    k0 = 1000  # first sample with t >= 1 s; windows starting there end at k0 + N - 1
    steady = views[k0:]
    assert metrics["moving_mean_max"] == pytest.approx(np.abs(steady.mean(axis=1)).max(),
                                                       rel=0, abs=1e-12)  # fmt: skip
    assert metrics["moving_std_max"] == pytest.approx(steady.std(axis=1).max(), rel=0, abs=1e-12)
    assert math.isnan(metrics["standstill_jitter"]) and math.isnan(metrics["settling_time_max"])


def test_point_to_point_settling_overshoot_and_jitter_of_a_constructed_error():
    Ts, c, blip = 1e-4, 2e-8, 50  # alternating +-c at standstill; a blip of 50 samples per move
    trajectory = PointToPoint(waypoints=(0.0, 1e-3, -1e-3), dwell=0.1, start_time=0.05)
    t = np.arange(int(0.8 / Ts)) * Ts
    reference = trajectory.sample(t)[:, 0]
    error = c * (-1.0) ** np.arange(t.size)
    band = max(1e-4 * 1e-3, 10 * 1e-7)  # default: 0.01 % of 1 mm < 10 counts of 0.1 µm
    ends = []
    for _, end, p0, p1 in trajectory.moves():
        k = int(np.searchsorted(t, end))
        error[k : k + blip] = 5 * band * np.sign(p1 - p0)  # past the target, in the move's way
        ends.append((k, end))
    result = trace(reference, error, Ts)
    result.params["sensor"] = {"resolution": 1e-7}
    metrics, moves = motion_metrics(result, trajectory, steady_after=0.0)
    for move, (k, end) in zip(moves, ends, strict=True):
        assert move["band"] == pytest.approx(band, rel=1e-12)
        assert move["settling_time"] == pytest.approx(t[k + blip] - end, abs=1e-12)
        assert move["overshoot"] == pytest.approx(5 * band, rel=1e-12)
    # every standstill sample (before the first move, after each blip) has |e| = c exactly
    assert metrics["standstill_jitter"] == pytest.approx(c, rel=1e-12)
    # the moves are 1 mm and 2 mm long: the largest percentage is the first one's
    assert metrics["overshoot_max_percent"] == pytest.approx(100 * 5 * band / 1e-3, rel=1e-12)


def test_hold_jitter_is_the_steady_rms_and_the_spectrum_ends_there():
    Ts, n = 1e-4, 4000
    t = np.arange(n) * Ts
    f0, a = 250.0, 3e-7  # on a periodogram bin of the 0.3 s steady window (75 periods)
    error = a * np.sin(2 * np.pi * f0 * t) + 1e-8 * np.cos(2 * np.pi * 2000.0 * t)
    result = trace(np.full(n, 2e-4), error, Ts)
    metrics, moves = motion_metrics(result, Hold(position=2e-4), steady_after=0.1)
    rms_steady = sg.tracking_metrics(result, steady_after=0.1)["rms_error_steady"]
    assert moves == [] and math.isnan(metrics["overshoot_max"])
    assert metrics["standstill_jitter"] == pytest.approx(rms_steady, rel=1e-12)
    f, rms = cumulative_spectrum(result, steady_after=0.1)
    assert rms[-1] == pytest.approx(rms_steady, rel=1e-9)  # Parseval
    # below f0 nothing, from f0 on the sine's a / sqrt(2) (the 2 kHz line adds only 7e-9)
    assert rms[f < f0 - 10].max() < 1e-3 * a
    assert rms[(f >= f0) & (f < 1000)] == pytest.approx(a / math.sqrt(2), rel=1e-9)


def test_batch_max_error_steady_equals_the_single_run_and_the_trace():
    run = {"controller": PID(), "duration": 0.3, "sensor": sg.Sensor(noise_rms=2e-8, seed=4)}
    (row,) = simulate_batch([run], steady_after=0.1)
    single = sg.simulate(**run)
    metrics = sg.tracking_metrics(single, steady_after=0.1)
    for name in METRIC_NAMES:
        assert row[name] == metrics[name], name
    e = single["error"][single.time >= 0.1]
    assert metrics["max_error_steady"] == np.abs(e).max()  # exact: a maximum, no rounding
    assert metrics["max_error_steady"] <= metrics["max_error"]


def test_max_error_steady_of_a_ramp():
    Ts, c = 1e-3, 2e-6
    k = np.arange(1000)
    result = trace(np.zeros(k.size), c * (k - 600), Ts)  # e from -1.2 mm to +0.798 mm
    metrics = sg.tracking_metrics(result, steady_after=0.4)  # t >= 0.4 s: k - 600 = -200..399
    assert metrics["max_error_steady"] == pytest.approx(c * 399, rel=1e-15)
    assert metrics["max_error"] == pytest.approx(c * 600, rel=1e-15)


def test_the_scenario_sets_how_motion_metrics_are_taken(tmp_path):
    """``motion:`` in a scenario file: its settings reach metrics.json; a bad value or an
    unknown key is refused naming the field; the stage hash does not see them."""
    from servogantry.comparison import run_comparison
    from servogantry.models.base import ParameterError
    from servogantry.simulation.scenario import load_scenario
    from servogantry.tuning import stage_hash

    base = "name: p2p\nduration: 0.4\nsteady_after: 0.1\ntrajectory: {kind: point-to-point}\n"
    path = tmp_path / "p2p.yaml"
    path.write_text(base + "motion: {moving_window: 0.02, settle_fraction: 0.02, "
                    "settle_floor: 1.0e-6}\n")  # fmt: skip
    sc = load_scenario(path)
    doc = run_comparison(sc, ["pid"]).to_json([])
    assert doc["runs"][0]["motion_parameters"] == {
        "moving_window": 0.02, "settle_fraction": 0.02, "settle_floor": 1e-6}  # fmt: skip
    plain = tmp_path / "plain.yaml"
    plain.write_text(base)
    assert stage_hash(load_scenario(plain)) == stage_hash(sc)
    for bad, field in (("motion: {moving_window: -1}\n", "moving_window"),
                       ("motion: {settle_fraction: 1.5}\n", "settle_fraction"),
                       ("motion: {window: 0.01}\n", "window")):  # fmt: skip
        path.write_text(base + bad)
        with pytest.raises(ParameterError, match=field):
            load_scenario(path)
