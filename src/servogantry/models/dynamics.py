"""Beyond the rigid body: a two-mass stage, further modes and actuator dynamics.

Eqs. (1)-(3) describe one rigid mass. A real stage has a first resonance
where its load sits on a compliant coupling, further modes above it, and
an amplifier whose current loop lags and whose drive delays the force. All
of it is off by default (:class:`Dynamics()` is the rigid body, and a run
without it takes the rigid plant's compiled loop, bit for bit).

**Two-mass stage** (:class:`TwoMass`). The VCM force ``F``, the axis's
viscous ``C`` and spring ``K``, the friction ``F_f`` and the disturbance
``d`` act on the motor mass ``m1`` (position ``x1``); the load mass ``m2``
(position ``xl``) is coupled to it by a spring ``k`` and a damper ``c``::

    m1 x1'' = F - C x1' - K x1 - F_f(x1', z) + d - k (x1 - xl) - c (x1' - xl')
    m2 xl'' = k (x1 - xl) + c (x1' - xl')

The encoder reads the load (non-collocated, the default) or the motor
(collocated). The coupling mode's resonance is ``sqrt(k (m1 + m2) / (m1
m2)) / 2 pi``; seen from a motor encoder the anti-resonance is ``sqrt(k /
m2) / 2 pi``. ``axis.M`` must equal ``m1 + m2``: it is the rigid-body mass,
and the controllers' nominal model stays that rigid body unless another is
given.

**Further modes** (:class:`Mode`). Each adds a modal coordinate ``q`` driven
by the actuator force and read by the encoder on top of the position::

    q'' + 2 zeta w q' + w^2 q = F / m_modal,    y = x + sum of q

so the force-to-encoder response gains ``1 / (m_modal (s^2 + 2 zeta w s +
w^2))``; ``w = 2 pi frequency_hz``. A smaller modal mass is a stronger mode.

**Actuator** (:class:`Actuator`). A first-order force lag ``T F' = K_F K_u
u(t - delay) - F`` with ``T = 1 / (2 pi bandwidth_hz)`` (the current loop's
closed-loop bandwidth), and a transport delay of the command [s] (any value:
a fraction of a period switches the held command inside the period).

Packed layout (``Dynamics.to_array``, read by
:mod:`servogantry.models.flexible_plant`)::

    [two_mass, m1, m2, k, c, encoder_on_load, lag, T, delay_samples,
     delay_fraction, n_modes, (w, 2 zeta w, 1 / m_modal) per mode]
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from servogantry.models.base import ParameterError, Params

#: Most further modes (the compiled state holds two entries per mode).
MAX_MODES = 8
#: Packed entries before the modes.
HEADER = 11
#: Rows of the extended plant state before the modes: motor position and
#: velocity, bristle deflection, load position and velocity, actuator force.
BASE_STATES = 6


class TwoMass(Params):
    """Motor mass and load mass on a compliant coupling.

    Give the coupling either as ``stiffness`` and ``damping`` or as the
    mode's ``frequency_hz`` and ``damping_ratio`` (the other pair follows).

    Parameters
    ----------
    motor_mass : float
        ``m1`` [kg], driven by the VCM, carries the friction; > 0.
    load_mass : float
        ``m2`` [kg]; > 0.
    stiffness : float
        Coupling stiffness ``k`` [N/m]; > 0.
    damping : float
        Coupling damping ``c`` [N s/m]; >= 0.
    encoder : {"load", "motor"}
        Where the encoder reads: the load (non-collocated, default) or the motor.
    """

    motor_mass: float = Field(0.8, gt=0, description="motor mass m1 [kg]")
    load_mass: float = Field(0.2, gt=0, description="load mass m2 [kg]")
    stiffness: float = Field(gt=0, le=1e12, description="coupling stiffness k [N/m]")
    damping: float = Field(0.0, ge=0, le=1e9, description="coupling damping c [N s/m]")
    encoder: Literal["load", "motor"] = Field("load", description="encoder location")

    @model_validator(mode="before")
    @classmethod
    def _from_mode(cls, data):
        """``frequency_hz`` and ``damping_ratio`` of the coupling mode instead of
        ``stiffness`` and ``damping``."""
        if not isinstance(data, dict) or not ({"frequency_hz", "damping_ratio"} & set(data)):
            return data
        data = dict(data)
        for given in ("stiffness", "damping"):
            if given in data:
                raise ValueError(
                    f"two_mass: give either stiffness and damping or frequency_hz and "
                    f"damping_ratio, not {given} with them"
                )
        f = data.pop("frequency_hz", None)
        zeta = data.pop("damping_ratio", 0.0)
        m1 = data.get("motor_mass", cls.model_fields["motor_mass"].default)
        m2 = data.get("load_mass", cls.model_fields["load_mass"].default)
        _check_number("two_mass.frequency_hz", f, 0.0, math.inf, "> 0 [Hz]", open_low=True)
        _check_number("two_mass.damping_ratio", zeta, 0.0, 1.0, "in [0, 1)", open_high=True)
        _check_number("two_mass.motor_mass", m1, 0.0, math.inf, "> 0 [kg]", open_low=True)
        _check_number("two_mass.load_mass", m2, 0.0, math.inf, "> 0 [kg]", open_low=True)
        mu = m1 * m2 / (m1 + m2)
        w = 2.0 * math.pi * f
        data["stiffness"] = w * w * mu
        data["damping"] = 2.0 * zeta * math.sqrt(data["stiffness"] * mu)
        return data

    @property
    def total_mass(self) -> float:
        """``m1 + m2`` [kg]: the rigid-body mass."""
        return self.motor_mass + self.load_mass

    @property
    def reduced_mass(self) -> float:
        """``m1 m2 / (m1 + m2)`` [kg]."""
        return self.motor_mass * self.load_mass / self.total_mass

    @property
    def resonance_hz(self) -> float:
        """Undamped coupling mode ``sqrt(k / reduced mass) / 2 pi`` [Hz]."""
        return math.sqrt(self.stiffness / self.reduced_mass) / (2.0 * math.pi)

    @property
    def antiresonance_hz(self) -> float:
        """Anti-resonance seen by a motor encoder, ``sqrt(k / m2) / 2 pi`` [Hz]."""
        return math.sqrt(self.stiffness / self.load_mass) / (2.0 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """``c / (2 sqrt(k reduced mass))`` [-]."""
        return self.damping / (2.0 * math.sqrt(self.stiffness * self.reduced_mass))


class Mode(Params):
    """One further mode: ``q'' + 2 zeta w q' + w^2 q = F / m_modal``.

    Parameters
    ----------
    frequency_hz : float
        Undamped natural frequency ``w / 2 pi`` [Hz]; > 0.
    damping_ratio : float
        ``zeta`` [-]; in [0, 1).
    modal_mass : float
        ``m_modal`` [kg]: the mode's compliance at DC is ``1 / (m_modal w^2)``; > 0.
    """

    frequency_hz: float = Field(gt=0, le=1e7, description="natural frequency [Hz]")
    damping_ratio: float = Field(0.02, ge=0, lt=1, description="damping ratio [-]")
    modal_mass: float = Field(gt=0, le=1e9, description="modal mass [kg]")


class Actuator(Params):
    """Amplifier dynamics between the command and the force: force lag, transport delay.

    Parameters
    ----------
    bandwidth_hz : float, optional
        Current-loop bandwidth [Hz] of the first-order force lag; None (default):
        the force follows the command at once; > 0.
    delay : float
        Transport delay of the command [s]; >= 0, at most 0.1 s. Default 0.
    """

    bandwidth_hz: float | None = Field(None, gt=0, le=1e8, description="force-lag bandwidth [Hz]")
    delay: float = Field(0.0, ge=0, le=0.1, description="transport delay [s]")

    @property
    def is_ideal(self) -> bool:
        """No lag and no delay."""
        return self.bandwidth_hz is None and self.delay == 0.0


class Dynamics(Params):
    """What the stage has beyond the rigid body of eqs. (1)-(3).

    Parameters
    ----------
    two_mass : TwoMass, optional
        Motor and load on a compliant coupling; None (default): one rigid mass.
    modes : sequence of Mode
        Further modes read by the encoder (at most 8); default none.
    actuator : Actuator
        Force lag and transport delay; default none.
    """

    two_mass: TwoMass | None = None
    modes: tuple[Mode, ...] = ()
    actuator: Actuator = Field(default_factory=Actuator)

    @model_validator(mode="after")
    def _few_modes(self) -> Dynamics:
        if len(self.modes) > MAX_MODES:
            raise ValueError(f"modes: {len(self.modes)} given, at most {MAX_MODES}")
        return self

    @property
    def is_rigid(self) -> bool:
        """The rigid body of eqs. (1)-(3) with an ideal actuator (nothing configured)."""
        return self.two_mass is None and not self.modes and self.actuator.is_ideal

    @property
    def n_states(self) -> int:
        """Length of the extended plant state."""
        return BASE_STATES + 2 * len(self.modes)

    def check_axis(self, axis, field: str = "axis") -> None:
        """Refuse an ``axis.M`` that is not ``m1 + m2`` of the two-mass stage."""
        tm = self.two_mass
        if tm is not None and not math.isclose(axis.M, tm.total_mass, rel_tol=1e-9):
            raise ParameterError(
                f"{field}.M = {axis.M:.6g} kg but dynamics.two_mass has motor_mass + "
                f"load_mass = {tm.total_mass:.6g} kg: axis.M is the rigid-body mass, give "
                f"{field}.M = {tm.total_mass:.6g}"
            )

    def require_rigid(self, where: str, fix: str = "remove dynamics") -> None:
        """Refuse anything beyond the rigid body, naming what is set and ``where`` refuses."""
        if self.is_rigid:
            return
        parts = [name for name, on in (("two_mass", self.two_mass is not None),
                                       ("modes", bool(self.modes)),
                                       ("actuator", not self.actuator.is_ideal)) if on]  # fmt: skip
        raise ParameterError(
            f"dynamics ({', '.join(f'dynamics.{p}' for p in parts)}) is not supported by "
            f"{where}, which integrates the rigid body of eqs. (1)-(6): {fix}, or simulate "
            "the flexible stage with servogantry.simulate"
        )

    def fastest_rate(self) -> float:
        """Largest rate of the added dynamics [1/s]: the coupling mode's and the further
        modes' natural frequencies and damping rates, the lag's ``1 / T`` (0 if none)."""
        rates = [0.0]
        tm = self.two_mass
        if tm is not None:
            w = 2.0 * math.pi * tm.resonance_hz
            rates += [w, tm.damping / tm.reduced_mass]
        for m in self.modes:
            w = 2.0 * math.pi * m.frequency_hz
            rates += [w, 2.0 * m.damping_ratio * w]
        if self.actuator.bandwidth_hz is not None:
            rates.append(2.0 * math.pi * self.actuator.bandwidth_hz)
        return max(rates)

    def to_array(self, Ts: float) -> np.ndarray:
        """Pack for control period ``Ts`` [s] (layout in the module docstring)."""
        tm = self.two_mass
        act = self.actuator
        steps = act.delay / Ts
        whole = math.floor(steps + 1e-9)
        fraction = max(0.0, act.delay - whole * Ts)
        if fraction <= 1e-9 * Ts:
            fraction = 0.0
        head = [
            1.0 if tm else 0.0,
            tm.motor_mass if tm else 0.0,
            tm.load_mass if tm else 0.0,
            tm.stiffness if tm else 0.0,
            tm.damping if tm else 0.0,
            1.0 if (tm is None or tm.encoder == "load") else 0.0,
            0.0 if act.bandwidth_hz is None else 1.0,
            0.0 if act.bandwidth_hz is None else 1.0 / (2.0 * math.pi * act.bandwidth_hz),
            float(whole),
            fraction,
            float(len(self.modes)),
        ]
        for m in self.modes:
            w = 2.0 * math.pi * m.frequency_hz
            head += [w, 2.0 * m.damping_ratio * w, 1.0 / m.modal_mass]
        return np.array(head, dtype=np.float64)


def _check_number(field, value, lo, hi, allowed, open_low=False, open_high=False) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        ok = (value > lo if open_low else value >= lo) and (
            value < hi if open_high else value <= hi
        )
    if not ok:
        raise ValueError(f"{field} = {value!r}: must be {allowed}")
