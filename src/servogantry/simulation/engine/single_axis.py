"""The single-axis run: sample loops and :func:`simulate`."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numba as nb
import numpy as np

from servogantry.compiled import HOT, LOOP
from servogantry.controllers.base import CUSTOM_KIND, CompiledController, Controller
from servogantry.controllers.openloop import OpenLoopCommand
from servogantry.controllers.velocity import estimate_velocity
from servogantry.models.base import ParameterError
from servogantry.models.dynamics import Dynamics
from servogantry.models.friction import FrictionModel
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.models.plant import (
    DP5,
    N_STATES,
    WORK_ROWS,
    is_lugre_with_sines,
)
from servogantry.simulation.engine.arguments import check_arguments, check_params, describe
from servogantry.simulation.engine.axis_run import prepare_axis
from servogantry.simulation.engine.checks import check_command_limit, check_timing
from servogantry.simulation.engine.extended import (
    check_extended,
    extended_span,
    filters_record,
    is_extended,
)
from servogantry.simulation.engine.integrator import Integrator
from servogantry.simulation.engine.sample_steps import (
    N_CORE,
    advance,
    control_sample,
    log_state,
    lugre_dp5_sample,
    lugre_rk4_sample,
    sense_encoder,
)
from servogantry.simulation.results import SimulationResult, Status
from servogantry.simulation.trajectories import Hold, Sine, Trajectory

CLOSED_LOOP = 0
OPEN_LOOP_FORCE = 1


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


@nb.njit(**LOOP)
def _run_closed_dp5_lugre(
    k0, k1, Ts, x, ap, fp, dp, ref, noise, q, delay_buf, kind, cp, cs, vp, vstate,
    substeps, max_rate_step, position_limit, command_limit, log, counters,
):  # fmt: skip
    """:func:`_run_samples` in closed loop with Dormand-Prince 5, LuGre
    friction and a sine disturbance (the default run), the same numbers:
    the right-hand side without model branches, scalar state, the logged
    terms taken from the first stage (:func:`lugre_dp5_sample`). Compiled on
    its own, so a default run compiles neither RK4 nor the general plant."""
    for k in range(k0, k1):
        u, y, v_est, code = control_sample(k, Ts, x, ref[k], noise, q, delay_buf, kind, cp,
                                           cs, vp, vstate, log[k, N_CORE:], ap[4],
                                           command_limit)  # fmt: skip
        if code != 0:
            return k - k0, code
        code = lugre_dp5_sample(k, Ts, x, u, y, v_est, ap, fp, dp, ref, log, substeps,
                                max_rate_step, position_limit, counters)  # fmt: skip
        if code != 0:
            return k + 1 - k0, code
    return k1 - k0, 0


@nb.njit(**LOOP)
def _run_closed_rk4_lugre(
    k0, k1, Ts, x, ap, fp, dp, ref, noise, q, delay_buf, kind, cp, cs, vp, vstate,
    substeps, max_rate_step, position_limit, command_limit, log, counters,
):  # fmt: skip
    """:func:`_run_samples` in closed loop with RK4, LuGre friction and a
    sine disturbance, the same numbers; compiled on its own (neither
    Dormand-Prince nor the general plant nor the open loop)."""
    for k in range(k0, k1):
        u, y, v_est, code = control_sample(k, Ts, x, ref[k], noise, q, delay_buf, kind, cp,
                                           cs, vp, vstate, log[k, N_CORE:], ap[4],
                                           command_limit)  # fmt: skip
        if code != 0:
            return k - k0, code
        code = lugre_rk4_sample(k, Ts, x, u, y, v_est, ap, fp, dp, ref, log, substeps,
                                max_rate_step, position_limit, counters)  # fmt: skip
        if code != 0:
            return k + 1 - k0, code
    return k1 - k0, 0


def _closed_loop_kernel(method: int, fp: np.ndarray, dp: np.ndarray):
    """The specialised closed-loop sample loop for LuGre with sines, or None
    (then :func:`_run_samples`)."""
    if not is_lugre_with_sines.py_func(fp, dp):
        return None
    return _run_closed_dp5_lugre if method == DP5 else _run_closed_rk4_lugre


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


def kernels_cached(
    integrator: Integrator | None = None,
    friction: FrictionModel | None = None,
    disturbance: Disturbance | None = None,
) -> bool:
    """Whether the compiled sample loop of a closed-loop :func:`simulate` run
    of a built-in controller is ready without compiling: already compiled in
    this process or in numba's on-disk cache (defaults as in :func:`simulate`).

    Cheap (reads the cache's small index file, compiles nothing); for a
    "compiling kernels, first run only" message. False when unsure.
    """
    from servogantry.models.friction import LuGre
    from servogantry.models.plant import METHODS

    method = METHODS[(integrator or Integrator()).method]
    fp = (friction or LuGre()).to_array()
    dp = (disturbance if disturbance is not None else Disturbance()).to_array()
    return dispatcher_ready(_closed_loop_kernel(method, fp, dp) or _run_samples)


def dispatcher_ready(dispatcher) -> bool:
    """Whether a numba dispatcher runs without compiling: compiled in this process or
    listed in its on-disk cache's index (False when unsure)."""
    if dispatcher.signatures:
        return True
    try:
        return bool(dispatcher._cache._cache_file._load_index())  # numba internals: be defensive
    except Exception:  # any failure: not known to be cached
        return False


def _open_loop_force_table(open_loop_force, n: int, Ts: float) -> np.ndarray:
    try:
        t_in, f_in = (np.asarray(a, dtype=np.float64) for a in open_loop_force)
    except (TypeError, ValueError):
        raise ParameterError(
            "simulate: open_loop_force must be (t, F): two 1-D arrays of numbers (time [s], "
            f"force [N]), got {describe(open_loop_force)}"
        ) from None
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
    position_limit: float | None = None,
    command_limit: float | None = None,
    progress: Callable[[float], None] | None = None,
    metadata: dict | None = None,
    dynamics: Dynamics | dict | None = None,
    command_filters: Sequence = (),
    excitation: np.ndarray | None = None,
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
    axis, friction, sensor, disturbance : parameter sets, or mappings of their fields
        The true plant; defaults of docs/scenarios.md (``axis={"M": 1.2}`` is
        ``Axis(M=1.2)``; a friction mapping names its ``model``, default
        ``"lugre"``). The default disturbance is the scenario's (0.2 N at 1 Hz
        + 0.1 N at 5 Hz) in closed loop, but none in the open-loop modes
        (``open_loop_force``, an ``OpenLoopCommand`` controller): pass
        ``disturbance=`` to have one there.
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
    position_limit : float, optional
        The run stops with ``Status.POSITION_LIMIT`` beyond ``|x1|`` [m]
        (a safety stop, ``result.message`` says where and when). Default
        1 m in closed loop and no limit in the open-loop modes (an open-loop
        run is an experiment on the plant, not a loop to guard).
    command_limit : float, optional
        The run stops with ``Status.COMMAND_LIMIT`` when the controller asks
        for ``|u|`` beyond this [V] before clipping (default: no limit).
    progress : callable, optional
        Called with the finished fraction after each chunk.
    metadata : dict, optional
        Stored as ``result.params["metadata"]`` (e.g. the scenario name).
    dynamics : Dynamics or mapping, optional
        A two-mass stage, further modes, an actuator lag and delay
        (:mod:`servogantry.models.dynamics`); default: the rigid body.
    command_filters : sequence of Notch, LowPass or mappings ``{kind: ...}``
        Loop-shaping filters on the command before the clip
        (:mod:`servogantry.controllers.filters`); default none.
    excitation : array, shape (N,), optional
        Volts added to the command at each sample after the filters and before
        the clip (the plant-input signal of a frequency-response measurement).

    Returns
    -------
    SimulationResult
        Time, signals (``CORE_SIGNALS`` + controller signals), status, the
        full parameter set, seed and package version.
    """
    mode = CLOSED_LOOP if open_loop_force is None else OPEN_LOOP_FORCE
    if mode == CLOSED_LOOP and controller is None:
        raise ParameterError("simulate: give a controller, or open_loop_force for an open-loop run")
    args = check_arguments(
        "simulate", controller=controller, controller_required=mode == CLOSED_LOOP,
        trajectory=trajectory, axis=axis, friction=friction, sensor=sensor,
        disturbance=disturbance, integrator=integrator, nominal_axis=nominal_axis,
        nominal_friction=nominal_friction, initial_state=initial_state, metadata=metadata,
        progress=progress,
    )  # fmt: skip
    open_loop = mode == OPEN_LOOP_FORCE or isinstance(controller, OpenLoopCommand)
    if args["disturbance"] is None and open_loop:
        args["disturbance"] = Disturbance.none()
    if position_limit is None:
        n = check_timing(duration, Ts, 1.0)
        limit_x = math.inf if open_loop else 1.0
    else:
        n = check_timing(duration, Ts, position_limit)
        limit_x = float(position_limit)
    limit = check_command_limit(command_limit)
    dynamics = check_params("simulate", "dynamics", dynamics, Dynamics)
    if mode == OPEN_LOOP_FORCE and (command_filters or excitation is not None):
        raise ParameterError(
            "simulate: open_loop_force prescribes the force itself: command_filters and "
            "excitation act on a controller's command, give them with a controller instead"
        )
    extended = is_extended(dynamics, command_filters, excitation)
    if extended:
        dyn, ffp, ffs, exc = check_extended("simulate", dynamics, command_filters, excitation,
                                            n, Ts)  # fmt: skip
        dyn.check_axis(args["axis"] or Axis())
    force_table = (
        _open_loop_force_table(open_loop_force, n, Ts) if mode == OPEN_LOOP_FORCE else np.zeros(1)
    )
    run = prepare_axis(
        args["controller"], args["trajectory"] or (Sine() if mode == CLOSED_LOOP else Hold()),
        n, Ts, axis=args["axis"], friction=args["friction"], sensor=args["sensor"],
        disturbance=args["disturbance"], integrator=args["integrator"],
        nominal_axis=args["nominal_axis"], nominal_friction=args["nominal_friction"],
        initial_state=args["initial_state"],
    )  # fmt: skip
    if extended:
        run_span = extended_span(run, Ts, dyn, ffp, ffs, exc, mode,
                                 force_table if mode == OPEN_LOOP_FORCE else None, limit_x,
                                 limit)  # fmt: skip
    elif run.kind == CUSTOM_KIND:

        def run_span(k0, k1):
            return _run_samples_custom(
                run.compiled.kernel, k0, k1, Ts, *run.loop_args_custom(),
                limit_x, limit, run.log, run.counters,
            )  # fmt: skip

    elif mode == CLOSED_LOOP and (
        kernel := _closed_loop_kernel(run.method, *run.plant_arrays()[1:3])
    ):

        def run_span(k0, k1):
            return kernel(
                k0, k1, Ts, *run.loop_args(), run.substeps, run.integrator.max_rate_step,
                limit_x, limit, run.log, run.counters,
            )  # fmt: skip

    else:

        def run_span(k0, k1):
            return _run_samples(
                k0, k1, Ts, *run.loop_args(), mode, force_table, run.method, run.substeps,
                run.integrator.max_rate_step, limit_x, limit, run.log, run.counters,
            )  # fmt: skip

    done, status, wall = run_in_chunks(run_span, n, Ts, progress)
    record = run.params_record(duration, Ts, position_limit if open_loop else limit_x, metadata)
    record["command_limit"] = command_limit
    if mode == OPEN_LOOP_FORCE:
        record["controller"] = {"name": "open_loop_force"}
    if extended:
        record["dynamics"] = dyn.model_dump(mode="json")
        record["command_filters"] = filters_record(command_filters)
        record["excitation"] = exc.size > 0
    return run.result(done, status, wall, record)
