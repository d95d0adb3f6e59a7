"""Closed loop through the generated C: the simulator with the compiled C controller.

The generated ``<name>_step`` (velocity estimator, law, clip) is compiled into
a shared library, and a numba kernel calling it through its ctypes function
pointer runs in the engine's :class:`~servogantry.controllers.CustomController`
path in place of the Python kernel: same sensor, plant integration, logging
and metrics. The C parameters and state live in the loop's controller-state
array (a ``{params, state}`` buffer of the harness, see
:mod:`servogantry.codegen.build`); the engine's own velocity estimate is
computed alongside only for its ``velocity_estimate`` log column. A
``command_filters`` chain is generated into the C step (which then sets the
law's clip window and shapes its command itself), not applied a second time
by the engine.
"""

from __future__ import annotations

import numba as nb

from servogantry.codegen.build import CController, build
from servogantry.codegen.generate import generate, resolve_controller
from servogantry.compiled import announce_compilation
from servogantry.controllers.base import ControlContext, Controller, CustomController
from servogantry.models.base import ParameterError
from servogantry.models.friction import LuGre
from servogantry.models.parameters import Axis

announce_compilation()  # a first compilation of this module's kernels says so


def c_kernel(controller: CController):
    """A numba step kernel of the standard form that calls the compiled C step.

    Parameters
    ----------
    controller : CController
        The loaded library.

    Returns
    -------
    numba dispatcher
        ``u = kernel(params, state, y, v, t, ref, signals)``, where ``state``
        is the harness buffer (``params``, ``v`` and ``t`` are not used: the C
        step estimates velocity itself).
    """
    c_step = controller.library.sg_step

    @nb.njit
    def kernel(p, s, y, v, t, ref, sig):
        return c_step(s.ctypes.data, y, ref[0], ref[1], ref[2], sig.ctypes.data)

    return kernel


def simulate_with_c(
    controller: Controller | str,
    *,
    float32: bool = False,
    cc: str = "cc",
    build_dir=None,
    **simulate_kwargs,
):
    """Run :func:`servogantry.simulate` with the generated C controller in the loop.

    Parameters
    ----------
    controller : Controller or str
        The controller (or its name); its C code is generated for the run's
        ``Ts`` and nominal model, exactly as :func:`simulate` compiles it.
    float32 : bool
        Run the single-precision code.
    cc : str
        C compiler command.
    build_dir : str or Path, optional
        Where to write and compile (default a temporary folder).
    **simulate_kwargs
        Keyword arguments of :func:`servogantry.simulate` (``trajectory``,
        ``duration``, ``Ts``, ``axis``, ``friction``, ``sensor``, ...; e.g.
        ``Scenario.simulate_kwargs()``); not ``open_loop_force`` nor
        ``excitation`` (the C step has no excitation input). ``command_filters``
        are generated into the C step.

    Returns
    -------
    SimulationResult
        As :func:`simulate`; ``params["controller"]`` is the record of the
        Python controller, ``params["metadata"]["controller_implementation"]``
        names the generated C and its precision.
    """
    from servogantry.simulation.engine import simulate

    if "open_loop_force" in simulate_kwargs or "controller" in simulate_kwargs:
        raise ParameterError("simulate_with_c: give the controller positionally, no open loop")
    if simulate_kwargs.get("excitation") is not None:
        raise ParameterError(
            "simulate_with_c: excitation is not supported (the generated C step has no "
            "excitation input); run simulate() with the Python controller"
        )
    simulate_kwargs = dict(simulate_kwargs)
    filters = simulate_kwargs.pop("command_filters", None) or ()
    ctrl = resolve_controller(controller)
    axis = simulate_kwargs.get("axis") or Axis()
    ctx = ControlContext(
        Ts=simulate_kwargs.get("Ts", 1e-4),
        axis=simulate_kwargs.get("nominal_axis") or axis,
        friction=simulate_kwargs.get("nominal_friction")
        or simulate_kwargs.get("friction")
        or LuGre(),
    )
    code = generate(ctrl, ctx, float32=float32, command_filters=filters)
    lib = build(code, build_dir, cc=cc)
    # the simulator clips at the true amplifier's limit
    blob = lib.new_blob(u_max=axis.u_max)
    custom = CustomController(
        c_kernel(lib),
        initial_state=blob,
        signal_names=code.signal_names,
        name=f"{ctrl.name}-c",
        velocity=ctrl.velocity,
    )
    result = simulate(custom, **simulate_kwargs)
    # the record of the Python controller (rebuild_simulation repeats the run with the
    # Python kernel), the implementation in the metadata
    result.params["controller"] = {"name": ctrl.name, **ctrl.model_dump(mode="json")}
    if code.command_filters:  # run inside the C step, recorded as the engine records them
        result.params["command_filters"] = code.record["command_filters"]
    result.params["metadata"]["controller_implementation"] = (
        f"generated C ({'float32' if float32 else 'float64'}), servogantry.codegen"
    )
    return result
