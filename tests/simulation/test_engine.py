"""The sampled-data engine: runtime agreement, divergence, results I/O, rerun, metrics."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pandas as pd
import pytest

from servogantry import (
    PD,
    Axis,
    Disturbance,
    Integrator,
    LuGre,
    ParameterError,
    Sensor,
    SimulationResult,
    Sine,
    simulate,
    tracking_metrics,
)
from servogantry.controllers import ControlContext, OpenLoopCommand, VelocityEstimator
from servogantry.simulation import CORE_SIGNALS, Status, rebuild_simulation

TS = 1e-4


# --- (a) the stateful runtime runs the very kernels of the loop -----------------------------


@pytest.mark.parametrize(
    ("velocity", "sensor"),
    [
        (VelocityEstimator(), Sensor()),
        (VelocityEstimator(method="levant", lipschitz=10.0), Sensor()),
        (VelocityEstimator(method="ideal"), Sensor()),
        (VelocityEstimator(), Sensor(noise_rms=2e-8, seed=1, delay_samples=2)),
    ],
    ids=["lowpass", "levant", "ideal", "lowpass-noise-delay"],
)
def test_runtime_reproduces_logged_commands_exactly(velocity, sensor):
    controller = PD(velocity=velocity)
    compiled = controller.compile(ControlContext(Ts=TS, axis=Axis(), friction=LuGre()))
    result = simulate(compiled, duration=0.5, Ts=TS, sensor=sensor)
    assert result.success
    runtime = compiled.runtime()
    reference = np.column_stack(
        [result["reference"], result["reference_velocity"], result["reference_acceleration"]]
    )
    commands = np.empty(len(result.time))
    velocities = np.empty(len(result.time))
    for k, t in enumerate(result.time):
        commands[k] = runtime.step(
            result["measured_position"][k], t, reference[k], v_true=result["velocity"][k]
        )
        velocities[k] = runtime.velocity
    # exact: the same compiled kernels on the same float64 inputs
    np.testing.assert_array_equal(velocities, result["velocity_estimate"])
    np.testing.assert_array_equal(commands, result["command"])
    assert np.ptp(commands) > 0.01  # the loop is doing something (0.08 V or more)
    runtime.reset()
    y0, v0 = result["measured_position"][0], result["velocity"][0]
    assert runtime.step(y0, 0.0, reference[0], v_true=v0) == commands[0]


# --- (b) divergence stops the run and keeps what finished -----------------------------------


def positive_feedback():
    """PD with the sign of b flipped: unstable, runs into position_limit."""
    compiled = PD().compile(ControlContext(Ts=TS))
    params = compiled.params.copy()
    params[0] = -params[0]
    return {"controller": dataclasses.replace(compiled, params=params), "position_limit": 0.1}


def unstable_integration():
    """200 N open loop with one RK4 step per sample and no rate limit: LuGre's
    rate sigma0 |v| / g exceeds RK4's stability bound above ~0.28 m/s."""
    return {
        "open_loop_force": (np.array([0.0, 1.0]), np.array([200.0, 200.0])),
        "integrator": Integrator(substeps=1, max_rate_step=0.0),
        "position_limit": 1e308,  # let the state overflow before the limit trips
    }


def nan_command():
    """A prescribed command that turns NaN at sample 300."""
    compiled = OpenLoopCommand(command=[0.1] * 10_000).compile(ControlContext(Ts=TS))
    params = compiled.params.copy()
    params[300] = np.nan
    return {"controller": dataclasses.replace(compiled, params=params)}


@pytest.mark.parametrize(
    ("setup", "status"),
    [
        (positive_feedback, Status.POSITION_LIMIT),
        (unstable_integration, Status.NON_FINITE_STATE),
        (nan_command, Status.NON_FINITE_COMMAND),
    ],
    ids=["position-limit", "non-finite-state", "non-finite-command"],
)
def test_divergence_stops_early_and_keeps_finished_samples(setup, status):
    duration = 1.0
    n = round(duration / TS)
    result = simulate(duration=duration, Ts=TS, **setup())
    assert not result.success
    assert result.status == status
    assert result.message.startswith("diverged")
    assert 0 < len(result.time) < n
    assert result.signals.shape == (len(result.time), len(result.signal_names))
    np.testing.assert_array_equal(result.time, np.arange(len(result.time)) * TS)
    assert result.stats["samples"] == len(result.time)
    # every kept sample is a finished one: states, command and measurement are finite.
    # (friction_force may overflow to inf on the last rows of an overflowing state.)
    for name in ("position", "velocity", "z", "command", "measured_position", "error"):
        assert np.all(np.isfinite(result[name])), name
    if status == Status.NON_FINITE_COMMAND:
        assert len(result.time) == 300  # samples 0..299, before the NaN command
        assert np.all(np.isfinite(result.signals))
    if status == Status.POSITION_LIMIT:
        assert np.all(np.isfinite(result.signals))
        assert np.all(np.abs(result["position"]) <= 0.1)  # the limit trips after the last row


# --- (c) results round-trip through Parquet, CSV and pandas ---------------------------------


@pytest.fixture(scope="module")
def short_run():
    return simulate(PD(), duration=0.2, Ts=TS, metadata={"scenario": "sine"})


@pytest.fixture(scope="module")
def diverged_run():
    return simulate(duration=1.0, Ts=TS, **positive_feedback())


def assert_same_result(a: SimulationResult, b: SimulationResult):
    np.testing.assert_array_equal(a.time, b.time)
    np.testing.assert_array_equal(a.signals, b.signals)
    assert a.signal_names == b.signal_names
    assert a.status == b.status
    assert a.params == b.params
    assert a.stats == b.stats
    assert a.version == b.version


@pytest.mark.parametrize("which", ["short_run", "diverged_run"])
def test_parquet_round_trip_is_exact(which, request, tmp_path):
    result = request.getfixturevalue(which)
    path = result.to_parquet(tmp_path / "run.parquet")
    assert_same_result(SimulationResult.read_parquet(path), result)


def test_csv_round_trip_is_exact(short_run, tmp_path):
    path = short_run.to_csv(tmp_path / "run.csv")
    with path.open() as fh:
        header = fh.readline()
    assert header.startswith("# ")
    meta = json.loads(header[2:])
    assert meta == json.loads(json.dumps(short_run.metadata()))
    assert meta["params"]["metadata"]["scenario"] == "sine"
    # the whole first line is a comment; %.17g floats read back exactly
    df = pd.read_csv(path, comment="#", index_col="time")
    assert tuple(df.columns) == short_run.signal_names
    np.testing.assert_array_equal(df.index.to_numpy(), short_run.time)
    np.testing.assert_array_equal(df.to_numpy(), short_run.signals)


def test_to_pandas_has_every_signal(short_run):
    df = short_run.to_pandas()
    assert tuple(df.columns) == CORE_SIGNALS  # PD logs no internal signals
    assert df.index.name == "time"
    np.testing.assert_array_equal(df.index.to_numpy(), short_run.time)
    np.testing.assert_array_equal(df["position"].to_numpy(), short_run["position"])
    assert df.attrs["params"] == short_run.params
    assert df.attrs["status"] == "OK"
    with pytest.raises(KeyError, match="no signal 'nope'"):
        short_run["nope"]


# --- (d) result.params is enough to rerun ----------------------------------------------------


def test_stored_params_reproduce_the_run(tmp_path):
    # every setting away from its default, so that a forgotten one changes the trace
    original = simulate(
        PD(bandwidth_hz=60.0, damping=0.8, velocity=VelocityEstimator(cutoff_hz=1500.0)),
        trajectory=Sine(amplitude=5e-4, frequency=1.0, phase=0.3, offset=1e-5),
        duration=0.5,
        Ts=2e-4,
        axis=Axis(M=1.2, C=0.5),
        friction=LuGre(Fc=0.8, Fs=1.2, sigma2=0.1),
        sensor=Sensor(resolution=5e-8, noise_rms=2e-8, seed=11, delay_samples=1),
        disturbance=Disturbance(
            sine_amplitudes=[0.1],
            sine_frequencies=[3.0],
            sine_phases=[0.5],
            step_times=[0.2],
            step_forces=[0.3],
            ripple_amplitude=0.05,
            ripple_period=1e-4,
        ),
        integrator=Integrator(substeps=4, max_rate_step=0.3),
        nominal_axis=Axis(M=1.0, C=0.5),
        nominal_friction=LuGre(),
        initial_state=(2e-5, 0.0, 1e-6),
        position_limit=0.5,
        command_limit=50.0,
        metadata={"scenario": "custom"},
    )
    assert original.success
    # through the file, as a user would get it back
    stored = SimulationResult.read_parquet(original.to_parquet(tmp_path / "run.parquet")).params
    rerun = simulate(**rebuild_simulation(stored))
    np.testing.assert_array_equal(rerun.time, original.time)
    np.testing.assert_array_equal(rerun.signals, original.signals)  # exact: deterministic
    assert rerun.params == original.params


def test_metadata_cannot_overwrite_recorded_parameters():
    try:
        result = simulate(PD(), duration=0.01, Ts=TS, metadata={"Ts": 5.0})
    except ParameterError:
        return
    assert result.params["Ts"] == TS


def test_chunked_run_with_progress_is_identical():
    fractions = []
    chunked = simulate(PD(), duration=2.5, Ts=TS, progress=fractions.append)
    whole = simulate(PD(), duration=2.5, Ts=TS)
    # progress runs 1-s chunks; the loop state carries over: exact
    np.testing.assert_array_equal(chunked.signals, whole.signals)
    assert fractions == [0.4, 0.8, 1.0]


# --- (e) metrics against closed forms --------------------------------------------------------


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


# --- (f) bad arguments ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration": 0.0}, "duration = 0.0"),
        ({"duration": -1.0}, "duration = -1.0"),
        ({"duration": math.nan}, "duration = nan"),
        ({"duration": math.inf}, "duration = inf"),
        ({"duration": "1"}, "duration = '1'"),
        ({"duration": 1e-5}, "shorter than one period"),
        ({"Ts": 0.0}, "Ts = 0.0"),
        ({"Ts": -1e-4}, "Ts = -0.0001"),
        ({"Ts": math.nan}, "Ts = nan"),
        ({"position_limit": 0.0}, "position_limit = 0.0"),
        ({"initial_state": (0.0, 0.0)}, "initial_state"),
        ({"initial_state": (0.0, math.nan, 0.0)}, "initial_state"),
        ({"controller": None}, "give a controller"),
        ({"controller": "pd"}, "must be a Controller"),
        ({"controller": None, "open_loop_force": ([0.0], [1.0])}, "length >= 2"),
        ({"controller": None, "open_loop_force": ([0.0, 0.0], [1.0, 1.0])}, "increasing"),
        ({"controller": None, "open_loop_force": ([0.0, 1.0], [1.0, math.nan])}, "finite"),
        pytest.param(
            {"duration": True},
            "duration = True",
        ),
    ],
)
def test_simulate_rejects_bad_arguments(kwargs, match):
    kwargs = {"controller": PD(), **kwargs}
    with pytest.raises(ParameterError, match=match):
        simulate(**kwargs)


# --- (g) the PD closed loop tracks the default sine ------------------------------------------


def test_pd_tracks_default_sine_scenario():
    result = simulate(PD())  # scenario "sine": 1 mm, 0.5 Hz, 10 s at 10 kHz
    assert result.success
    metrics = tracking_metrics(result)
    # PD stiffness M w^2 = 6.3e4 N/m at 40 Hz against friction <= Fs = 1.5 N plus |d| <= 0.3 N:
    # quasi-static error <= 1.8 / 6.3e4 = 29 um, so 100 um is a safe bound (measured ~17 um)
    assert metrics["rms_error"] < 1e-4, metrics
    assert metrics["max_error"] < 1e-4, metrics
    assert np.max(np.abs(result["command"])) < 10.0  # never saturates
    # evaluation-count bound: the loop stays slow (rate Ts < 0.05, INTEGRATORS.md), so no
    # extra sub-steps beyond the anchor's RK4 x 10 = 40 evaluations per sample
    assert result.stats["rhs_evaluations"] <= 4 * 10 * len(result.time)
