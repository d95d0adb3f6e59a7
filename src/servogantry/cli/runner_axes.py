"""The parts of ``codegen --runner`` per axis, and the gantry's (one runner, both axes).

:func:`axis_parts` compiles one axis' controller and supervisor limits for the
runner's period on that axis' nominal model, as the gantry simulator does per
axis (:func:`servogantry.simulation.gantry.simulate_gantry`);
:func:`gantry_spec` ties the y axis' parts and the path's contour-error
function into a :class:`~servogantry.codegen.runner.gantry.GantrySpec`. Used by
:func:`servogantry.cli.codegen.build_runner`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from servogantry.errors import ParameterError


@dataclass(frozen=True)
class AxisParts:
    """One axis of a runner: its controller's C, supervisor limits and rate plan."""

    code: object  # GeneratedCode
    supervisor_params: np.ndarray
    plan: object  # RatePlan


def axis_parts(sc, config, controller: str, rate: float, axis: str, *, name, source: dict,
               force_rate: bool) -> AxisParts:  # fmt: skip
    """The controller (compiled for ``1 / rate`` on ``axis``' nominal model) and the
    supervisor limits of one axis of ``sc``.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    config : SupervisorConfig
        Its ``supervisor:`` section.
    controller : str
        Controller name (the scenario's gains).
    rate : float
        Loop rate [Hz].
    axis : {"x", "y"}
        The axis (``y`` of a gantry scenario only).
    name : str or None
        C prefix.
    source : dict
        Recorded in the controller's header.
    force_rate : bool
        Generate at ``rate`` even where its simulation is not ``OK``.
    """
    from servogantry.codegen.generate import generate
    from servogantry.controllers import ControlContext
    from servogantry.realtime.rate_plan import plan_rate

    suffix = "_y" if axis == "y" else ""
    stage = getattr(sc, f"axis{suffix}")
    plan = plan_rate(sc, controller, rate, following_error_max=config.following_error_max,
                     axis=axis, force=force_rate)  # fmt: skip
    T = 1.0 / rate
    ctx = ControlContext(
        Ts=T,
        axis=getattr(sc, f"nominal_axis{suffix}") or stage,
        friction=getattr(sc, f"nominal_friction{suffix}") or getattr(sc, f"friction{suffix}"),
    )
    code = generate(sc.controller(controller), ctx, name=name, source={**source, "axis": axis},
                    command_filters=sc.command_filters)  # fmt: skip
    return AxisParts(code, config.to_array(T, stage), plan)


def contour_c(trajectory) -> str:
    """C of the path's contour error in the measured ``x``, ``y`` [m].

    Parameters
    ----------
    trajectory : Trajectory2D
        The gantry scenario's path.

    Raises
    ------
    ParameterError
        A path without a closed-form contour error (only ``circle`` has one here).
    """
    from servogantry.codegen.runner.gantry import circle_contour_c
    from servogantry.simulation.paths.circle import Circle

    if isinstance(trajectory, Circle):
        return circle_contour_c(trajectory.center, trajectory.radius)
    kind = getattr(trajectory, "kind", type(trajectory).__name__)
    raise ParameterError(
        f"--runner: the gantry scenario's path {kind!r} has no closed-form contour error for "
        "the runner's supervisor (supported: 'circle'); generate one runner per axis with "
        "--axis x|y (no contour check)"
    )


def gantry_spec(sc, config, y: AxisParts):
    """The gantry of a runner: the y axis' parts, the path's contour check.

    Parameters
    ----------
    sc : Scenario
        A gantry scenario (its ``trajectory``).
    config : SupervisorConfig
        Its ``contour_error`` (None: ``following_error_max``).
    y : AxisParts
        The y axis (:func:`axis_parts`).
    """
    from servogantry.codegen.runner.gantry import GantrySpec
    from servogantry.realtime.supervisor import TripReason

    limit = config.following_error_max if config.contour_error is None else config.contour_error
    return GantrySpec(
        controller_y=y.code,
        supervisor_params_y=y.supervisor_params,
        contour_c=contour_c(sc.trajectory),
        contour_max=float(limit),
        contour_code=int(TripReason.CONTOUR_ERROR),
        path=str(getattr(sc.trajectory, "kind", type(sc.trajectory).__name__)),
    )
