"""One axis' inputs checked and its loop arrays allocated."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from servogantry.controllers.base import (
    CUSTOM_KIND,
    CompiledController,
    ControlContext,
    Controller,
    CustomController,
)
from servogantry.controllers.registry import KNOWN_KINDS
from servogantry.controllers.velocity import VELOCITY_STATE_SIZE
from servogantry.models.base import ParameterError
from servogantry.models.friction import FrictionModel, LuGre
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.models.plant import MAX_SUBSTEPS, METHODS, N_STATES
from servogantry.simulation.engine.checks import check_work
from servogantry.simulation.engine.integrator import (
    Integrator,
    minimum_substeps,
    sliding_substeps,
)
from servogantry.simulation.engine.records import friction_record
from servogantry.simulation.results import CORE_SIGNALS, SimulationResult, Status
from servogantry.simulation.trajectories import Trajectory

#: Right-hand-side evaluations per sub-step of each method (Dormand-Prince:
#: six stages, and a located reversal's extra step now and then).
_EVALUATIONS = {"rk4": 4, "dp5": 7}


@dataclass
class AxisRun:
    """Everything the compiled loop needs for one axis, allocated up front."""

    controller: Controller | CustomController | CompiledController | None
    compiled: CompiledController | None
    trajectory: Trajectory
    axis: Axis
    friction: FrictionModel
    sensor: Sensor
    disturbance: Disturbance
    integrator: Integrator
    nominal_axis: Axis
    nominal_friction: FrictionModel
    initial_state: tuple[float, float, float]
    times: np.ndarray
    ref: np.ndarray
    noise: np.ndarray
    log: np.ndarray
    signal_names: tuple[str, ...]
    x: np.ndarray
    cp: np.ndarray
    cs: np.ndarray
    vp: np.ndarray
    vstate: np.ndarray
    delay_buf: np.ndarray
    counters: np.ndarray
    substeps: int

    @property
    def kind(self) -> int:
        return self.compiled.kind if self.compiled else -1

    @property
    def method(self) -> int:
        """Compiled id of ``integrator.method``."""
        return METHODS[self.integrator.method]

    def plant_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.axis.to_array(), self.friction.to_array(), self.disturbance.to_array()

    def loop_args(self) -> tuple:
        """Arguments of :func:`_run_samples` from ``x`` to ``vstate``."""
        return (self.x, *self.plant_arrays(), self.ref, self.noise, self.sensor.resolution,
                self.delay_buf, self.kind, self.cp, self.cs, self.vp, self.vstate)  # fmt: skip

    def loop_args_custom(self) -> tuple:
        """Arguments of :func:`_run_samples_custom` from ``x`` to ``max_rate_step``."""
        return (self.x, *self.plant_arrays(), self.ref, self.noise, self.sensor.resolution,
                self.delay_buf, self.cp, self.cs, self.vp, self.vstate, self.method,
                self.substeps, self.integrator.max_rate_step)  # fmt: skip

    def params_record(self, duration, Ts, position_limit, metadata) -> dict:
        """The full parameter set of the run (JSON-ready)."""
        c = self.controller
        return {
            "Ts": Ts,
            "duration": duration,
            "axis": self.axis.model_dump(mode="json"),
            "friction": friction_record(self.friction),
            "sensor": self.sensor.model_dump(mode="json"),
            "disturbance": self.disturbance.model_dump(mode="json"),
            "integrator": self.integrator.model_dump(mode="json"),
            "trajectory": {"kind": self.trajectory.kind, **self.trajectory.model_dump(mode="json")},
            "initial_state": list(self.initial_state),
            "position_limit": position_limit,
            "nominal_axis": self.nominal_axis.model_dump(mode="json"),
            "nominal_friction": friction_record(self.nominal_friction),
            "controller": (
                {"name": c.name, **c.model_dump(mode="json")}
                if isinstance(c, Controller | CustomController)
                else {"name": self.compiled.name if self.compiled else "none"}
            ),
            "metadata": dict(metadata or {}),
        }

    def result(self, done: int, status: Status, wall: float, params: dict) -> SimulationResult:
        """The finished samples as a :class:`SimulationResult`."""
        n = self.times.size
        return SimulationResult(
            time=self.times[:done].copy(),
            signals=self.log[:done].copy() if done < n else self.log,
            signal_names=self.signal_names,
            status=status,
            params=params,
            stats={
                "rhs_evaluations": int(self.counters[0]),
                "wall_seconds": wall,
                "samples": done,
                "min_substeps": self.substeps,
            },
        )


def _check_time(what, n, ref, integrator, friction, disturbance, Ts, substeps) -> None:
    """Refuse a run whose sub-steps (the sticking mode's, or the sliding rate's at
    the reference's peak speed) or slope evaluations are beyond the limits."""
    speed = float(np.max(np.abs(ref[:, 1]))) if ref.ndim == 2 and ref.shape[0] else 0.0
    sliding = sliding_substeps(integrator, friction, Ts, speed if math.isfinite(speed) else 0.0)
    if not sliding <= MAX_SUBSTEPS:
        raise ParameterError(
            f"{what}: friction.sigma0 = {friction.to_array()[1]:.6g} at the reference's peak "
            f"speed {speed:.4g} m/s needs {sliding:.4g} sub-steps per sample, beyond the "
            f"limit of {MAX_SUBSTEPS}: check the units of sigma0, Fc and Fs"
        )
    check_work(
        what, samples=n, values=0, substeps=max(substeps, sliding),
        evaluations_per_substep=_EVALUATIONS[integrator.method],
        sines=int(disturbance.to_array()[0]),
        hint=f"integrator.substeps = {integrator.substeps} (at least {substeps} needed)",
    )  # fmt: skip


def prepare_axis(
    controller, trajectory: Trajectory, n: int, Ts: float, *, axis=None, friction=None,
    sensor=None, disturbance=None, integrator=None, nominal_axis=None, nominal_friction=None,
    initial_state=(0.0, 0.0, 0.0), reference: np.ndarray | None = None, with_log: bool = True,
) -> AxisRun:  # fmt: skip
    """Validate one axis' inputs and allocate its loop arrays (defaults of
    :func:`simulate`); ``reference`` (n, 3) overrides ``trajectory.sample``;
    ``with_log=False`` skips the (n, signals) log (the batch loop keeps none)."""
    axis = axis or Axis()
    friction = friction or LuGre()
    sensor = sensor or Sensor()
    disturbance = disturbance if disturbance is not None else Disturbance()
    integrator = integrator or Integrator()
    nominal_axis = nominal_axis or axis
    nominal_friction = nominal_friction or friction
    if len(initial_state) != N_STATES or not all(map(math.isfinite, initial_state)):
        raise ParameterError(f"simulate: initial_state = {initial_state!r}: 3 finite numbers")
    if isinstance(controller, Controller | CustomController):
        compiled = controller.compile(
            ControlContext(Ts=Ts, axis=nominal_axis, friction=nominal_friction)
        )
    elif isinstance(controller, CompiledController) or controller is None:
        compiled = controller
    else:
        raise ParameterError(f"simulate: controller must be a Controller, got {type(controller)}")
    if compiled is not None and compiled.kind not in KNOWN_KINDS | {CUSTOM_KIND}:
        raise ParameterError(f"simulate: controller {compiled.name!r} has no compiled kernel")
    signal_names = CORE_SIGNALS + (compiled.signal_names if compiled else ())
    substeps = minimum_substeps(integrator, axis, friction, Ts)
    what = f"simulate (duration {n * Ts:.6g} s at Ts = {Ts:.6g} s)"
    # the log, time, reference (3) and noise: refused before any is allocated
    check_work(what, samples=n, values=(len(signal_names) if with_log else 0) + 5)
    times = np.arange(n) * Ts
    ref = np.ascontiguousarray(trajectory.sample(times) if reference is None else reference)
    _check_time(what, n, ref, integrator, friction, disturbance, Ts, substeps)
    rng = np.random.default_rng(sensor.seed)
    noise = rng.normal(0.0, sensor.noise_rms, n) if sensor.noise_rms > 0 else np.zeros(n)
    return AxisRun(
        controller=controller,
        compiled=compiled,
        trajectory=trajectory,
        axis=axis,
        friction=friction,
        sensor=sensor,
        disturbance=disturbance,
        integrator=integrator,
        nominal_axis=nominal_axis,
        nominal_friction=nominal_friction,
        initial_state=tuple(initial_state),
        times=times,
        ref=ref,
        noise=noise,
        log=np.full((n if with_log else 0, len(signal_names)), np.nan),
        signal_names=signal_names,
        x=np.array(initial_state, dtype=np.float64),
        cp=compiled.params if compiled else np.zeros(1),
        cs=compiled.initial_state.copy() if compiled else np.zeros(1),
        vp=compiled.velocity_params if compiled else np.array([2.0, 0.0, Ts, 1.0]),
        vstate=np.zeros(VELOCITY_STATE_SIZE),
        delay_buf=np.zeros(sensor.delay_samples + 1),
        counters=np.zeros(1, dtype=np.int64),
        substeps=substeps,
    )
