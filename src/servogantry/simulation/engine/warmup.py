"""A first run's compilation in two processes: the plant step beside the controllers.

On an empty numba cache the default closed loop (Dormand-Prince 5, LuGre
friction, a sine disturbance) compiles three large, independent parts before
its own body: the Dormand-Prince step :func:`~servogantry.models.plant.
dp5_lugre_sines` (about 2.6 s on the project's 2-core machine), the built-in
controllers' step kernels of the static dispatch
(:func:`~servogantry.controllers.registry.controller_step`, about 1.9 s) and
then the loop itself. :func:`compile_in_two` compiles the first in a forked
process and the second (then the metrics accumulator, 0.4 s) in this one at
the same time; the forked process leaves
its code in numba's on-disk cache, from where the loop's compilation loads it.
The code is the same either way (numba compiles each function on its own and
links it into the loop); only the waiting is shorter. Where anything is in the
way (no ``fork``, one core, threads running, the parts cached already), it
does nothing and the loop compiles as usual.
"""

from __future__ import annotations

import contextlib
import os
import threading
import warnings
from collections.abc import Callable
from contextlib import AbstractContextManager

from numba import types

from servogantry.controllers.openloop import OpenLoopCommand
from servogantry.controllers.registry import CONTROLLERS
from servogantry.errors import CompilationNotice
from servogantry.models.friction import FrictionModel, LuGre
from servogantry.models.parameters import Disturbance
from servogantry.models.plant import DP5, METHODS, dp5_lugre_sines, is_lugre_with_sines
from servogantry.simulation.engine.integrator import Integrator
from servogantry.simulation.engine.single_axis import dispatcher_ready, kernels_cached

_ARRAY = types.Array(types.float64, 1, "C")
#: The argument types the closed loops call the parts with (parameters, state,
#: y, v, t, reference row, signals; t0, h, n, x1, x2, z, slope, force, force
#: slope, axis, friction, disturbance); a test checks that the loop compiles
#: no other signature.
KERNEL_SIGNATURE = (_ARRAY, _ARRAY, types.float64, types.float64, types.float64, _ARRAY, _ARRAY)
DP5_SIGNATURE = (types.float64, types.float64, types.int64, *(types.float64,) * 8,
                 _ARRAY, _ARRAY, _ARRAY)  # fmt: skip
#: The metrics accumulator's (error, command, steady start, accumulator).
METRICS_SIGNATURE = (_ARRAY, _ARRAY, types.int64, _ARRAY)


def controller_kernels() -> list:
    """The step kernels of every kind :func:`controller_step` dispatches to."""
    kernels = []
    for cls in (OpenLoopCommand, *CONTROLLERS.values()):
        if cls.kernel not in kernels:  # named variants share their law's kernel
            kernels.append(cls.kernel)
    return kernels


def compile_in_two(
    integrator: Integrator | None = None,
    friction: FrictionModel | None = None,
    disturbance: Disturbance | None = None,
    waiting: Callable[[], AbstractContextManager] | None = None,
) -> bool:
    """Compile the Dormand-Prince step in a forked process while this one compiles
    the controller kernels, for a closed-loop run with these settings (defaults
    as in :func:`~servogantry.simulation.simulate`). Returns True when it did;
    False when the loop is cached already or the two processes are not an option
    (no ``fork``, one core, other threads running, another integrator or plant).
    ``waiting()``: a context (a progress display, which may start a thread) entered once
    the second process is forked, around this one's compiling and waiting."""
    integrator = integrator or Integrator()
    fp = (friction or LuGre()).to_array()
    dp = (disturbance if disturbance is not None else Disturbance()).to_array()
    if METHODS[integrator.method] != DP5 or not is_lugre_with_sines.py_func(fp, dp):
        return False
    if kernels_cached(integrator, friction, disturbance) or dispatcher_ready(dp5_lugre_sines):
        return False
    if not hasattr(os, "fork") or (os.cpu_count() or 1) < 2 or threading.active_count() > 1:
        return False
    child = os.fork()
    if child == 0:  # pragma: no cover - the forked process (its exit status is checked)
        code = 1
        try:
            warnings.simplefilter("ignore", CompilationNotice)  # the parent says it
            dp5_lugre_sines.compile(DP5_SIGNATURE)
            code = 0
        finally:
            os._exit(code)
    reaped = False
    try:
        with (waiting or contextlib.nullcontext)():
            for kernel in controller_kernels():
                kernel.compile(KERNEL_SIGNATURE)
            from servogantry.simulation.metrics import _accumulate_all

            _accumulate_all.compile(METRICS_SIGNATURE)  # while the step is still compiling there
            os.waitpid(child, 0)
            reaped = True
    finally:
        if not reaped:
            os.waitpid(child, 0)
    return True
