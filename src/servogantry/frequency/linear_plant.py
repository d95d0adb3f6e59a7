"""Linear models of a stage for design: python-control systems from the command
``u`` [V] to the encoder reading ``y`` [m].

The plant of :mod:`servogantry.models.dynamics` (rigid body of eqs. (1)-(3),
or a two-mass stage, further modes, actuator lag and delay) with its
friction linearised for one regime (``regime``):

- ``"sliding"``: steady motion at a speed ``v0`` well above the Stribeck
  velocity ``vs`` (positive: the direction of ``sigma2``, not ``sigma2_neg``).
  The LuGre force adds ``sigma2 v`` to the viscous term and
  its bristle perturbation decays (uncontrollable from ``u``, left out):
  ``a1 = (C + sigma2) / M``. For the static maps (Stribeck, Coulomb +
  viscous) the same: their viscous part ``sigma2`` only (the slope of
  ``g(v)`` vanishes for ``v0 >> vs``; the constant Coulomb level is a bias,
  not a dynamic).
- ``"presliding"``: about ``z = 0``, ``v = 0`` with a dynamic model (LuGre,
  Dahl): ``z' = v``, ``F_f = beta0 z + beta1 z' + sigma2 v``, a spring
  ``beta0`` and a damper ``beta1 + sigma2`` in parallel with the axis's
  ``K`` and ``C`` (``sigma2`` here the mean of ``sigma2`` and ``sigma2_neg``,
  the first harmonic of an asymmetric viscous term through ``v = 0``). A
  static map has no presliding (refused). The friction's constant offset
  ``F0`` and the Coulomb levels are biases, not dynamics.

Friction, the axis's ``C`` and ``K`` act on the motor mass of a two-mass
stage. States of the continuous model: ``x1, x1'`` (rigid body or motor),
``xl, xl'`` (load, two-mass stage), ``F`` (force lag), ``q_i, q_i'``
(further modes), then the Pade states of the transport delay.

:func:`discrete_plant_model` is exact for a control period ``Ts``: the
command held over each period (zero-order hold), the fractional part of the
delay switching the held command inside the period, the whole-sample part
and the encoder's ``Sensor.delay_samples`` as ``z^-1`` factors. It maps the
command ``u_k`` the controller computes at ``t_k`` to the encoder sample it
reads at ``t_k`` (no feed-through): what a sampled frequency-response
measurement of the simulator sees, without quantisation and noise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.linalg import expm

from servogantry.lazy import lazy_module
from servogantry.models.base import ParameterError
from servogantry.models.dynamics import Dynamics
from servogantry.models.friction import FrictionModel
from servogantry.models.parameters import Axis, Sensor

control = lazy_module("control")  # python-control, imported on first use

#: Friction linearisations of :func:`plant_model`.
REGIMES = ("sliding", "presliding")
#: Highest Pade order accepted (higher ones are ill-conditioned).
MAX_PADE_ORDER = 10
INPUT = "u [V]"
OUTPUT = "y [m]"

# indices into the packed friction array (servogantry.models.friction)
_KIND, _BETA0, _BETA1, _SIGMA2, _SIGMA2_NEG = 0, 2, 3, 7, 11
# packed dynamics (Dynamics.to_array): whole delay samples, fractional delay [s]
_DELAY_WHOLE, _DELAY_FRACTION = 8, 9


def _check_inputs(axis, friction, dynamics, regime) -> Dynamics:
    if not isinstance(axis, Axis):
        raise ParameterError(f"axis: must be an Axis, got {type(axis).__name__}")
    if friction is not None and not isinstance(friction, FrictionModel):
        raise ParameterError(
            f"friction: must be a friction model (LuGre, Dahl, Stribeck, CoulombViscous) or "
            f"None, got {type(friction).__name__}"
        )
    if regime not in REGIMES:
        raise ParameterError(f"regime = {regime!r}: must be one of {', '.join(REGIMES)}")
    if friction is not None and regime == "presliding" and not friction.is_dynamic:
        raise ParameterError(
            f"regime = 'presliding': friction {type(friction).__name__} is a static map of "
            f"velocity with no presliding; use a dynamic model (LuGre, Dahl) or 'sliding'"
        )
    if dynamics is None:
        dynamics = Dynamics()
    elif isinstance(dynamics, Mapping):
        dynamics = Dynamics.from_dict(dict(dynamics))
    elif not isinstance(dynamics, Dynamics):
        raise ParameterError(
            f"dynamics: must be a Dynamics, a mapping or None, got {type(dynamics).__name__}"
        )
    dynamics.check_axis(axis)
    return dynamics


def _friction_terms(friction: FrictionModel | None, regime: str) -> tuple[float, float]:
    """Linearised friction ``(stiffness [N/m], damping [N s/m])`` on the (motor) mass.

    Sliding is taken in the positive direction (``sigma2``, the frequency-response
    experiment's traverse); presliding swings through ``v = 0``, where the first
    harmonic of ``sigma2(v) v`` is the mean of ``sigma2`` and ``sigma2_neg`` (the same
    value for a symmetric model). The offset ``F0`` is a constant force: a bias, not
    a dynamic."""
    if friction is None:
        return 0.0, 0.0
    fp = friction.to_array()
    if regime == "sliding":
        return 0.0, float(fp[_SIGMA2])
    return float(fp[_BETA0]), float(fp[_BETA1] + 0.5 * (fp[_SIGMA2] + fp[_SIGMA2_NEG]))


def _core_matrices(axis: Axis, friction, dynamics: Dynamics, regime: str):
    """``(A, B, C, state names)`` of the delay-free continuous plant, input ``u`` [V]."""
    k_f, c_f = _friction_terms(friction, regime)
    stiff = axis.K + k_f
    damp = axis.C + c_f
    gain = axis.K_F * axis.K_u
    tm = dynamics.two_mass
    lag = dynamics.actuator.bandwidth_hz
    names = ["x1 [m]", "x1' [m/s]"]
    if tm is not None:
        names += ["xl [m]", "xl' [m/s]"]
    i_force = len(names)
    if lag is not None:
        names.append("F [N]")
    i_modes = len(names)
    for i in range(len(dynamics.modes)):
        names += [f"q{i + 1} [m]", f"q{i + 1}' [m/s]"]
    n = len(names)
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    C = np.zeros((1, n))
    # the actuator force F as a row over (state, input): lagged state or K_F K_u u
    f_state = np.zeros(n)
    f_input = 0.0
    if lag is not None:
        T = 1.0 / (2.0 * math.pi * lag)
        A[i_force, i_force] = -1.0 / T
        B[i_force, 0] = gain / T
        f_state[i_force] = 1.0
    else:
        f_input = gain
    m1 = tm.motor_mass if tm is not None else axis.M
    A[0, 1] = 1.0
    A[1, 0] = -stiff / m1
    A[1, 1] = -damp / m1
    A[1] += f_state / m1
    B[1, 0] += f_input / m1
    if tm is not None:
        k, c, m2 = tm.stiffness, tm.damping, tm.load_mass
        A[1, 0] -= k / m1
        A[1, 1] -= c / m1
        A[1, 2] += k / m1
        A[1, 3] += c / m1
        A[2, 3] = 1.0
        A[3, 0], A[3, 1], A[3, 2], A[3, 3] = k / m2, c / m2, -k / m2, -c / m2
        C[0, 2 if tm.encoder == "load" else 0] = 1.0
    else:
        C[0, 0] = 1.0
    for i, mode in enumerate(dynamics.modes):
        j = i_modes + 2 * i
        w = 2.0 * math.pi * mode.frequency_hz
        A[j, j + 1] = 1.0
        A[j + 1, j] = -w * w
        A[j + 1, j + 1] = -2.0 * mode.damping_ratio * w
        A[j + 1] += f_state / mode.modal_mass
        B[j + 1, 0] += f_input / mode.modal_mass
        C[0, j] = 1.0
    return A, B, C, names


def check_period(Ts, field: str = "Ts") -> float:
    """``Ts`` as a float, or :class:`ParameterError` naming ``field`` unless finite and > 0."""
    number = isinstance(Ts, int | float | np.floating) and not isinstance(Ts, bool)
    if not (number and math.isfinite(Ts) and Ts > 0):
        raise ParameterError(f"{field} = {Ts!r}: must be a finite number > 0 [s]")
    return float(Ts)


def _check_order(pade_order) -> int:
    if isinstance(pade_order, bool) or not isinstance(pade_order, int | np.integer):
        raise ParameterError(f"pade_order = {pade_order!r}: must be an integer in [0, 10]")
    if not 0 <= pade_order <= MAX_PADE_ORDER:
        raise ParameterError(
            f"pade_order = {pade_order!r}: must be in [0, {MAX_PADE_ORDER}] (0 drops the delay)"
        )
    return int(pade_order)


def plant_model(
    axis: Axis,
    friction: FrictionModel | None,
    dynamics: Dynamics | Mapping | None = None,
    regime: str = "sliding",
    pade_order: int = 3,
) -> control.StateSpace:
    """Continuous-time linearised plant from the command ``u`` [V] to the encoder reading [m].

    Parameters
    ----------
    axis : Axis
        The true stage: mass ``M`` [kg] (``m1 + m2`` with a two-mass stage), ``C``
        [N s/m], ``K`` [N/m], ``K_F`` [N/A], ``K_u`` [A/V].
    friction : FrictionModel or None
        Friction on the (motor) mass, linearised for ``regime``; None: no friction force.
    dynamics : Dynamics, mapping or None
        Two-mass stage, further modes and actuator; None: the rigid body.
    regime : {"sliding", "presliding"}
        Friction linearisation (module docstring). Default ``"sliding"``.
    pade_order : int
        Order of the Pade approximation of the actuator's transport delay; in [0, 10],
        0 drops the delay. Unused without a delay. Default 3.

    Returns
    -------
    control.StateSpace
        Continuous-time system, input ``"u [V]"``, output ``"y [m]"``; states named
        with their units (module docstring).
    """
    dynamics = _check_inputs(axis, friction, dynamics, regime)
    order = _check_order(pade_order)
    A, B, C, names = _core_matrices(axis, friction, dynamics, regime)
    D = np.zeros((1, 1))
    delay = dynamics.actuator.delay
    if delay > 0.0 and order > 0:
        # realised for a unit delay, then scaled in time (H(s delay)): well conditioned
        pade = control.tf2ss(control.tf(*control.pade(1.0, order)))
        n, m = A.shape[0], pade.nstates
        # u -> Pade -> plant: the plant's input is Cd xd + Dd u
        A = np.block([[A, B @ pade.C], [np.zeros((m, n)), pade.A / delay]])
        B = np.vstack([B @ pade.D, pade.B / delay])
        C = np.hstack([C, np.zeros((1, m))])
        names = names + [f"pade{i + 1}" for i in range(m)]
    return control.ss(A, B, C, D, inputs=[INPUT], outputs=[OUTPUT], states=names, name="plant")


def _hold_terms(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^{A h}, int_0^h e^{A s} ds B)`` from one matrix exponential."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A * h
    M[:n, n:] = B * h
    E = expm(M)
    return E[:n, :n], E[:n, n:]


def discrete_plant_model(
    axis: Axis,
    friction: FrictionModel | None,
    dynamics: Dynamics | Mapping | None,
    Ts: float,
    sensor: Sensor | None = None,
    regime: str = "sliding",
) -> control.StateSpace:
    """Exact sampled plant for control period ``Ts``: ``u_k`` [V] to the encoder sample [m].

    The command is held over each period; the actuator delay ``m Ts + r`` (``0 <= r
    < Ts``) applies ``u_{k-m-1}`` over ``[t_k, t_k + r)`` and ``u_{k-m}`` over the rest
    of the period (the split is computed exactly, one extra state holds the previous
    command); the ``m`` whole periods and the encoder's ``delay_samples`` are shift
    registers (``z^-1`` factors). Quantisation and noise are not modelled.

    Parameters
    ----------
    axis, friction, dynamics, regime
        As :func:`plant_model`.
    Ts : float
        Control period [s]; > 0.
    sensor : Sensor, optional
        Encoder; only its ``delay_samples`` enters. None: no encoder delay.

    Returns
    -------
    control.StateSpace
        Discrete-time system (``dt = Ts``), input ``"u [V]"``, output ``"y [m]"``, no
        feed-through: the encoder sample read at ``t_k`` does not depend on ``u_k``.
    """
    Ts = check_period(Ts)
    dynamics = _check_inputs(axis, friction, dynamics, regime)
    if sensor is None:
        delay_samples = 0
    elif isinstance(sensor, Sensor):
        delay_samples = sensor.delay_samples
    else:
        raise ParameterError(f"sensor: must be a Sensor or None, got {type(sensor).__name__}")
    A, B, Cc, names = _core_matrices(axis, friction, dynamics, regime)
    packed = dynamics.to_array(Ts)
    whole, r = int(packed[_DELAY_WHOLE]), float(packed[_DELAY_FRACTION])
    n = A.shape[0]
    has_prev = r > 0.0
    size = n + int(has_prev) + whole + delay_samples
    Ad = np.zeros((size, size))
    Bd = np.zeros((size, 1))
    Cd = np.zeros((1, size))
    i_prev = n
    i_cmd = n + int(has_prev)  # shift register of the whole-period delay
    i_meas = i_cmd + whole  # shift register of the encoder delay
    # the delayed command v_k = u_{k - whole}: the register's last entry, or u itself
    v_col = np.zeros((size, 1))
    if has_prev:
        phi_r, gam_r = _hold_terms(A, B, r)
        phi_rest, gam_rest = _hold_terms(A, B, Ts - r)
        Ad[:n, :n] = phi_rest @ phi_r
        Ad[:n, i_prev] = (phi_rest @ gam_r)[:, 0]
        v_col[:n] = gam_rest
        v_col[i_prev, 0] = 1.0
        names = [*names, "u_prev [V]"]
    else:
        phi, gam = _hold_terms(A, B, Ts)
        Ad[:n, :n] = phi
        v_col[:n] = gam
    if whole == 0:
        Bd += v_col
    else:
        Ad[:, i_cmd + whole - 1] += v_col[:, 0]
        Bd[i_cmd, 0] = 1.0
        for i in range(1, whole):
            Ad[i_cmd + i, i_cmd + i - 1] = 1.0
        names = names + [f"u[k-{i + 1}] [V]" for i in range(whole)]
    if delay_samples:
        Ad[i_meas, :n] = Cc[0]
        for i in range(1, delay_samples):
            Ad[i_meas + i, i_meas + i - 1] = 1.0
        Cd[0, i_meas + delay_samples - 1] = 1.0
        names = names + [f"y[k-{i + 1}] [m]" for i in range(delay_samples)]
    else:
        Cd[0, :n] = Cc[0]
    return control.ss(
        Ad,
        Bd,
        Cd,
        np.zeros((1, 1)),
        Ts,
        inputs=[INPUT],
        outputs=[OUTPUT],
        states=names,
        name="plant",
    )


def scenario_plant_model(
    scenario, discrete: bool = True, regime: str = "sliding", pade_order: int = 3
) -> control.StateSpace:
    """The linearised plant of a scenario's (X) axis: its ``axis``, ``friction``,
    ``dynamics``, and for the discrete model its ``Ts`` and ``sensor``.

    Parameters
    ----------
    scenario : Scenario
        A :class:`servogantry.simulation.scenario.Scenario`.
    discrete : bool
        True (default): :func:`discrete_plant_model` at the scenario's ``Ts``; False:
        :func:`plant_model`.
    regime : {"sliding", "presliding"}
        Friction linearisation. Default ``"sliding"``.
    pade_order : int
        Pade order of the continuous model's delay (unused when ``discrete``).

    Returns
    -------
    control.StateSpace
    """
    dynamics = getattr(scenario, "dynamics", None)
    if discrete:
        return discrete_plant_model(
            scenario.axis, scenario.friction, dynamics, scenario.Ts, scenario.sensor, regime
        )
    return plant_model(scenario.axis, scenario.friction, dynamics, regime, pade_order)


__all__ = [
    "REGIMES",
    "discrete_plant_model",
    "plant_model",
    "scenario_plant_model",
]
