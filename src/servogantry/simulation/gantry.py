"""The two-axis X-Y gantry: two VCM axes in one compiled sampled-data loop.

Each axis has its own plant (eqs. (1)-(6)), friction model, disturbance,
encoder and controller; both are sampled and commanded at the same instants.
The coupling the paper folds into ``d`` can be made explicit: a force on X
of ``-c_xy`` times the Y acceleration and on Y of ``-c_yx`` times the X
acceleration,

    M_x x'' + c_xy y'' = F_x - C_x x' - K_x x - F_f,x + d_x
    M_y y'' + c_yx x'' = F_y - C_y y' - K_y y - F_f,y + d_y,

solved for both accelerations in every right-hand-side evaluation. With no
coupling (the default) each axis is integrated on its own, exactly as
:func:`servogantry.simulate` does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba as nb
import numpy as np
from pydantic import Field

from servogantry.compiled import announce_compilation
from servogantry.controllers.base import CUSTOM_KIND, Controller
from servogantry.controllers.registry import controller_step
from servogantry.controllers.velocity import estimate_velocity
from servogantry.models.base import ParameterError, Params
from servogantry.models.friction import FrictionModel
from servogantry.models.parameters import Axis, Disturbance, Sensor, y_axis
from servogantry.models.plant import (
    METHODS,
    N_STATES,
    WORK_ROWS,
    plant_rhs,
    plant_step,
    substep_count,
)
from servogantry.simulation.engine import (
    N_CORE,
    Integrator,
    check_timing,
    check_work,
    log_state,
    prepare_axis,
    run_in_chunks,
    sense_encoder,
    state_status,
)
from servogantry.simulation.engine.arguments import (
    check_callable,
    check_controller,
    check_friction,
    check_optional,
    check_params,
    check_state,
    check_trajectory,
    describe,
)
from servogantry.simulation.paths.base import Trajectory2D
from servogantry.simulation.results import SimulationResult, Status

announce_compilation()  # a first compilation of this module's kernels says so

if TYPE_CHECKING:
    import pandas as pd  # on first use: 0.3 s to import

#: float64 values per sample a gantry run holds at once (both axes' logs, references
#: and noise, the path's samples; an upper bound for :func:`check_work`).
GANTRY_VALUES = 60


class Coupling(Params):
    """Inertial cross-coupling between the axes (both 0 by default).

    Parameters
    ----------
    xy : float
        ``c_xy`` [kg]: force on X per unit Y acceleration.
    yx : float
        ``c_yx`` [kg]: force on Y per unit X acceleration.
    """

    xy: float = Field(0.0, description="force on X per Y acceleration [kg]")
    yx: float = Field(0.0, description="force on Y per X acceleration [kg]")

    @property
    def active(self) -> bool:
        return self.xy != 0.0 or self.yx != 0.0


@nb.njit(cache=True)
def _coupled_rhs(t, xx, xy, fx, fy, apx, fpx, dpx, apy, fpy, dpy, cxy, cyx, dxx, dxy):
    """Both axes' right-hand sides with the coupled accelerations solved."""
    plant_rhs(t, xx, fx, apx, fpx, dpx, dxx)
    plant_rhs(t, xy, fy, apy, fpy, dpy, dxy)
    bx = apx[0] * dxx[1]
    by = apy[0] * dxy[1]
    det = apx[0] * apy[0] - cxy * cyx
    dxx[1] = (apy[0] * bx - cxy * by) / det
    dxy[1] = (apx[0] * by - cyx * bx) / det


@nb.njit(cache=True)
def gantry_step_rk4(t0, Ts, xx, xy, fx, fy, apx, fpx, dpx, apy, fpy, dpy, cxy, cyx, n, work):
    """Advance both coupled axes over one period (RK4, ``n`` sub-steps, ZOH
    forces); ``work`` is a (10, 3) scratch array. Returns RHS evaluations."""
    h = Ts / n
    kx = work[0:4]
    ky = work[4:8]
    tx = work[8]
    ty = work[9]
    for j in range(n):
        t = t0 + j * h
        _coupled_rhs(t, xx, xy, fx, fy, apx, fpx, dpx, apy, fpy, dpy, cxy, cyx, kx[0], ky[0])
        for stage in range(1, 4):
            c = h if stage == 3 else 0.5 * h
            for i in range(N_STATES):
                tx[i] = xx[i] + c * kx[stage - 1, i]
                ty[i] = xy[i] + c * ky[stage - 1, i]
            _coupled_rhs(t + c, tx, ty, fx, fy, apx, fpx, dpx, apy, fpy, dpy, cxy, cyx,
                         kx[stage], ky[stage])  # fmt: skip
        for i in range(N_STATES):
            xx[i] += h / 6.0 * (kx[0, i] + 2.0 * kx[1, i] + 2.0 * kx[2, i] + kx[3, i])
            xy[i] += h / 6.0 * (ky[0, i] + 2.0 * ky[1, i] + 2.0 * ky[2, i] + ky[3, i])
    return 8 * n


def gantry_kernels_cached() -> bool:
    """Whether the gantry's compiled sample loop is ready without compiling (see
    :func:`~servogantry.simulation.engine.single_axis.dispatcher_ready`)."""
    from servogantry.simulation.engine.single_axis import dispatcher_ready

    return dispatcher_ready(_run_gantry)


@nb.njit(cache=True)
def _run_gantry(
    k0, k1, Ts, cxy, cyx, method, max_rate_step, position_limit,
    xx, apx, fpx, dpx, refx, noisex, qx, bufx, kindx, cpx, csx, vpx, vsx, logx, cntx, subx,
    xy, apy, fpy, dpy, refy, noisey, qy, bufy, kindy, cpy, csy, vpy, vsy, logy, cnty, suby,
):  # fmt: skip
    """Run samples ``k0 <= k < k1`` of both axes; returns (done, status code)."""
    workx = np.empty((WORK_ROWS, N_STATES))
    worky = np.empty((WORK_ROWS, N_STATES))
    work = np.empty((10, N_STATES))
    coupled = cxy != 0.0 or cyx != 0.0
    for k in range(k0, k1):
        t = k * Ts
        yx = sense_encoder(k, xx, noisex, qx, bufx)
        yy = sense_encoder(k, xy, noisey, qy, bufy)
        vx = estimate_velocity(vpx, vsx, yx, xx[1])
        vy = estimate_velocity(vpy, vsy, yy, xy[1])
        ux = controller_step(kindx, cpx, csx, yx, vx, t, refx[k], logx[k, N_CORE:])
        uy = controller_step(kindy, cpy, csy, yy, vy, t, refy[k], logy[k, N_CORE:])
        if not (np.isfinite(ux) and np.isfinite(uy)):
            return k - k0, 3
        ux = min(max(ux, -apx[4]), apx[4])
        uy = min(max(uy, -apy[4]), apy[4])
        log_state(k, Ts, xx, ux, yx, vx, fpx, dpx, refx, logx)
        log_state(k, Ts, xy, uy, yy, vy, fpy, dpy, refy, logy)
        fx = apx[3] * ux
        fy = apy[3] * uy
        if coupled:
            n = max(substep_count(xx, fpx, Ts, subx, max_rate_step),
                    substep_count(xy, fpy, Ts, suby, max_rate_step))  # fmt: skip
            evals = gantry_step_rk4(t, Ts, xx, xy, fx, fy, apx, fpx, dpx, apy, fpy, dpy, cxy,
                                    cyx, n, work)  # fmt: skip
            cntx[0] += evals // 2
            cnty[0] += evals // 2
        else:
            cntx[0] += plant_step(method, t, Ts, xx, fx, fx, apx, fpx, dpx, subx,
                                  max_rate_step, workx)  # fmt: skip
            cnty[0] += plant_step(method, t, Ts, xy, fy, fy, apy, fpy, dpy, suby,
                                  max_rate_step, worky)  # fmt: skip
        code = max(state_status(xx, position_limit), state_status(xy, position_limit))
        if code != 0:
            return k + 1 - k0, code
    return k1 - k0, 0


@dataclass
class GantryResult:
    """One gantry run: a :class:`SimulationResult` per axis plus the path.

    Attributes
    ----------
    x, y : SimulationResult
        The axes (same time base, same status).
    trajectory : Trajectory2D
        The desired path.
    coupling : Coupling
        The cross-coupling used.
    """

    x: SimulationResult
    y: SimulationResult
    trajectory: object
    coupling: Coupling

    @property
    def time(self) -> np.ndarray:
        return self.x.time

    @property
    def status(self) -> Status:
        return self.x.status

    @property
    def success(self) -> bool:
        return self.x.success

    def axis(self, name: str) -> SimulationResult:
        """``"x"`` or ``"y"``."""
        if name not in ("x", "y"):
            raise KeyError(f"axis {name!r}: must be 'x' or 'y'")
        return self.x if name == "x" else self.y

    @property
    def points(self) -> np.ndarray:
        """Actual positions, shape (n, 2) [m]."""
        return np.column_stack([self.x["position"], self.y["position"]])

    @property
    def contour_error(self) -> np.ndarray:
        """Distance of the actual point to the desired path, shape (n,) [m]."""
        return self.trajectory.contour_error(self.points)

    def contour_metrics(self, window: float = 0.05) -> dict:
        """``contour_rms``, ``contour_max``, ``reversal_peak`` [m] (see ``contour``)."""
        from servogantry.simulation.contour import contour_metrics

        return contour_metrics(self.trajectory, self.time, self.points, window=window)

    def to_pandas(self) -> pd.DataFrame:
        """Both axes' signals (prefixed ``x_``/``y_``) and ``contour_error``."""
        import pandas as pd

        df = pd.concat(
            [self.x.to_pandas().add_prefix("x_"), self.y.to_pandas().add_prefix("y_")], axis=1
        )
        df["contour_error"] = self.contour_error
        df.attrs = {"x": self.x.metadata(), "y": self.y.metadata()}
        return df


def _pair(name: str, value, check, defaults=(None, None)) -> tuple:
    """``value`` as an (x, y) pair checked element-wise (a None element: its default)."""
    if value is None:
        return defaults
    if not (isinstance(value, tuple | list) and len(value) == 2):
        raise ParameterError(
            f"simulate_gantry: {name} must be a pair (x, y) (a tuple of 2), got {describe(value)}"
        )
    out = tuple(check(f"{name}[{i}]", v) for i, v in enumerate(value))
    return tuple(d if v is None else v for v, d in zip(out, defaults, strict=True))


def _check_gantry_arguments(
    controllers, trajectory, axes, frictions, sensors, disturbances, nominal_axes,
    nominal_frictions, coupling, integrator, initial_states, metadata, progress,
) -> tuple:  # fmt: skip
    """Every argument of :func:`simulate_gantry` checked (types, pairs) and defaulted."""
    ctx = "simulate_gantry"
    if controllers is None:
        raise ParameterError(f"{ctx}: controllers must be a pair (x, y) of controllers, got None")
    controllers = _pair("controllers", controllers, lambda n, v: check_controller(ctx, n, v, True))
    if trajectory is None:
        raise ParameterError(f"{ctx}: trajectory must be a 2-D path (e.g. Circle()), got None")
    check_trajectory(ctx, "trajectory", trajectory, Trajectory2D)
    axes = _pair("axes", axes, lambda n, v: check_params(ctx, n, v, Axis), (Axis(), y_axis()))
    frictions = _pair("frictions", frictions, lambda n, v: check_friction(ctx, n, v))
    sensors = _pair("sensors", sensors, lambda n, v: check_params(ctx, n, v, Sensor),
                    (Sensor(), Sensor(seed=1)))  # fmt: skip
    disturbances = _pair("disturbances", disturbances,
                         lambda n, v: check_params(ctx, n, v, Disturbance),
                         (Disturbance(), Disturbance()))  # fmt: skip
    nominal_axes = _pair("nominal_axes", nominal_axes, lambda n, v: check_params(ctx, n, v, Axis))
    nominal_frictions = _pair("nominal_frictions", nominal_frictions,
                              lambda n, v: check_friction(ctx, n, v))  # fmt: skip
    coupling = check_params(ctx, "coupling", coupling, Coupling) or Coupling()
    # the coupled gantry integrates with RK4 only: its default integrator is RK4's
    integrator = check_params(ctx, "integrator", integrator, Integrator) or (
        Integrator(method="rk4") if coupling.active else Integrator()
    )
    if initial_states is not None:
        initial_states = _pair("initial_states", initial_states,
                               lambda n, v: check_state(ctx, n, v))  # fmt: skip
    check_optional(ctx, "metadata", metadata, dict, "a dict")
    check_callable(ctx, "progress", progress)
    return (controllers, trajectory, axes, frictions, sensors, disturbances, nominal_axes,
            nominal_frictions, coupling, integrator, initial_states)  # fmt: skip


def simulate_gantry(
    controllers: tuple[Controller, Controller],
    trajectory,
    *,
    duration: float = 4.0,
    Ts: float = 1e-4,
    axes: tuple[Axis, Axis] | None = None,
    frictions: tuple[FrictionModel, FrictionModel] | None = None,
    sensors: tuple[Sensor, Sensor] | None = None,
    disturbances: tuple[Disturbance, Disturbance] | None = None,
    nominal_axes: tuple[Axis | None, Axis | None] = (None, None),
    nominal_frictions: tuple[FrictionModel | None, FrictionModel | None] = (None, None),
    coupling: Coupling | None = None,
    integrator: Integrator | None = None,
    initial_states: tuple | None = None,
    position_limit: float = 1.0,
    progress: Callable[[float], None] | None = None,
    metadata: dict | None = None,
) -> GantryResult:
    """Run the X-Y gantry on a 2-D trajectory.

    Every parameter set (in ``axes``, ``frictions``, ..., ``coupling``,
    ``integrator``) may also be given as a mapping of its fields, as in
    :func:`~servogantry.simulate`; a wrong type is a ``ParameterError``
    naming the argument.

    Parameters
    ----------
    controllers : (Controller, Controller)
        The X and Y controllers (independent instances, any built-in type).
    trajectory : Trajectory2D
        Desired path (``servogantry.simulation.paths``).
    duration : float
        Simulated time [s].
    Ts : float
        Control period [s] (both axes sample at the same instants).
    axes : (Axis, Axis)
        True X and Y stages; default ``(Axis(), y_axis())`` (docs/scenarios.md:
        X carries the Y stage).
    frictions, sensors, disturbances : pairs, optional
        Per axis; defaults LuGre, 0.1 µm encoders (seeds 0 and 1), the default
        disturbance.
    nominal_axes, nominal_frictions : pairs, optional
        The controllers' models (default: the true ones).
    coupling : Coupling
        Cross-coupling (default none).
    integrator : Integrator
        Integration options (shared); the coupled gantry (``coupling``
        active) integrates both axes together with RK4 (its default:
        ``Integrator(method="rk4")``, 10 sub-steps).
    initial_states : ((x1, x2, z), (x1, x2, z)), optional
        Initial states [m, m/s, m]; default: at rest on the path's start point.
    position_limit : float
        Stop when either axis exceeds ``|x1|`` [m].
    progress : callable, optional
        Called with the finished fraction after each chunk.
    metadata : dict, optional
        Stored in each axis' ``params["metadata"]``.

    Returns
    -------
    GantryResult
    """
    checked = _check_gantry_arguments(
        controllers, trajectory, axes, frictions, sensors, disturbances, nominal_axes,
        nominal_frictions, coupling, integrator, initial_states, metadata, progress,
    )  # fmt: skip
    (controllers, trajectory, axes, frictions, sensors, disturbances, nominal_axes,
     nominal_frictions, coupling, integrator, initial_states) = checked  # fmt: skip
    if coupling.active and integrator.method != "rk4":
        raise ParameterError(
            f"simulate_gantry: integrator.method = {integrator.method!r}: a coupled gantry "
            "integrates with 'rk4' only"
        )
    if any(getattr(c, "kind", None) == CUSTOM_KIND for c in controllers):
        raise ParameterError("simulate_gantry: custom kernels are single-axis only for now")
    if axes[0].M * axes[1].M - coupling.xy * coupling.yx <= 0:
        raise ParameterError(
            f"Coupling: xy * yx = {coupling.xy * coupling.yx!r} must be < M_x M_y = "
            f"{axes[0].M * axes[1].M!r} (the coupled mass matrix must stay positive definite)"
        )
    n = check_timing(duration, Ts, position_limit)
    # both axes' logs, references, noise and the path's samples, before any is allocated
    check_work(f"simulate_gantry (duration {n * Ts:.6g} s at Ts = {Ts:.6g} s)", samples=n,
               values=GANTRY_VALUES)  # fmt: skip
    reference = np.asarray(trajectory.sample(np.arange(n) * Ts), dtype=np.float64)
    if initial_states is None:
        initial_states = tuple((float(reference[0, i, 0]), 0.0, 0.0) for i in range(2))
    runs = [
        prepare_axis(
            controllers[i],
            trajectory,
            n,
            Ts,
            axis=axes[i],
            friction=frictions[i],
            sensor=sensors[i],
            disturbance=disturbances[i],
            integrator=integrator,
            nominal_axis=nominal_axes[i],
            nominal_friction=nominal_frictions[i],
            reference=reference[:, i, :],
            initial_state=initial_states[i],
        )
        for i in range(2)
    ]

    def axis_args(run):
        return (run.x, *run.plant_arrays(), run.ref, run.noise, run.sensor.resolution,
                run.delay_buf, run.kind, run.cp, run.cs, run.vp, run.vstate, run.log,
                run.counters, run.substeps)  # fmt: skip

    def run_span(k0, k1):
        return _run_gantry(
            k0, k1, Ts, coupling.xy, coupling.yx, METHODS[integrator.method],
            integrator.max_rate_step, position_limit,
            *axis_args(runs[0]), *axis_args(runs[1]),
        )  # fmt: skip

    done, status, wall = run_in_chunks(run_span, n, Ts, progress)
    results = []
    for name, run in zip("xy", runs, strict=True):
        record = run.params_record(duration, Ts, position_limit, metadata)
        record["metadata"]["axis"] = name
        record["coupling"] = coupling.model_dump(mode="json")
        results.append(run.result(done, status, wall, record))
    return GantryResult(results[0], results[1], trajectory, coupling)
