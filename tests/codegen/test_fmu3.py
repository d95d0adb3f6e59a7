"""FMI 3.0 co-simulation FMUs of the controllers and of the plant, checked with FMPy.

The same checks as the FMI 2 units (``test_fmu.py``), through FMPy's
``FMU3Slave``: the controller FMU on the ``measured_position`` and references
recorded in a ``servogantry.simulate`` run of the Python kernels (``sine``,
0.2 s = 2000 samples): set the inputs at t_k, ``fmi3DoStep(t_k, Ts)``, read
``command`` = u_k. Bound: ``rtol = 1e-12`` (float64); measured: identical, max
difference 0.0. The plant FMU 3 on the open-loop command of the FMI 2 test: the
same trace as the FMI 2 plant FMU (the same C: bit for bit) and as ``simulate``
with RK4 (``1e-12`` of the trace's maximum; measured 0.0).
"""

from __future__ import annotations

import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.model_description import read_build_description
from fmpy.validation import validate_fmu
from fmu_helpers import INPUTS, N_SAMPLES, REQUIRED, Slave, drive, fmu_cache, scenario_run
from typer.testing import CliRunner

import servogantry as sg
from servogantry.cli.main import app
from servogantry.codegen.build import STRICT_FLAGS
from servogantry.codegen.fmu import (
    FmuError,
    build_fmu,
    controller_fmu,
    plant_fmu,
    plant_model,
)
from servogantry.controllers import ControlContext
from servogantry.controllers.openloop import OpenLoopCommand
from servogantry.models.base import ParameterError
from servogantry.models.friction import LuGre
from servogantry.models.parameters import Axis
from servogantry.simulation.engine.integrator import Integrator

ERROR = r"status 3 \(error\)"


@pytest.fixture(scope="module")
def controller_fmus3(cc, tmp_path_factory):
    """``(fmu path, simulator run, controller)`` by name (FMI 3), built once."""
    return fmu_cache(tmp_path_factory, 3)


@pytest.mark.parametrize("name", REQUIRED)
def test_fmu3_is_valid_and_gives_the_python_commands(name, controller_fmus3, tmp_path):
    path, run, ctrl = controller_fmus3(name)
    assert validate_fmu(str(path)) == []  # FMPy: schema, names, structure, units
    md = read_model_description(str(path))
    assert md.fmiVersion == "3.0" and md.coSimulation is not None
    assert run.success and run.time.size == N_SAMPLES
    signals = list(ctrl.compile(ControlContext(Ts=run.params["Ts"])).signal_names)
    outputs = ["command", "velocity_estimate", *signals]
    slave = Slave(path, tmp_path)
    try:
        out = drive(slave, run, outputs, run.params["Ts"])
        # the independent variable is the last communication point
        assert slave.get(["time"])[0] == pytest.approx(N_SAMPLES * run.params["Ts"], rel=1e-12)
    finally:
        slave.close()
    # the bound (float64); measured: identical, max |du| = 0.0
    np.testing.assert_allclose(out[:, 0], run["command"], rtol=1e-12, atol=0.0)
    assert np.max(np.abs(run["command"])) > 0.1  # a real trace, not zeros
    for i, signal in enumerate(outputs[1:], start=1):
        np.testing.assert_allclose(out[:, i], run[signal], rtol=1e-12, atol=0.0, err_msg=signal)


def test_fmu3_variables_match_the_fmi2_unit(controller_fmus3, cc, tmp_path):
    """Same names, value references, causality, variability, start, unit, description."""
    path3, _, ctrl = controller_fmus3("asmc")
    _, _, ctx, _ = scenario_run("asmc")
    path2 = controller_fmu(ctrl, ctx, tmp_path, fmi=2)
    md2, md3 = read_model_description(str(path2)), read_model_description(str(path3))

    def table(md):
        return [(v.name, v.valueReference, v.causality, v.variability, v.start, v.unit,
                 v.description) for v in md.modelVariables]  # fmt: skip

    assert [v.type for v in md3.modelVariables] == ["Float64"] * len(md3.modelVariables)
    time = md3.modelVariables[-1]
    assert (time.name, time.causality, time.unit) == ("time", "independent", "s")
    assert table(md3)[:-1] == table(md2)
    units = {u.name for u in md3.unitDefinitions}
    assert all(v.unit in units for v in md3.modelVariables)
    assert {u.variable.name for u in md3.outputs} == {
        v.name for v in md3.modelVariables if v.causality == "output"}  # fmt: skip
    assert all(u.dependencies == [] for u in md3.outputs)  # no direct feed-through
    assert md3.coSimulation.canHandleVariableCommunicationStepSize is False
    assert float(md3.coSimulation.fixedInternalStepSize) == 1e-4


def test_simulate_fmu3_holds_u_k_over_the_next_step(controller_fmus3):
    """FMPy's own master: inputs at t_k, the output after fmi3DoStep(t_k, Ts) is u_k."""
    path, run, _ = controller_fmus3("pid")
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


def test_fmu3_step_size_fixed_parameters_and_state(controller_fmus3, tmp_path):
    path, run, _ = controller_fmus3("pid")
    Ts = run.params["Ts"]
    slave = Slave(path, tmp_path)
    try:
        with pytest.raises(Exception, match=ERROR):
            slave.step(0.0, 1.5 * Ts)
        with pytest.raises(Exception, match=ERROR):
            slave.set({"initial.integral": 1.0})  # fixed: not after initialisation
        with pytest.raises(Exception, match=ERROR):
            slave.set({"command": 1.0})  # an output
        with pytest.raises(Exception, match=ERROR):
            slave.set({"time": 1.0})  # the independent variable
        with pytest.raises(Exception, match=ERROR):
            slave.fmu.enterEventMode()  # hasEventMode = false
        slave.set({"law.Kp": 2.0e5})  # tunable: allowed in step mode
        # a step of 2 Ts is two samples with the inputs held
        slave.set({"measured_position": 1e-4, "reference": 2e-4})
        state = slave.fmu.getFMUState()  # inputs included
        slave.step(0.0, 2 * Ts)
        two = slave.get(["command"])[0]
        slave.fmu.setFMUState(state)
        slave.step(0.0, Ts)
        slave.step(Ts, Ts)
        assert slave.get(["command"])[0] == two != 0.0
        slave.fmu.freeFMUState(state)
    finally:
        slave.close()


def test_fmu3_archive_and_sources_rebuild(controller_fmus3, cc, tmp_path):
    path, _, _ = controller_fmus3("smc")
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
        archive.extractall(tmp_path)
    assert "binaries/x86_64-linux/smc.so" in names and "modelDescription.xml" in names
    assert "sources/buildDescription.xml" in names
    sources = sorted((tmp_path / "sources").glob("*.c"))
    assert {p.name for p in sources} == {"smc.c", "smc_fmi3.c"}
    for header in ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"):
        assert (tmp_path / "sources" / header).is_file()
    assert not any("fmi2" in n for n in names)
    build = read_build_description(str(path))  # schema-validated
    assert build[0].sourceFileSets[0].sourceFiles == ["smc_fmi3.c", "smc.c"]
    cmd = [cc, *STRICT_FLAGS, "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-I.",
           *(p.name for p in sources), "-o", "rebuilt.so", "-lm"]  # fmt: skip
    subprocess.run(cmd, cwd=tmp_path / "sources", check=True, capture_output=True)
    for name in names:  # no machine paths in the artefacts
        if not name.endswith(".so"):
            text = (tmp_path / name).read_text()
            assert str(tmp_path) not in text and "/tmp/" not in text, name


def test_fmi_version_is_checked(tmp_path):
    for bad in (4, "4", 1, "2.5", "three", None):
        with pytest.raises(ParameterError, match="must be 2 or 3"):
            controller_fmu("pid", out_dir=tmp_path, fmi=bad)
    with pytest.raises(FmuError, match="must be 2 or 3"):
        build_fmu(plant_model(), tmp_path, fmi=4)
    assert not list(tmp_path.iterdir())


# --- plant -----------------------------------------------------------------------------------


def test_plant_fmu3_equals_fmi2_and_the_open_loop_simulation(cc, tmp_path):
    Ts, axis, friction = 1e-4, Axis(), LuGre()
    t = np.arange(N_SAMPLES) * Ts
    u = 11.0 * np.sin(2 * np.pi * 5.0 * t) + 0.5  # clipped at u_max = 10 V, reversals
    command = OpenLoopCommand(command=tuple(u))
    kwargs = dict(duration=N_SAMPLES * Ts, Ts=Ts, axis=axis, friction=friction)
    same = sg.simulate(command, integrator=Integrator(method="rk4"), **kwargs)
    assert same.success
    outputs = ["position", "velocity", "z", "friction_force"]
    traces = {}
    for fmi in (2, 3):
        path = plant_fmu(tmp_path / f"fmi{fmi}", axis=axis, friction=friction, Ts=Ts, fmi=fmi)
        assert validate_fmu(str(path)) == []
        slave = Slave(path, tmp_path / f"fmi{fmi}")
        x = np.empty((N_SAMPLES, len(outputs)))
        try:
            for k in range(N_SAMPLES):
                x[k] = slave.get(outputs)  # the state at t_k
                slave.set({"command": u[k]})
                slave.step(k * Ts, Ts)
        finally:
            slave.close()
        traces[fmi] = x
    assert read_model_description(str(path)).fmiVersion == "3.0"
    assert np.max(np.abs(same["velocity"])) > 0.6  # the sub-step rule adds sub-steps (> 10)
    np.testing.assert_array_equal(traces[3], traces[2])  # the same C: bit for bit
    for i, signal in enumerate(outputs):
        scale = np.max(np.abs(same[signal]))
        assert scale > 0.0, signal
        # the same scheme and sub-step rule: measured identical (0.0)
        assert np.max(np.abs(traces[3][:, i] - same[signal])) <= 1e-12 * scale, signal


# --- command line ----------------------------------------------------------------------------


@pytest.mark.parametrize("value", ["4", "1", "3.0", "x"])
def test_cli_refuses_other_fmi_versions(tmp_path, value):
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["fmu", "pid", "--fmi", value, "--out", str(out)])
    assert result.exit_code == 2
    assert f"--fmi = '{value}': must be 2 or 3" in " ".join(result.output.split())
    assert not out.exists()


def test_cli_builds_fmi3_controller_and_plant_fmus(cc, tmp_path):
    runner = CliRunner()
    for name, file in (("asmc-integral", "asmc_integral.fmu"), ("plant", "servogantry_plant.fmu")):
        result = runner.invoke(app, ["fmu", name, "--out", str(tmp_path), "--fmi", "3"])
        assert result.exit_code == 0, result.output
        assert "FMI 3.0 co-simulation" in result.output
        assert validate_fmu(str(tmp_path / file)) == []
        assert read_model_description(str(tmp_path / file)).fmiVersion == "3.0"
