"""The true stage of a scenario, advanced with the command held.

Also the drive-side command watchdog's default and check, shared by the two
front ends (:mod:`~servogantry.realtime.virtual_hw.simulated`,
:mod:`~servogantry.realtime.virtual_hw.server`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from servogantry.compiled import announce_compilation
from servogantry.models.base import ParameterError
from servogantry.models.plant import N_STATES, WORK_ROWS, plant_step_rk4
from servogantry.simulation.engine import minimum_substeps
from servogantry.simulation.scenario import Scenario

announce_compilation()  # a first compilation of this module's kernels says so


@nb.njit(cache=True)
def integrate_span(t0, span, x, force, ap, fp, dp, h_max, substeps, max_rate_step, work):
    """Integrate the plant over ``span`` [s] from ``t0`` at constant ``force`` [N].

    Equal RK4 steps of at most ``h_max`` [s] (each sub-stepped as in
    :func:`~servogantry.models.plant.plant_step_rk4`); ``x`` is updated in
    place; returns the number of right-hand-side evaluations.
    """
    n = int(math.ceil(span / h_max - 1e-9))
    if n < 1:
        n = 1
    h = span / n
    evals = 0
    for i in range(n):
        evals += plant_step_rk4(t0 + i * h, h, x, force, force, ap, fp, dp, substeps,
                                max_rate_step, work)  # fmt: skip
    return evals


@nb.njit(cache=True)
def advance_plant(t0, t1, x, force, ap, fp, dp, h_max, substeps, max_rate_step, work):
    """Integrate the plant from ``t0`` to ``t1`` [s] at constant ``force`` [N]
    (:func:`integrate_span`); returns the number of right-hand-side evaluations."""
    span = t1 - t0
    if not span > 0.0:
        return 0
    if abs(span - h_max) <= 1e-12 * h_max:
        span = h_max  # one period: the exact step of the sampled-data engine, not t1 - t0 rounded
    return integrate_span(t0, span, x, force, ap, fp, dp, h_max, substeps, max_rate_step, work)


#: Default drive-side command watchdog [s].
DEFAULT_COMMAND_TIMEOUT = 0.05


def check_rigid(scenario: Scenario, where: str = "the virtual stage") -> None:
    """Refuse a scenario whose ``dynamics`` are not the rigid body (what is set is named).

    Parameters
    ----------
    scenario : Scenario
        Its ``dynamics`` (:mod:`servogantry.models.dynamics`).
    where : str
        What refuses, for the message.
    """
    try:
        scenario.dynamics.require_rigid(where, "remove dynamics from the scenario")
    except ParameterError as err:
        raise ParameterError(f"scenario {scenario.name!r}: {err}") from None


def _check_timeout(value: float) -> float:
    if not (math.isfinite(value) and value >= 0):
        raise ParameterError(f"command_timeout = {value!r}: must be a finite number >= 0 s")
    return float(value)


def _axis_suffix(scenario: Scenario, axis: str | None) -> str:
    """``""`` or ``"_y"``: the field suffix of ``axis`` of ``scenario`` (checked)."""
    if axis not in (None, "x", "y"):
        raise ParameterError(f"axis = {axis!r}: must be x or y")
    if not scenario.is_gantry:
        if axis == "y":
            raise ParameterError(f"axis y: scenario {scenario.name!r} has one axis (x)")
        return ""
    if axis is None:
        raise ParameterError(
            f"scenario {scenario.name!r} has a 2-D trajectory: the virtual hardware "
            "simulates one axis; choose it (--axis x|y), or --backend c for both"
        )
    if scenario.coupling.active:
        raise ParameterError(
            f"scenario {scenario.name!r}: coupling xy = {scenario.coupling.xy:g}, yx = "
            f"{scenario.coupling.yx:g} kg: one axis' stage cannot reproduce the coupled "
            "gantry; set coupling to 0"
        )
    return "_y" if axis == "y" else ""


def _path_start(scenario: Scenario, suffix: str) -> float:
    """Where a gantry axis starts (its path at ``t = 0``) [m]; 0 on one axis."""
    if not scenario.is_gantry:
        return 0.0
    return float(np.asarray(scenario.trajectory.sample(np.zeros(1)))[0, 1 if suffix else 0, 0])


class VirtualStage:
    """The true stage of a scenario, advanced in time with the command held.

    Parameters
    ----------
    scenario : Scenario
        A single-axis scenario: its ``axis``, ``friction``, ``disturbance``,
        ``sensor`` (resolution, noise and seed) and ``integrator``; or one
        axis of a gantry scenario without coupling (``axis``). The stage is
        rigid: non-rigid ``dynamics`` are refused (:func:`check_rigid`);
        ``command_filters`` belong to the controller side (the loop runs them).
    step : float
        Longest RK4 step [s] (sub-stepped per ``scenario.integrator.as_rk4()``); > 0.
    initial_state : (float, float, float), optional
        Position [m], velocity [m/s] and bristle deflection [m] at ``t = 0``
        (default: at rest at 0; on a gantry axis, at rest at the path's start,
        as :func:`~servogantry.simulation.gantry.simulate_gantry` starts).
    axis : {"x", "y"}, optional
        The axis of a gantry scenario (required there: its ``axis_y``,
        ``friction_y``, ``sensor_y``, ``disturbance_y`` for ``"y"``); a
        single-axis scenario has ``"x"`` only.
    """

    def __init__(
        self,
        scenario: Scenario,
        step: float = 1e-4,
        initial_state: tuple[float, float, float] | None = None,
        axis: str | None = None,
    ) -> None:
        suffix = _axis_suffix(scenario, axis)
        check_rigid(scenario)
        if not (math.isfinite(step) and step > 0):
            raise ParameterError(f"VirtualStage: step = {step!r}: must be a finite number > 0 s")
        if initial_state is None:
            initial_state = (_path_start(scenario, suffix), 0.0, 0.0)
        if len(initial_state) != N_STATES or not all(map(math.isfinite, initial_state)):
            raise ParameterError(
                f"VirtualStage: initial_state = {initial_state!r}: 3 finite numbers"
            )
        self.scenario = scenario
        #: The axis simulated: ``"x"`` (also a single-axis scenario's) or ``"y"``.
        self.axis_name = "y" if suffix else "x"
        #: Its mechanical parameters (``Axis``), friction, sensor and disturbance.
        self.axis = getattr(scenario, f"axis{suffix}")
        friction = getattr(scenario, f"friction{suffix}")
        self.sensor = getattr(scenario, f"sensor{suffix}")
        self.ap = self.axis.to_array()
        self.fp = friction.to_array()
        self.dp = getattr(scenario, f"disturbance{suffix}").to_array()
        self.step = float(step)
        rk4 = scenario.integrator.as_rk4()  # the stage integrates with RK4
        self.substeps = minimum_substeps(rk4, self.axis, friction, self.step)
        self.max_rate_step = rk4.max_rate_step
        self.initial_state = tuple(float(v) for v in initial_state)
        self.evaluations = 0
        self._work = np.empty((WORK_ROWS, N_STATES))
        self.resolution = self.sensor.resolution
        self.noise_rms = self.sensor.noise_rms
        self.reset()
        # compile (or load from the cache) now, not when the first packet is due
        advance_plant(0.0, 0.0, self.x, 0.0, self.ap, self.fp, self.dp, self.step, self.substeps,
                      self.max_rate_step, self._work)  # fmt: skip

    def reset(self) -> None:
        """Back to ``initial_state`` at ``t = 0``, command zero, encoder noise reseeded."""
        self.x = np.array(self.initial_state, dtype=np.float64)
        self.t = 0.0
        self.force = 0.0
        self.u_applied = 0.0
        self._rng = np.random.default_rng(self.sensor.seed)

    def advance(self, t: float) -> None:
        """Integrate up to time ``t`` [s] (no-op if ``t`` is not later).

        Parameters
        ----------
        t : float
            Target time [s].
        """
        if t > self.t:
            self.evaluations += advance_plant(
                self.t, t, self.x, self.force, self.ap, self.fp, self.dp, self.step,
                self.substeps, self.max_rate_step, self._work,
            )  # fmt: skip
            self.t = t

    def advance_period(self, period: float, t: float) -> None:
        """Integrate exactly ``period`` [s] from now, then call the stage's time ``t`` [s]
        (lockstep: ``t - self.t`` differs from the period by the rounding of ``k T``).

        Parameters
        ----------
        period : float
            The span integrated [s], > 0.
        t : float
            The stage's time afterwards [s].
        """
        self.evaluations += integrate_span(
            self.t, period, self.x, self.force, self.ap, self.fp, self.dp, self.step,
            self.substeps, self.max_rate_step, self._work,
        )  # fmt: skip
        self.t = t

    def apply(self, u: float) -> None:
        """Hold command ``u`` [V] from now on (clipped at ``u_max``; NaN: zero).

        Parameters
        ----------
        u : float
            Command [V].
        """
        u_max = self.ap[4]
        u = min(max(u, -u_max), u_max) if math.isfinite(u) else 0.0
        self.u_applied = u
        self.force = self.ap[3] * u

    def measure(self) -> float:
        """The encoder reading [m] now: true position + noise, quantised."""
        y = self.x[0]
        if self.noise_rms > 0.0:
            y += self._rng.normal(0.0, self.noise_rms)
        q = self.resolution
        return q * math.floor(y / q + 0.5) if q > 0.0 else y
