"""The sampled-data engine: sensor -> velocity estimate -> controller -> ZOH -> plant.

At each sample ``t_k = k Ts`` the compiled loop

1. logs the true state and the reference,
2. samples the encoder (noise, quantisation, whole-sample delay),
3. estimates velocity and calls the controller kernel,
4. clips the command at ``u_max`` (the amplifier) and holds it,
5. integrates the plant over ``[t_k, t_k + Ts]`` (RK4, sub-stepped).

In open-loop force mode a prescribed force, sampled at the instants
``k Ts``, replaces steps 3-4 and is linear between them. The loop
allocates nothing per sample; Python sets up, runs it in chunks (for
progress) and collects the result.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numba as nb
import numpy as np
from pydantic import Field

from servogantry.compiled import HOT, INLINE
from servogantry.controllers.base import (
    CUSTOM_KIND,
    CompiledController,
    ControlContext,
    Controller,
    CustomController,
)
from servogantry.controllers.kernels import KNOWN_KINDS, controller_step
from servogantry.controllers.velocity import VELOCITY_STATE_SIZE, estimate_velocity
from servogantry.models.base import ParameterError, Params
from servogantry.models.friction import (
    FRICTION_MODELS,
    FrictionModel,
    LuGre,
    friction_force,
    friction_state_rate,
)
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.models.plant import (
    METHODS,
    N_STATES,
    WORK_ROWS,
    disturbance_force,
    plant_step,
)
from servogantry.simulation.results import CORE_SIGNALS, SimulationResult, Status
from servogantry.simulation.trajectories import Hold, Sine, Trajectory

N_CORE = len(CORE_SIGNALS)
CLOSED_LOOP = 0
OPEN_LOOP_FORCE = 1


class Integrator(Params):
    """Plant integration between control samples.

    Parameters
    ----------
    method : {"rk4", "dp5"}
        ``"rk4"`` (default): classic RK4, ``substeps`` equal sub-steps per
        period (the reference loop's scheme). ``"dp5"``: Dormand-Prince 5
        with located velocity reversals; one step per period
        (``substeps=1``) is already more accurate than RK4 with 10, at a
        fraction of the right-hand-side evaluations (benchmarks/README.md).
    substeps : int
        Sub-steps per control period (minimum); >= 1. Default 10. More
        are taken when the sticking bristle mode ``sqrt(beta0/M)`` or its
        damping rate times the sub-step would exceed ``max_rate_step``.
    max_rate_step : float
        Extra sub-steps are taken whenever the LuGre rate
        ``sigma0 |x2| / g(x2)`` times the sub-step would exceed this bound
        (keeps RK4 stable and accurate at speed); 0 disables. Default 0.5.
    """

    method: Literal["rk4", "dp5"] = Field("rk4", description="plant integration scheme")
    substeps: int = Field(10, ge=1, le=100_000, description="sub-steps per sample (minimum)")
    max_rate_step: float = Field(0.5, ge=0, le=2.5, description="bound on rate * h")


@nb.njit(**INLINE)
def sense_encoder(k, x, noise, q, delay_buf):
    """Encoder sample at ``t_k``: noise, quantisation, whole-sample delay."""
    nbuf = delay_buf.shape[0]
    yraw = x[0] + noise[k]
    ym = q * math.floor(yraw / q + 0.5) if q > 0.0 else yraw
    if k == 0:
        for i in range(nbuf):
            delay_buf[i] = ym
    delay_buf[k % nbuf] = ym
    return delay_buf[(k + 1) % nbuf]


@nb.njit(**INLINE)
def log_state(k, Ts, x, u, y, v_est, fp, dp, ref, log):
    """Write row ``k`` of ``log`` (layout ``CORE_SIGNALS``) at ``t_k``."""
    t = k * Ts
    zdot = friction_state_rate(x[1], x[2], fp)
    row = log[k]
    row[0] = ref[k, 0]
    row[1] = ref[k, 1]
    row[2] = ref[k, 2]
    row[3] = x[0]
    row[4] = x[1]
    row[5] = x[2]
    row[6] = friction_force(x[1], x[2], zdot, fp)
    row[7] = disturbance_force(t, x[0], dp)
    row[8] = u
    row[9] = y
    row[10] = v_est
    row[11] = x[0] - ref[k, 0]


@nb.njit(**INLINE)
def state_status(x, position_limit):
    """``Status`` code of a plant state after a step (0: fine)."""
    if not (math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])):
        return 1
    if abs(x[0]) > position_limit:
        return 2
    return 0


@nb.njit(**INLINE)
def control_sample(k, Ts, x, ref_k, noise, q, delay_buf, kind, cp, cs, vp, vstate, sig, u_max,
                   command_limit):  # fmt: skip
    """Steps 2-4 at ``t_k``: encoder, velocity estimate, controller, clipping.

    Returns ``(u, y, v_est, status code)``: code 3 for a non-finite command,
    4 for ``|u| > command_limit`` before clipping (0: fine).
    """
    y = sense_encoder(k, x, noise, q, delay_buf)
    v_est = estimate_velocity(vp, vstate, y, x[1])
    u = controller_step(kind, cp, cs, y, v_est, k * Ts, ref_k, sig)
    if not math.isfinite(u):
        return u, y, v_est, 3
    if abs(u) > command_limit:
        return u, y, v_est, 4
    return min(max(u, -u_max), u_max), y, v_est, 0


@nb.njit(**INLINE)
def advance(k, Ts, x, f0, f1, ap, fp, dp, method, substeps, max_rate_step, position_limit,
            counters, work):  # fmt: skip
    """Step 5: integrate the plant over ``[t_k, t_k + Ts]``; returns a ``Status`` code."""
    counters[0] += plant_step(method, k * Ts, Ts, x, f0, f1, ap, fp, dp, substeps,
                              max_rate_step, work)  # fmt: skip
    return state_status(x, position_limit)


@nb.njit(**HOT)
def _run_samples(
    k0, k1, Ts, x, ap, fp, dp, ref, noise, q, delay_buf, kind, cp, cs, vp, vstate,
    mode, force_table, method, substeps, max_rate_step, position_limit, command_limit, log,
    counters,
):  # fmt: skip
    """Run samples ``k0 <= k < k1`` of a built-in controller (or open-loop
    force); returns (samples done, status code)."""
    work = np.empty((WORK_ROWS, N_STATES))
    for k in range(k0, k1):
        if mode == CLOSED_LOOP:
            u, y, v_est, code = control_sample(k, Ts, x, ref[k], noise, q, delay_buf, kind, cp,
                                               cs, vp, vstate, log[k, N_CORE:], ap[4],
                                               command_limit)  # fmt: skip
            if code != 0:
                return k - k0, code
            f0 = ap[3] * u
            f1 = f0
        else:
            y = sense_encoder(k, x, noise, q, delay_buf)
            v_est = estimate_velocity(vp, vstate, y, x[1])
            f0 = force_table[k]
            f1 = force_table[k + 1]
            u = f0 / ap[3]
        log_state(k, Ts, x, u, y, v_est, fp, dp, ref, log)
        code = advance(k, Ts, x, f0, f1, ap, fp, dp, method, substeps, max_rate_step,
                       position_limit, counters, work)  # fmt: skip
        if code != 0:
            return k + 1 - k0, code
    return k1 - k0, 0


@nb.njit
def _run_samples_custom(
    step, k0, k1, Ts, x, ap, fp, dp, ref, noise, q, delay_buf, cp, cs, vp, vstate,
    method, substeps, max_rate_step, position_limit, command_limit, log, counters,
):  # fmt: skip
    """:func:`_run_samples` for a user kernel ``step`` (a first-class numba
    function: compiled per process, not cached)."""
    work = np.empty((WORK_ROWS, N_STATES))
    for k in range(k0, k1):
        y = sense_encoder(k, x, noise, q, delay_buf)
        v_est = estimate_velocity(vp, vstate, y, x[1])
        u = step(cp, cs, y, v_est, k * Ts, ref[k], log[k, N_CORE:])
        if not math.isfinite(u):
            return k - k0, 3
        if abs(u) > command_limit:
            return k - k0, 4
        u = min(max(u, -ap[4]), ap[4])
        log_state(k, Ts, x, u, y, v_est, fp, dp, ref, log)
        code = advance(k, Ts, x, ap[3] * u, ap[3] * u, ap, fp, dp, method, substeps,
                       max_rate_step, position_limit, counters, work)  # fmt: skip
        if code != 0:
            return k + 1 - k0, code
    return k1 - k0, 0


def friction_record(friction: FrictionModel) -> dict:
    """``{"model": name, **fields}`` with the name of ``FRICTION_MODELS``."""
    name = next(k for k, cls in FRICTION_MODELS.items() if type(friction) is cls)
    return {"model": name, **friction.model_dump(mode="json")}


def rebuild_simulation(params: dict) -> dict:
    """Keyword arguments of :func:`simulate` from a stored ``result.params``.

    Parameters
    ----------
    params : dict
        ``SimulationResult.params`` (also as read back from Parquet or CSV).

    Returns
    -------
    dict
        ``simulate(**rebuild_simulation(result.params))`` repeats the run exactly.
    """
    from servogantry.controllers import CONTROLLERS, OpenLoopCommand
    from servogantry.simulation.trajectories import TRAJECTORIES

    def tagged(record: dict, key: str, registry: dict):
        fields = {k: v for k, v in record.items() if k != key}
        return registry[record[key]](**fields)

    controller = params["controller"]
    if controller["name"] == "open_loop_force":
        raise ParameterError(
            "rebuild_simulation: an open-loop force run does not store its force table; "
            "pass open_loop_force=(t, F) again (the applied force is the 'command' signal "
            "times K_F K_u)"
        )
    registry = {**CONTROLLERS, OpenLoopCommand.name: OpenLoopCommand}
    return {
        "controller": tagged(controller, "name", registry),
        "trajectory": tagged(params["trajectory"], "kind", TRAJECTORIES),
        "duration": params["duration"],
        "Ts": params["Ts"],
        "axis": Axis(**params["axis"]),
        "friction": tagged(params["friction"], "model", FRICTION_MODELS),
        "sensor": Sensor(**params["sensor"]),
        "disturbance": Disturbance(**params["disturbance"]),
        "integrator": Integrator(**params["integrator"]),
        "nominal_axis": Axis(**params["nominal_axis"]),
        "nominal_friction": tagged(params["nominal_friction"], "model", FRICTION_MODELS),
        "initial_state": tuple(params["initial_state"]),
        "position_limit": params["position_limit"],
        "command_limit": params.get("command_limit"),
        "metadata": params.get("metadata", {}),
    }


def minimum_substeps(integrator: Integrator, axis: Axis, friction, Ts: float) -> int:
    """At least ``integrator.substeps``; more when the sticking bristle mode
    (``sqrt(beta0/M)``, damping ``(beta1 + sigma2 + C)/M``) times the
    sub-step exceeds ``max_rate_step`` (the sliding rate is handled per sample)."""
    if not friction.is_dynamic or integrator.max_rate_step == 0.0:
        return integrator.substeps
    p = friction.to_array()
    beta0, beta1, sigma2 = p[2], p[3], p[7]
    rate = max(math.sqrt(beta0 / axis.M), (beta1 + sigma2 + axis.C) / axis.M)
    return max(integrator.substeps, math.ceil(rate * Ts / integrator.max_rate_step))


def _open_loop_force_table(open_loop_force, n: int, Ts: float) -> np.ndarray:
    t_in, f_in = (np.asarray(a, dtype=np.float64) for a in open_loop_force)
    if t_in.ndim != 1 or t_in.shape != f_in.shape or t_in.size < 2:
        raise ParameterError(
            "open_loop_force = (t, F): two 1-D arrays of equal length >= 2 expected, "
            f"got shapes {t_in.shape} and {f_in.shape}"
        )
    if not (np.all(np.isfinite(t_in)) and np.all(np.isfinite(f_in))):
        raise ParameterError("open_loop_force: t and F must be finite (no NaN or inf)")
    if not np.all(np.diff(t_in) > 0):
        raise ParameterError("open_loop_force: t must be strictly increasing")
    grid = np.arange(n + 1) * Ts
    return np.interp(grid, t_in, f_in)


def check_timing(duration: float, Ts: float, position_limit: float) -> int:
    """Validate the run's timing; returns the number of samples ``N``."""
    for name, value in (("duration", duration), ("Ts", Ts), ("position_limit", position_limit)):
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if not (number and math.isfinite(value) and value > 0):
            raise ParameterError(f"simulate: {name} = {value!r}: must be a finite number > 0")
    n = int(round(duration / Ts))
    if n < 1:
        raise ParameterError(f"simulate: duration = {duration!r} is shorter than one period Ts")
    if abs(n * Ts - duration) > 1e-9 * duration:
        raise ParameterError(
            f"simulate: duration = {duration!r} must be a whole number of periods Ts = {Ts!r}"
        )
    return n


def run_in_chunks(
    run_span: Callable[[int, int], tuple[int, int]],
    n: int,
    Ts: float,
    progress: Callable[[float], None] | None,
) -> tuple[int, Status, float]:
    """Run samples ``0..n-1`` through ``run_span(k0, k1) -> (ran, status code)``:
    in one call, or in 1-s chunks reporting ``progress`` after each; stops at
    the first non-OK status. Returns (samples done, status, wall seconds)."""
    chunk = n if progress is None else max(1, int(round(1.0 / Ts)))
    done, status = 0, Status.OK
    start = time.perf_counter()
    while done < n and status == Status.OK:
        ran, code = run_span(done, min(n, done + chunk))
        done += ran
        status = Status(code)
        if progress is not None:
            progress(done / n)
    return done, status, time.perf_counter() - start


def check_command_limit(command_limit: float | None) -> float:
    """``command_limit`` [V] as the compiled loop's bound (``inf``: none)."""
    if command_limit is None:
        return math.inf
    number = isinstance(command_limit, int | float) and not isinstance(command_limit, bool)
    if not (number and command_limit > 0 and not math.isnan(command_limit)):
        raise ParameterError(f"simulate: command_limit = {command_limit!r}: must be a number > 0 V")
    return float(command_limit)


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
    times = np.arange(n) * Ts
    ref = np.ascontiguousarray(trajectory.sample(times) if reference is None else reference)
    rng = np.random.default_rng(sensor.seed)
    noise = rng.normal(0.0, sensor.noise_rms, n) if sensor.noise_rms > 0 else np.zeros(n)
    signal_names = CORE_SIGNALS + (compiled.signal_names if compiled else ())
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
        substeps=minimum_substeps(integrator, axis, friction, Ts),
    )


def simulate(
    controller: Controller | CompiledController | None = None,
    *,
    trajectory: Trajectory | None = None,
    duration: float = 10.0,
    Ts: float = 1e-4,
    axis: Axis | None = None,
    friction: FrictionModel | None = None,
    sensor: Sensor | None = None,
    disturbance: Disturbance | None = None,
    integrator: Integrator | None = None,
    nominal_axis: Axis | None = None,
    nominal_friction: FrictionModel | None = None,
    open_loop_force: tuple[np.ndarray, np.ndarray] | None = None,
    initial_state: tuple[float, float, float] = (0.0, 0.0, 0.0),
    position_limit: float = 1.0,
    command_limit: float | None = None,
    progress: Callable[[float], None] | None = None,
    metadata: dict | None = None,
) -> SimulationResult:
    """Run one single-axis simulation.

    Parameters
    ----------
    controller : Controller, CustomController or CompiledController, optional
        The control law. Required unless ``open_loop_force`` is given.
    trajectory : Trajectory
        Reference; default ``Sine()`` (1 mm, 0.5 Hz), or ``Hold()`` in open loop.
    duration : float
        Simulated time [s]; > 0. ``N = round(duration / Ts)`` samples.
    Ts : float
        Control period [s]; default 1e-4 (10 kHz).
    axis, friction, sensor, disturbance : parameter sets
        The true plant; defaults of design/scenarios.md.
    integrator : Integrator
        RK4 sub-stepping options.
    nominal_axis, nominal_friction : optional
        The controller's model of the plant (default: the true one).
    open_loop_force : (t, F) arrays, optional
        Prescribed actuator force [N]: sampled at the instants ``k Ts``
        (``numpy.interp``; finer detail is not seen) and linear between
        them; bypasses the controller and the saturation.
    initial_state : (x1, x2, z)
        Initial position [m], velocity [m/s], bristle deflection [m].
    position_limit : float
        The run stops with ``Status.POSITION_LIMIT`` beyond ``|x1|`` [m].
    command_limit : float, optional
        The run stops with ``Status.COMMAND_LIMIT`` when the controller asks
        for ``|u|`` beyond this [V] before clipping (default: no limit).
    progress : callable, optional
        Called with the finished fraction after each chunk.
    metadata : dict, optional
        Stored as ``result.params["metadata"]`` (e.g. the scenario name).

    Returns
    -------
    SimulationResult
        Time, signals (``CORE_SIGNALS`` + controller signals), status, the
        full parameter set, seed and package version.
    """
    mode = CLOSED_LOOP if open_loop_force is None else OPEN_LOOP_FORCE
    if mode == CLOSED_LOOP and controller is None:
        raise ParameterError("simulate: give a controller, or open_loop_force for an open-loop run")
    n = check_timing(duration, Ts, position_limit)
    limit = check_command_limit(command_limit)
    run = prepare_axis(
        controller, trajectory or (Sine() if mode == CLOSED_LOOP else Hold()), n, Ts,
        axis=axis, friction=friction, sensor=sensor, disturbance=disturbance,
        integrator=integrator, nominal_axis=nominal_axis, nominal_friction=nominal_friction,
        initial_state=initial_state,
    )  # fmt: skip
    force_table = (
        _open_loop_force_table(open_loop_force, n, Ts) if mode == OPEN_LOOP_FORCE else np.zeros(1)
    )
    if run.kind == CUSTOM_KIND:

        def run_span(k0, k1):
            return _run_samples_custom(
                run.compiled.kernel, k0, k1, Ts, *run.loop_args_custom(),
                position_limit, limit, run.log, run.counters,
            )  # fmt: skip

    else:

        def run_span(k0, k1):
            return _run_samples(
                k0, k1, Ts, *run.loop_args(), mode, force_table, run.method, run.substeps,
                run.integrator.max_rate_step, position_limit, limit, run.log, run.counters,
            )  # fmt: skip

    done, status, wall = run_in_chunks(run_span, n, Ts, progress)
    record = run.params_record(duration, Ts, position_limit, metadata)
    record["command_limit"] = command_limit
    if mode == OPEN_LOOP_FORCE:
        record["controller"] = {"name": "open_loop_force"}
    return run.result(done, status, wall, record)
