"""A run's record is enough to rerun it (engine/records.py)."""

from __future__ import annotations

import numpy as np
from engine_runs import TS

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
)
from servogantry.controllers import VelocityEstimator
from servogantry.simulation import rebuild_simulation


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
