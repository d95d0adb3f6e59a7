"""The controller interface every controller implements.

A controller is a frozen parameter set (its gains, a :class:`VelocityEstimator`)
that compiles, for a given control period and nominal model, into a
:class:`CompiledController`: an integer kernel id, its step kernel, a packed
float64 parameter array, an initial state array and the names of the internal
signals it logs. The compiled kernel has the form::

    u = step(params, state, y, v, t, ref, signals)

with measured position ``y`` [m], estimated velocity ``v`` [m/s], time
``t`` [s], ``ref = [yd, yd', yd'']`` [m, m/s, m/s^2]; it updates ``state``
and writes ``signals`` in place (allocation-free) and returns the command
``u`` [V]. :class:`ControllerRuntime` is the thin stateful wrapper for use
outside the simulator (hardware loops); a test proves both agree.

Each law declares its own ``kernel``; this module imports none of them. The
simulator's static dispatch by kind lives in
:mod:`servogantry.controllers.registry`, above the laws.

A user-written controller is a :class:`CustomController`: any function of
that signature, compiled by numba (the simulator then runs a loop compiled
for it in each new process; the built-in ones are cached on disk).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numba as nb
import numpy as np

from servogantry.compiled import announce_compilation
from servogantry.controllers.velocity import (
    VELOCITY_STATE_SIZE,
    VelocityEstimator,
    estimate_velocity,
)
from servogantry.models.base import ParameterError, Params
from servogantry.models.friction import FrictionModel, LuGre
from servogantry.models.parameters import Axis

announce_compilation()  # a first compilation of this module's kernels says so

#: Kind id of user kernels (:class:`CustomController`).
CUSTOM_KIND = -2


@dataclass(frozen=True)
class ControlContext:
    """What a controller may know when it compiles.

    Parameters
    ----------
    Ts : float
        Control period [s].
    axis : Axis
        The controller's nominal model of the stage (not necessarily the truth).
    friction : FrictionModel
        The controller's nominal friction model.
    """

    Ts: float
    axis: Axis = field(default_factory=Axis)
    friction: FrictionModel = field(default_factory=LuGre)


@dataclass(frozen=True)
class CompiledController:
    """A controller ready for the compiled loop (see module docstring)."""

    name: str
    kind: int
    params: np.ndarray
    initial_state: np.ndarray
    signal_names: tuple[str, ...]
    velocity_params: np.ndarray
    kernel: Callable | None = None
    #: Index of ``u_low`` in the state (``u_high`` follows): the law clips its command
    #: to that window (:mod:`servogantry.controllers.filters`); -1: the law has none.
    window_index: int = -1

    def runtime(self) -> ControllerRuntime:
        """A stateful wrapper around the same compiled kernel."""
        return ControllerRuntime(self)


class Controller(Params):
    """Base of every controller's parameter set.

    Parameters
    ----------
    velocity : VelocityEstimator
        How velocity is estimated from the encoder (default: backward
        difference + 2 kHz low-pass).
    """

    name: ClassVar[str] = "controller"
    kind: ClassVar[int] = -1
    #: The law's step kernel (see the module docstring); set by each law.
    kernel: ClassVar[Callable | None] = None
    velocity: VelocityEstimator = VelocityEstimator()

    def compile(self, ctx: ControlContext) -> CompiledController:
        """Pack gains and initial state for control period ``ctx.Ts``.

        Raises :class:`ParameterError` when a packed gain overflows (not finite:
        ``bandwidth_hz = 1e300``), before anything runs."""
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                params, state, signals = self._pack(ctx)
                packed = np.ascontiguousarray(params, dtype=np.float64)
        except OverflowError:
            packed = np.array([np.inf])
        if not np.all(np.isfinite(packed)):
            given = ", ".join(f"{k} = {v!r}" for k, v in self.model_dump().items()
                              if isinstance(v, float) and abs(v) > 1e6)  # fmt: skip
            raise ParameterError(
                f"{self.name}: the packed gains overflow to inf or NaN"
                f"{f' ({given})' if given else ''}: a gain or bandwidth_hz is too large"
            )
        state = np.array(state, dtype=np.float64)
        kernel = getattr(type(self).kernel, "py_func", type(self).kernel)
        law = sys.modules.get(getattr(kernel, "__module__", ""), None)
        window = getattr(law, "WINDOW", -1)
        if window >= 0:  # the clip window starts as +-u_max (controllers.filters)
            state[window], state[window + 1] = -ctx.axis.u_max, ctx.axis.u_max
        return CompiledController(
            name=self.name,
            kind=self.kind,
            params=packed,
            initial_state=state,
            signal_names=tuple(signals),
            velocity_params=self.velocity.to_array(ctx.Ts),
            kernel=type(self).kernel,
            window_index=window,
        )

    def _pack(self, ctx: ControlContext) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
        raise NotImplementedError  # pragma: no cover - abstract


class ControllerRuntime:
    """Stateful controller for use outside the simulator (e.g. a hardware loop).

    Calls the very kernels the simulator runs: velocity estimation, then the
    control law.
    """

    def __init__(self, compiled: CompiledController) -> None:
        if compiled.kernel is None:
            raise ParameterError(f"controller {compiled.name!r} has no step kernel")
        self.compiled = compiled
        self.state = compiled.initial_state.copy()
        self.velocity_state = np.zeros(VELOCITY_STATE_SIZE)
        self.signals = np.zeros(len(compiled.signal_names))
        self.velocity = 0.0

    def reset(self) -> None:
        """Back to the initial state."""
        self.state[:] = self.compiled.initial_state
        self.velocity_state[:] = 0.0
        self.signals[:] = 0.0
        self.velocity = 0.0

    def step(self, y: float, t: float, ref, v_true: float = float("nan")) -> float:
        """One control sample: measured position [m], time [s], ``[yd, yd', yd'']``.

        Returns the command [V]. ``v_true`` is used only by the ``"ideal"``
        velocity estimator.
        """
        c = self.compiled
        self.velocity = estimate_velocity(c.velocity_params, self.velocity_state, y, v_true)
        ref = np.asarray(ref, dtype=np.float64)
        return c.kernel(c.params, self.state, y, self.velocity, t, ref, self.signals)

    def signal(self, name: str) -> float:
        """Current value of a logged internal signal."""
        return float(self.signals[self.compiled.signal_names.index(name)])


class CustomController:
    """A user-written controller around a step kernel of the standard form.

    Parameters
    ----------
    kernel : callable
        ``u = kernel(params, state, y, v, t, ref, signals)`` (see the module
        docstring); a ``numba.njit`` function, or a plain function that numba
        can compile (it is wrapped with ``numba.njit``).
    params : sequence of float
        Packed parameters handed to the kernel.
    initial_state : sequence of float
        Initial state (the kernel updates it in place).
    signal_names : sequence of str
        Names of the ``signals`` entries the kernel writes (logged).
    name : str
        Name used in results.
    velocity : VelocityEstimator
        Velocity estimator feeding ``v``.
    params_for : callable, optional
        ``params_for(ctx) -> params`` to derive parameters from the
        :class:`ControlContext` (control period, nominal model) instead.
    """

    kind = CUSTOM_KIND

    def __init__(
        self,
        kernel: Callable,
        params: Sequence[float] = (),
        initial_state: Sequence[float] = (0.0,),
        signal_names: Sequence[str] = (),
        name: str = "custom",
        velocity: VelocityEstimator | None = None,
        params_for: Callable[[ControlContext], Sequence[float]] | None = None,
    ) -> None:
        if not callable(kernel):
            raise ParameterError(f"CustomController.kernel = {kernel!r}: must be callable")
        self.kernel = (
            kernel if isinstance(kernel, nb.core.dispatcher.Dispatcher) else (nb.njit(kernel))
        )
        self.params = np.ascontiguousarray(params, dtype=np.float64).reshape(-1)
        self.initial_state = np.ascontiguousarray(initial_state, dtype=np.float64).reshape(-1)
        if self.params.size == 0:
            self.params = np.zeros(1)
        if self.initial_state.size == 0:
            raise ParameterError("CustomController.initial_state: at least one entry")
        for field_name, arr in (("params", self.params), ("initial_state", self.initial_state)):
            if not np.all(np.isfinite(arr)):
                raise ParameterError(f"CustomController.{field_name}: must be finite")
        self.signal_names = tuple(signal_names)
        self.name = name
        self.velocity = velocity or VelocityEstimator()
        self.params_for = params_for

    def compile(self, ctx: ControlContext) -> CompiledController:
        """Pack for control period ``ctx.Ts``."""
        params = self.params
        if self.params_for is not None:
            params = np.ascontiguousarray(self.params_for(ctx), dtype=np.float64).reshape(-1)
        return CompiledController(
            name=self.name,
            kind=CUSTOM_KIND,
            params=params,
            initial_state=self.initial_state.copy(),
            signal_names=self.signal_names,
            velocity_params=self.velocity.to_array(ctx.Ts),
            kernel=self.kernel,
        )

    def model_dump(self, mode: str = "python") -> dict:
        """Parameters for the result record (the kernel itself is not stored)."""
        return {
            "params": self.params.tolist(),
            "initial_state": self.initial_state.tolist(),
            "signal_names": list(self.signal_names),
            "velocity": self.velocity.model_dump(mode=mode),
        }
