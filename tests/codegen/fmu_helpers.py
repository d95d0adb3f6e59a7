"""What the FMI 2 and FMI 3 FMU tests share: the recorded run the controller FMUs replay, a
cache of built FMUs, and an FMPy slave with names for value references (either version)."""

from __future__ import annotations

import shutil

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

import servogantry as sg
from servogantry.codegen.fmu import CONTROLLER_INPUTS, controller_fmu
from servogantry.controllers import ControlContext
from servogantry.simulation.scenario import load_scenario

REQUIRED = ("pid", "smc", "asmc", "asmc-integral", "cascade")
N_SAMPLES = 2000
INPUTS = tuple(name for name, _, _ in CONTROLLER_INPUTS)


def scenario_run(name: str, controller=None):
    """``(scenario, controller, context, run)``: ``sine``'s ``name`` (or ``controller``)
    simulated for :data:`N_SAMPLES` samples."""
    sc = load_scenario("sine")
    ctrl = controller if controller is not None else sc.controller(name)
    kwargs = sc.simulate_kwargs()
    kwargs["duration"] = N_SAMPLES * sc.Ts
    ctx = ControlContext(Ts=sc.Ts, axis=sc.nominal_axis or sc.axis,
                         friction=sc.nominal_friction or sc.friction)  # fmt: skip
    return sc, ctrl, ctx, sg.simulate(ctrl, **kwargs)


def fmu_cache(tmp_path_factory, fmi: int):
    """``get(name) -> (fmu path, simulator run, controller)``, each FMU built once."""
    cache = {}

    def get(name):
        if name not in cache:
            _, ctrl, ctx, run = scenario_run(name)
            folder = tmp_path_factory.mktemp(f"fmu{fmi}-{name}")
            cache[name] = (controller_fmu(ctrl, ctx, folder, fmi=fmi), run, ctrl)
        return cache[name]

    return get


class Slave:
    """An instantiated, initialised FMU (FMPy ``FMU3Slave`` or ``FMU2Slave``), names for refs."""

    def __init__(self, path, tmp_path, start: dict | None = None):
        self.md = read_model_description(str(path))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.folder = extract(str(path), unzipdir=str(tmp_path / f"unzipped-{path.stem}"))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=self.folder,
                       modelIdentifier=self.md.coSimulation.modelIdentifier,
                       instanceName="test")  # fmt: skip
        self.fmu.instantiate()
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        for name, value in (start or {}).items():
            self.set({name: value})
        self.fmu.exitInitializationMode()

    def set(self, values: dict) -> None:
        setter = self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal
        setter([self.vr[n] for n in values], list(map(float, values.values())))

    def get(self, names) -> list[float]:
        getter = self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal
        return getter([self.vr[n] for n in names])

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.folder, ignore_errors=True)


def drive(slave: Slave, run, outputs, Ts: float) -> np.ndarray:
    """Commands and outputs after each doStep on the run's recorded inputs."""
    x = np.column_stack([run[n] for n in INPUTS])
    out = np.empty((x.shape[0], len(outputs)))
    for k in range(x.shape[0]):
        slave.set(dict(zip(INPUTS, x[k], strict=True)))
        slave.step(k * Ts, Ts)
        out[k] = slave.get(outputs)
    return out
