"""FMI 2.0 co-simulation FMUs of the controllers and of the plant, checked with FMPy.

Controllers: the FMU is driven through FMPy's ``FMU2Slave`` with the
``measured_position`` and references recorded in a ``servogantry.simulate``
run of the Python kernels (the ``sine`` scenario, 0.2 s = 2000 samples): set
the inputs at t_k, ``doStep(t_k, Ts)``, read ``command`` = u_k. Bound: the
issue's ``rtol = 1e-12`` (float64); measured: identical, max difference 0.0.

Plant: an open-loop command sequence (5 Hz sine of 11 V, clipped at the
amplifier's 10 V, velocity reversals, and speeds at which the sub-step rule
adds sub-steps). Against ``simulate`` with the same scheme (RK4, 10 sub-steps):
``rtol = 1e-12`` of the trace's maximum (measured 0.0, the same arithmetic);
against a Dormand-Prince 5 run with 20 sub-steps per sample (a far more
accurate solution), within the RK4 integration error: 1e-9 of max |x1| and
1e-7 of max |x2| (measured 5.3e-11 and 1.1e-9; up to 0.5 m and 6 m/s, where the
sub-step rule takes about 120 sub-steps per sample).
"""

from __future__ import annotations

import dataclasses
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from fmu_helpers import INPUTS, N_SAMPLES, REQUIRED, Slave, drive, fmu_cache, scenario_run
from typer.testing import CliRunner

import servogantry as sg
from servogantry.cli.main import app
from servogantry.codegen.build import STRICT_FLAGS
from servogantry.codegen.fmu import (
    FmuError,
    base_exponents,
    controller_fmu,
    plant_fmu,
)
from servogantry.controllers import ControlContext
from servogantry.controllers.asmc import LAYOUT, STATE_LAYOUT
from servogantry.controllers.openloop import OpenLoopCommand
from servogantry.models.friction import LuGre
from servogantry.models.parameters import Axis
from servogantry.simulation.engine.integrator import Integrator


@pytest.fixture(scope="module")
def controller_fmus(cc, tmp_path_factory):
    """``(fmu path, simulator run, controller)`` by name (FMI 2), built once."""
    return fmu_cache(tmp_path_factory, 2)


@pytest.mark.parametrize("name", REQUIRED)
def test_controller_fmu_is_valid_and_gives_the_python_commands(name, controller_fmus, tmp_path):
    path, run, ctrl = controller_fmus(name)
    assert validate_fmu(str(path)) == []  # FMPy: schema, names, structure, units
    assert run.success and run.time.size == N_SAMPLES
    signals = list(ctrl.compile(ControlContext(Ts=run.params["Ts"])).signal_names)
    outputs = ["command", "velocity_estimate", *signals]
    slave = Slave(path, tmp_path)
    try:
        out = drive(slave, run, outputs, run.params["Ts"])
    finally:
        slave.close()
    # the bound (float64); measured: identical, max |du| = 0.0
    np.testing.assert_allclose(out[:, 0], run["command"], rtol=1e-12, atol=0.0)
    assert np.max(np.abs(run["command"])) > 0.1  # a real trace, not zeros
    for i, signal in enumerate(outputs[1:], start=1):
        np.testing.assert_allclose(out[:, i], run[signal], rtol=1e-12, atol=0.0, err_msg=signal)


def test_simulate_fmu_holds_u_k_over_the_next_step(controller_fmus):
    """FMPy's own master: inputs at t_k, the output after doStep(t_k, Ts) is u_k."""
    path, run, _ = controller_fmus("pid")
    Ts = run.params["Ts"]
    signals = np.zeros(N_SAMPLES, dtype=[("time", float)] + [(n, float) for n in INPUTS])
    signals["time"] = run.time
    for n in INPUTS:
        signals[n] = run[n]
    result = simulate_fmu(str(path), stop_time=N_SAMPLES * Ts, step_size=Ts, output_interval=Ts,
                          input=signals, output=["command"])  # fmt: skip
    assert result["command"][0] == 0.0  # before the first step: nothing computed yet
    np.testing.assert_allclose(result["time"][1:], run.time + Ts, rtol=1e-12)
    np.testing.assert_allclose(result["command"][1:], run["command"], rtol=1e-12, atol=0.0)


def test_parameters_carry_values_units_and_descriptions(controller_fmus):
    path, _, ctrl = controller_fmus("asmc")
    _, _, ctx, _ = scenario_run("asmc")
    compiled = ctrl.compile(ctx)
    md = read_model_description(str(path))
    units = {u.name: u for u in md.unitDefinitions}
    by_name = {v.name: v for v in md.modelVariables}
    for v in md.modelVariables:
        assert v.unit in units, v.name  # every unit declared
        assert f"[{v.unit}]" in v.description or (v.unit == "1" and "[-]" in v.description)
    lam = by_name["law.lam"]
    assert lam.causality == "parameter" and lam.variability == "tunable"
    assert float(lam.start) == compiled.params[LAYOUT.index("lam")]  # the packed value
    d_hat = compiled.initial_state[STATE_LAYOUT.index("D_hat")]
    assert float(by_name["initial.D_hat"].start) == d_hat
    assert by_name["initial.D_hat"].variability == "fixed"
    assert by_name["Ts"].variability == "constant" and float(by_name["Ts"].start) == 1e-4
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert float(md.defaultExperiment.stepSize) == 1e-4
    assert {v.name for v in md.modelVariables if v.causality == "input"} == set(INPUTS)
    assert "law.Ts" not in by_name  # the sample period is the constant Ts


def test_unit_exponents():
    # independent: V = W/A = kg m^2 s^-3 A^-1; b = K_F K_u / M in m/(s^2 V)
    assert base_exponents("V") == {"kg": 1, "m": 2, "s": -3, "A": -1}
    assert base_exponents("m/(s^2 V)") == {"kg": -1, "m": -1, "s": 1, "A": 1}
    assert base_exponents("N s/m") == {"kg": 1, "s": -1}
    assert base_exponents("N^2/m^4") == {"kg": 2, "m": -2, "s": -4}
    assert base_exponents("1") == {}
    assert base_exponents("(m/s)^(1-alpha)/s") is None  # declared without a BaseUnit


def test_tunable_parameter_set_before_initialisation(controller_fmus, tmp_path):
    """Setting law.lam and law.l0 equals simulating with those packed values."""
    path, _, ctrl = controller_fmus("asmc")
    sc, _, ctx, _ = scenario_run("asmc")
    compiled = ctrl.compile(ctx)
    params = compiled.params.copy()
    params[LAYOUT.index("lam")] *= 1.5
    params[LAYOUT.index("l0")] = 20.0
    _, _, _, run = scenario_run("asmc", dataclasses.replace(compiled, params=params))
    slave = Slave(path, tmp_path, {"law.lam": params[LAYOUT.index("lam")], "law.l0": 20.0})
    try:
        out = drive(slave, run, ["command"], sc.Ts)
    finally:
        slave.close()
    np.testing.assert_allclose(out[:, 0], run["command"], rtol=1e-12, atol=0.0)


def test_step_size_and_fixed_parameters_are_checked(controller_fmus, tmp_path):
    path, run, _ = controller_fmus("pid")
    Ts = run.params["Ts"]
    slave = Slave(path, tmp_path)
    try:
        with pytest.raises(Exception, match=r"status 3 \(error\)"):
            slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.5 * Ts)
        with pytest.raises(Exception, match=r"status 3 \(error\)"):
            slave.set({"initial.integral": 1.0})  # fixed: not after initialisation
        with pytest.raises(Exception, match=r"status 3 \(error\)"):
            slave.set({"command": 1.0})  # an output
        # a step of 2 Ts is two samples with the inputs held
        slave.set({"measured_position": 1e-4, "reference": 2e-4})
        state = slave.fmu.getFMUstate()  # inputs included
        slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=2 * Ts)
        two = slave.get(["command"])[0]
        slave.fmu.setFMUstate(state)
        slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=Ts)
        slave.fmu.doStep(currentCommunicationPoint=Ts, communicationStepSize=Ts)
        assert slave.get(["command"])[0] == two != 0.0
        slave.fmu.freeFMUstate(state)
    finally:
        slave.close()


def test_sources_rebuild_with_the_documented_command(controller_fmus, cc, tmp_path):
    path, _, _ = controller_fmus("smc")
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
        archive.extractall(tmp_path)
    assert "binaries/linux64/smc.so" in names and "modelDescription.xml" in names
    sources = sorted((tmp_path / "sources").glob("*.c"))
    assert {p.name for p in sources} == {"smc.c", "smc_fmi2.c"}
    assert (tmp_path / "sources" / "fmi2Functions.h").is_file()
    cmd = [cc, *STRICT_FLAGS, "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-I.",
           *(p.name for p in sources), "-o", "rebuilt.so", "-lm"]  # fmt: skip
    subprocess.run(cmd, cwd=tmp_path / "sources", check=True, capture_output=True)
    for name in names:  # no machine paths in the artefacts
        if not name.endswith(".so"):
            text = (tmp_path / name).read_text()
            assert str(tmp_path) not in text and "/tmp/" not in text, name


def test_missing_fmpy_is_a_clear_error(monkeypatch, tmp_path):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda n, *a: None if n == "fmpy" else real(n, *a))  # fmt: skip
    with pytest.raises(FmuError, match="pip install fmpy"):
        controller_fmu("pid", out_dir=tmp_path)


# --- plant -----------------------------------------------------------------------------------


#: Direction-dependent levels and a constant offset (the parameters friction.F0 ...).
ASYMMETRIC = LuGre(Fc=1.0, Fs=1.5, sigma2=0.4, F0=0.3, Fc_neg=0.7, Fs_neg=1.1, sigma2_neg=0.8)


@pytest.mark.parametrize("friction", [LuGre(), ASYMMETRIC], ids=["lugre", "asymmetric-offset"])
def test_plant_fmu_reproduces_the_open_loop_simulation(cc, tmp_path, friction):
    Ts, axis = 1e-4, Axis()
    t = np.arange(N_SAMPLES) * Ts
    u = 11.0 * np.sin(2 * np.pi * 5.0 * t) + 0.5  # clipped at u_max = 10 V, reversals
    command = OpenLoopCommand(command=tuple(u))
    kwargs = dict(duration=N_SAMPLES * Ts, Ts=Ts, axis=axis, friction=friction)
    same = sg.simulate(command, integrator=Integrator(method="rk4"), **kwargs)
    fine = sg.simulate(command, integrator=Integrator(method="dp5", substeps=20), **kwargs)
    assert same.success and fine.success
    path = plant_fmu(tmp_path, axis=axis, friction=friction, Ts=Ts)
    assert validate_fmu(str(path)) == []
    outputs = ["position", "velocity", "z", "friction_force"]
    slave = Slave(path, tmp_path)
    names = ("friction.F0", "friction.Fc_neg", "friction.Fs_neg", "friction.sigma2_neg")
    # the packed layout's new entries are parameters (None resolved to the positive value)
    assert slave.get(names) == list(friction.to_array()[8:])
    x = np.empty((N_SAMPLES, len(outputs)))
    try:
        for k in range(N_SAMPLES):
            x[k] = slave.get(outputs)  # the state at t_k
            slave.set({"command": u[k]})
            slave.fmu.doStep(currentCommunicationPoint=k * Ts, communicationStepSize=Ts)
    finally:
        slave.close()
    assert np.max(np.abs(same["velocity"])) > 0.6  # the sub-step rule adds sub-steps (> 10)
    np.testing.assert_array_equal(same["command"], np.clip(u, -10.0, 10.0))
    for i, signal in enumerate(outputs):
        scale = np.max(np.abs(same[signal]))
        # the same scheme and sub-step rule: measured identical (0.0)
        assert np.max(np.abs(x[:, i] - same[signal])) <= 1e-12 * scale, signal
    # against a much finer Dormand-Prince 5 solution: the RK4 error (measured 5.3e-11, 1.1e-9)
    for i, tol in ((0, 1e-9), (1, 1e-7)):
        scale = np.max(np.abs(fine[outputs[i]]))
        assert np.max(np.abs(x[:, i] - fine[outputs[i]])) <= tol * scale, outputs[i]


# --- command line ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["fmu", "nonsense"], "CONTROLLER: 'nonsense' is not one of"),
        (["fmu", "pid", "--fmi", "4"], "--fmi = '4': must be 2 or 3"),
        (["fmu", "pid", "--fmi", "2.0"], "--fmi = '2.0': must be 2 or 3"),
        (["fmu", "pid", "--axis", "z"], "must be x or y"),
    ],
)
def test_cli_refuses_bad_input(tmp_path, args, message):
    out = tmp_path / "out"
    result = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 2
    assert message in " ".join(result.output.split())
    assert not out.exists()


def test_cli_builds_controller_and_plant_fmus(cc, tmp_path):
    runner = CliRunner()
    for name, file in (("asmc-integral", "asmc_integral.fmu"), ("plant", "servogantry_plant.fmu")):
        result = runner.invoke(app, ["fmu", name, "--out", str(tmp_path)])
        assert result.exit_code == 0, result.output
        assert validate_fmu(str(tmp_path / file)) == []
