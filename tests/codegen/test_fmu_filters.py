"""FMUs meet command filters and flexible dynamics.

The controller FMU carries a scenario's ``command_filters`` chain in its step
(generated as ``servogantry codegen`` does): driven through FMPy with the
inputs of a ``servogantry.simulate`` run with the same chain, its ``command``
equals the simulator's bit for bit (the ASMC saturates through the chain, so
the clip window is exercised). The plant FMU is the rigid axis: non-rigid
``dynamics`` are refused, in Python and on the command line (exit code 2).
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from fmu_helpers import N_SAMPLES, Slave, drive
from typer.testing import CliRunner

import servogantry as sg
from servogantry.cli.main import app
from servogantry.codegen.fmu import controller_fmu, plant_fmu, plant_model
from servogantry.controllers import ControlContext
from servogantry.controllers.filters import LowPass, Notch
from servogantry.models.base import ParameterError
from servogantry.models.dynamics import Actuator, Dynamics
from servogantry.simulation.scenario import load_scenario

FILTERS = (Notch(frequency_hz=300.0, width=0.3), LowPass(frequency_hz=1500.0))


def _runs(name: str):
    """``(controller, context, run with the chain, run without)`` on ``sine``."""
    sc = load_scenario("sine").replace(duration=N_SAMPLES * 1e-4)
    ctrl = sc.controller(name)
    ctx = ControlContext(Ts=sc.Ts, axis=sc.axis, friction=sc.friction)
    run = sg.simulate(ctrl, **sc.replace(command_filters=FILTERS).simulate_kwargs())
    plain = sg.simulate(ctrl, **sc.simulate_kwargs())
    return ctrl, ctx, run, plain


@pytest.mark.parametrize(("name", "fmi"), [("pid", 2), ("asmc", 3)])
def test_the_controller_fmu_runs_the_chain_as_the_simulator(cc, tmp_path, name, fmi):
    ctrl, ctx, run, plain = _runs(name)
    assert run.success and run.time.size == N_SAMPLES
    path = controller_fmu(ctrl, ctx, tmp_path, fmi=fmi, command_filters=FILTERS)
    md = read_model_description(str(path))
    assert "2 command filter(s) (notch, low-pass)" in md.description
    slave = Slave(path, tmp_path)
    try:
        out = drive(slave, run, ["command", "velocity_estimate"], ctx.Ts)
    finally:
        slave.close()
    np.testing.assert_array_equal(out[:, 0], run["command"])  # identical doubles
    np.testing.assert_array_equal(out[:, 1], run["velocity_estimate"])
    # the chain matters: the same inputs without it give other commands
    assert np.max(np.abs(run["command"] - plain["command"])) > 1e-3
    if name == "asmc":  # saturated through the chain: the window clipped it
        assert np.max(np.abs(run["command"])) == ctx.axis.u_max


def test_a_filter_at_the_nyquist_frequency_is_refused(tmp_path):
    with pytest.raises(ParameterError, match=r"command_filters\[0\]\.frequency_hz = 5000 Hz"):
        controller_fmu("pid", ControlContext(Ts=1e-4), tmp_path,
                       command_filters=[{"kind": "notch", "frequency_hz": 5000.0}])  # fmt: skip
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(
    ("dynamics", "named"),
    [
        (load_scenario("flexible").dynamics, "dynamics.two_mass"),
        (Dynamics(actuator=Actuator(bandwidth_hz=2000.0)), "dynamics.actuator"),
        ({"actuator": {"delay": 1e-4}}, "dynamics.actuator"),
    ],
)
def test_the_plant_fmu_refuses_non_rigid_dynamics(tmp_path, dynamics, named):
    for build in (lambda: plant_model(dynamics=dynamics),
                  lambda: plant_fmu(tmp_path, dynamics=dynamics)):  # fmt: skip
        with pytest.raises(ParameterError, match=rf"dynamics \({named}\) is not supported"):
            build()
    assert plant_model(dynamics=Dynamics()).identifier == "servogantry_plant"  # rigid: fine


def test_the_cli_builds_a_filtered_controller_and_refuses_a_flexible_plant(cc, tmp_path):
    scenario = tmp_path / "notched.yaml"
    scenario.write_text("command_filters: [{kind: notch, frequency_hz: 300.0}]\n")
    res = CliRunner().invoke(app, ["fmu", "pid", "--scenario", str(scenario),
                                   "--out", str(tmp_path / "ctrl")])  # fmt: skip
    assert res.exit_code == 0, res.output
    md = read_model_description(str(tmp_path / "ctrl" / "pid.fmu"))
    assert "1 command filter(s) (notch)" in md.description
    res = CliRunner().invoke(app, ["fmu", "plant", "--scenario", "flexible",
                                   "--out", str(tmp_path / "plant")])  # fmt: skip
    assert res.exit_code == 2, res.output
    said = " ".join(res.output.split())  # the console wraps long lines
    assert "dynamics (dynamics.two_mass) is not supported by the plant FMU" in said
    assert not (tmp_path / "plant").exists() or not list((tmp_path / "plant").iterdir())
