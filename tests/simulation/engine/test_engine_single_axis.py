"""The single-axis loop (engine/single_axis.py, sample_steps.py).

The stateful runtime reproduces the loop's commands exactly, divergence
stops a run and keeps what finished, a chunked run equals a whole one, and
the PD closed loop tracks the default sine.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from engine_runs import TS, positive_feedback

from servogantry import (
    PD,
    Axis,
    Integrator,
    LuGre,
    Sensor,
    simulate,
    tracking_metrics,
)
from servogantry.controllers import ControlContext, OpenLoopCommand, VelocityEstimator
from servogantry.simulation import Status

# --- the stateful runtime runs the very kernels of the loop -----------------------------------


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


# --- divergence stops the run and keeps what finished -----------------------------------------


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
    assert result.message.startswith(
        "position limit" if status == Status.POSITION_LIMIT else "diverged"
    )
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


# --- chunks -----------------------------------------------------------------------------------


def test_chunked_run_with_progress_is_identical():
    fractions = []
    chunked = simulate(PD(), duration=2.5, Ts=TS, progress=fractions.append)
    whole = simulate(PD(), duration=2.5, Ts=TS)
    # progress runs 1-s chunks; the loop state carries over: exact
    np.testing.assert_array_equal(chunked.signals, whole.signals)
    assert fractions == [0.4, 0.8, 1.0]


# --- the PD closed loop tracks the default sine -----------------------------------------------


def test_pd_tracks_default_sine_scenario():
    result = simulate(PD())  # scenario "sine": 1 mm, 0.5 Hz, 10 s at 10 kHz
    assert result.success
    metrics = tracking_metrics(result)
    # PD stiffness M w^2 = 6.3e4 N/m at 40 Hz against friction <= Fs = 1.5 N plus |d| <= 0.3 N:
    # quasi-static error <= 1.8 / 6.3e4 = 29 µm, so 100 µm is a safe bound (measured ~17 µm)
    assert metrics["rms_error"] < 1e-4, metrics
    assert metrics["max_error"] < 1e-4, metrics
    assert np.max(np.abs(result["command"])) < 10.0  # never saturates
    # evaluation-count bound: the loop stays slow (rate Ts < 0.05, INTEGRATORS.md), so no
    # extra sub-steps beyond the anchor's RK4 x 10 = 40 evaluations per sample
    assert result.stats["rhs_evaluations"] <= 4 * 10 * len(result.time)


def test_kernels_cached_tells_a_compiled_loop_from_one_to_compile(tmp_path, monkeypatch):
    """What ``servogantry run`` decides its "compiling kernels" message on: a dispatcher
    neither compiled nor in its cache is not ready; once compiled, it is; the loop of
    a run just made is."""
    import numba as nb

    from servogantry import simulate
    from servogantry.controllers import PID
    from servogantry.simulation.engine import kernels_cached
    from servogantry.simulation.engine.single_axis import dispatcher_ready

    @nb.njit
    def twice(x):
        return 2.0 * x

    assert not dispatcher_ready(twice)
    twice(1.0)
    assert dispatcher_ready(twice)
    simulate(PID(), duration=0.01)
    assert kernels_cached()
