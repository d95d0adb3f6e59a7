"""Linear parts of the PID and PD laws and of the command filters, discrete-time.

**Loop convention.** The controller model ``C(z)`` maps the encoder sample
``y_k`` [m] to the command with its sign reversed: ``u_k = -C(z) y_k`` for
the regulator (reference zero), so the loop gain is ``L = P C`` with ``P``
the plant of :func:`~servogantry.frequency.linear_plant.discrete_plant_model`,
the sensitivity ``1 / (1 + L)`` and the margins those of ``L``.

The feedback path of the PID (:mod:`servogantry.controllers.pid`) is
``u = (Kp e + Ki I + Kd (yd' - v)) / b`` with ``e = yd - y``, the integrator
updated after ``u`` is formed (``I_{k+1} = I_k + Ts e_k``) and ``v`` the
``"lowpass"`` velocity estimate (backward difference, then the exact
first-order low-pass ``v_k = a v_{k-1} + (1 - a) (y_k - y_{k-1}) / Ts``)::

    C(z) = (Kp + Ki Ts / (z - 1) + Kd (1 - a) / Ts (z - 1) / (z - a)) / b

The PD (:mod:`servogantry.controllers.pd`) is the same with ``Ki = 0``.
Feed-forward terms do not enter the loop; the clip to ``u_max`` and the
anti-windup are left out (the linear part). The model starts at rest at
``y = 0``; the estimator takes its first sample as its own history, so the
two agree from the start when ``y_0 = 0``.

The command filters (:mod:`servogantry.controllers.filters`) act on the
law's command: the whole controller from ``y`` to the applied command is
``u = -F(z) C(z) y``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from servogantry.controllers.base import CompiledController, ControlContext, Controller
from servogantry.controllers.filters import SECTION, pack_filters
from servogantry.controllers.pd import KIND as PD_KIND
from servogantry.controllers.pid import KIND as PID_KIND
from servogantry.controllers.velocity import IDEAL, LEVANT
from servogantry.frequency.linear_plant import check_period
from servogantry.lazy import lazy_module
from servogantry.models.base import ParameterError

control = lazy_module("control")  # python-control, imported on first use

INPUT = "y [m]"
OUTPUT = "-u [V]"


def _compiled(controller, ctx) -> CompiledController:
    if isinstance(controller, CompiledController):
        return controller
    if not isinstance(controller, Controller) or controller.kind not in (PID_KIND, PD_KIND):
        raise ParameterError(
            f"controller: must be a PID or PD controller (no linear model of the others), "
            f"got {type(controller).__name__}"
        )
    if not isinstance(ctx, ControlContext):
        raise ParameterError(
            f"ctx: must be a ControlContext (Ts, nominal axis), got {type(ctx).__name__}"
        )
    check_period(ctx.Ts, "ctx.Ts")
    method = controller.velocity.method
    if method == "levant":
        raise ParameterError(
            "controller.velocity.method = 'levant': the Levant differentiator is nonlinear and "
            "has no linear model; use 'lowpass'"
        )
    if method == "ideal":
        raise ParameterError(
            "controller.velocity.method = 'ideal': it reads the true velocity, which a model "
            "driven by the encoder sample cannot represent; use 'lowpass'"
        )
    return controller.compile(ctx)


def pid_model(
    controller, ctx: ControlContext | None = None, command_filters: Sequence = ()
) -> control.StateSpace:
    """Discrete-time linear part of a PID or PD law, ``u_k = -C(z) y_k`` (module docstring).

    Parameters
    ----------
    controller : PID, PD or CompiledController
        The law; its velocity estimator must be ``"lowpass"``. A compiled PID or PD
        (``kind`` 2 or 1) is read as it is.
    ctx : ControlContext
        Control period ``Ts`` [s] and nominal model the law compiles for (unused for a
        compiled controller).
    command_filters : sequence of Notch, LowPass or mappings
        Command filters after the law; given, the result is ``F(z) C(z)``. Default none.

    Returns
    -------
    control.StateSpace
        ``dt = Ts``, input ``"y [m]"``, output ``"-u [V]"``. States: the negated
        integral ``-I`` [m s] (PID only), ``y_{k-1}`` [m], ``v_{k-1}`` [m/s], then the
        filters' memory.
    """
    c = _compiled(controller, ctx)
    p, vp = c.params, c.velocity_params
    method = int(vp[0])
    if method in (LEVANT, IDEAL):
        name = "levant" if method == LEVANT else "ideal"
        raise ParameterError(
            f"controller.velocity.method = {name!r}: no linear model (nonlinear or not "
            f"driven by the encoder); use 'lowpass'"
        )
    if c.kind == PID_KIND:
        b, kp, ki, kd, Ts = p[0], p[1], p[2], p[3], p[5]
    elif c.kind == PD_KIND:
        b, kp, ki, kd, Ts = p[0], p[1], 0.0, p[2], vp[2]
    else:
        raise ParameterError(
            f"controller: {c.name!r} (kind {c.kind}) has no linear model here; PID and PD only"
        )
    a = float(vp[1])
    g = (1.0 - a) / Ts  # v_k = a v_{k-1} + g (y_k - y_{k-1})
    # -u_k = (Kp y_k + Ki J_k + Kd v_k) / b with J = -I, J_{k+1} = J_k + Ts y_k
    A = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, -g, a]])
    B = np.array([[Ts], [1.0], [g]])
    C = np.array([[ki, -kd * g, kd * a]]) / b
    D = np.array([[(kp + kd * g) / b]])
    states = ["-I [m s]", "y_prev [m]", "v_prev [m/s]"]
    if c.kind == PD_KIND:
        A, B, C, states = A[1:, 1:], B[1:], C[:, 1:], states[1:]
    law = control.ss(A, B, C, D, Ts, inputs=[INPUT], outputs=[OUTPUT], states=states, name=c.name)
    filters = _filter_list(command_filters)
    if not filters:
        return law
    chain = filter_chain_model(filters, Ts)
    return _series(law, chain, c.name, OUTPUT)


def _series(first: control.StateSpace, second: control.StateSpace, name: str, output: str):
    """``second(first(.))`` with the states of ``first`` then ``second``, named."""
    A1, B1, C1, D1 = first.A, first.B, first.C, first.D
    A2, B2, C2, D2 = second.A, second.B, second.C, second.D
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.block([[A1, np.zeros((n1, n2))], [B2 @ C1, A2]])
    B = np.vstack([B1, B2 @ D1])
    C = np.hstack([D2 @ C1, C2])
    D = D2 @ D1
    states = list(first.state_labels) + list(second.state_labels)
    return control.ss(
        A,
        B,
        C,
        D,
        first.dt,
        inputs=list(first.input_labels),
        outputs=[output],
        states=states,
        name=name,
    )


def _filter_list(filters) -> list:
    try:
        return list(filters or ())
    except TypeError:
        raise ParameterError(
            f"command_filters: must be a sequence of filters, got {type(filters).__name__}"
        ) from None


def filter_chain_model(filters: Sequence, Ts: float) -> control.StateSpace:
    """The command filter chain as a discrete-time system ``F(z)``, exactly the compiled one.

    Each section of :func:`~servogantry.controllers.filters.pack_filters` is
    ``(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)`` in transposed direct form II
    (its states are the filter memory ``w1, w2``; a first-order section has ``w1``
    only); ``control.tf(model)`` gives the transfer function.

    Parameters
    ----------
    filters : sequence of Notch, LowPass or mappings ``{kind: notch|low-pass, ...}``
        The chain, in order; empty: unity gain.
    Ts : float
        Control period [s]; > 0. Every filter frequency must be below ``1 / (2 Ts)``.

    Returns
    -------
    control.StateSpace
        ``dt = Ts``, input ``"c [V]"`` (the law's command), output ``"u [V]"``.
    """
    Ts = check_period(Ts)
    packed, _ = pack_filters(_filter_list(filters), Ts)
    io = {"inputs": ["c [V]"], "outputs": ["u [V]"]}
    chain = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]], Ts, **io)
    for i in range(int(packed[0])):
        b0, b1, b2, a1, a2 = packed[1 + SECTION * i : 1 + SECTION * (i + 1)]
        if b2 == 0.0 and a2 == 0.0:
            A, B = np.array([[-a1]]), np.array([[b1 - a1 * b0]])
            C, states = np.array([[1.0]]), [f"w1_{i + 1}"]
        else:
            A = np.array([[-a1, 1.0], [-a2, 0.0]])
            B = np.array([[b1 - a1 * b0], [b2 - a2 * b0]])
            C, states = np.array([[1.0, 0.0]]), [f"w1_{i + 1}", f"w2_{i + 1}"]
        section = control.ss(A, B, C, [[b0]], Ts, **io, states=states)
        chain = _series(chain, section, "filters", "u [V]")
    return control.ss(
        chain.A,
        chain.B,
        chain.C,
        chain.D,
        Ts,
        **io,
        states=list(chain.state_labels),
        name="filters",
    )


def scenario_controller_model(scenario, name: str = "pid") -> control.StateSpace:
    """``F(z) C(z)`` of a scenario's controller ``name`` (its gain overrides), compiled for
    its ``Ts`` and nominal model, with its ``command_filters``.

    Parameters
    ----------
    scenario : Scenario
        A :class:`servogantry.simulation.scenario.Scenario`.
    name : str
        ``"pid"`` or ``"pd"``. Default ``"pid"``.

    Returns
    -------
    control.StateSpace
        As :func:`pid_model`.
    """
    axis = scenario.nominal_axis or scenario.axis
    friction = scenario.nominal_friction or scenario.friction
    ctx = ControlContext(Ts=scenario.Ts, axis=axis, friction=friction)
    filters = getattr(scenario, "command_filters", None) or ()
    return pid_model(scenario.controller(name), ctx, filters)


__all__ = ["filter_chain_model", "pid_model", "scenario_controller_model"]
