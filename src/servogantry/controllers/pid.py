"""PID with feed-forward and conditional-integration anti-windup (docs/theory.md section 9).

``u = (Kp e_r + Ki I + Kd (yd' - v) + ff) / b``, ``e_r = yd - y``, where ``ff``
is ``yd''`` (acceleration feed-forward) plus ``a1 yd'`` (velocity
feed-forward) when enabled. The derivative acts on the velocity estimate,
whose low-pass (``velocity.cutoff_hz``) is the derivative filter. The
integrator ``I += Ts e_r`` runs after ``u`` is formed and freezes while ``u``
is clipped.

Packed params ``[b, Kp, Ki, Kd, u_max, Ts, ff_acc, ff_vel, a1]``; state ``[I, u_low,
u_high]`` (the clip window, :mod:`servogantry.controllers.filters`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numba as nb
import numpy as np
from pydantic import Field

from servogantry.compiled import HOT
from servogantry.controllers.base import ControlContext, Controller
from servogantry.controllers.filters import WINDOW_DOCS

KIND = 2
SIGNALS = ("integral",)
#: Names of the packed parameters and of the state (generated C struct fields).
LAYOUT = ("b", "Kp", "Ki", "Kd", "u_max", "Ts", "ff_acc", "ff_vel", "a1")
STATE_LAYOUT = ("integral", "u_low", "u_high")
#: Index of ``u_low`` in the state (``u_high`` follows): the clip window (controllers.filters).
WINDOW = 1
#: What each packed entry is: description [unit], equation of docs/theory.md.
FIELD_DOCS = {
    "b": "nominal input gain K_F K_u / M [m/(s^2 V)], eq. (2)",
    "Kp": "proportional gain on e_r = yd - y [1/s^2], s. 9",
    "Ki": "integral gain [1/s^3], s. 9",
    "Kd": "derivative gain on yd' - v [1/s], s. 9",
    "u_max": "command clip |u| <= u_max; the integrator freezes while clipped [V], s. 9",
    "Ts": "control period of the integrator I += Ts e_r [s], s. 8",
    "ff_acc": "1: add the acceleration feed-forward yd'' [-], s. 9",
    "ff_vel": "1: add the velocity feed-forward a1 yd' [-], s. 9",
    "a1": "nominal a1 = C/M of the velocity feed-forward [1/s], eq. (2)",
    "integral": "integral I of e_r = yd - y [m s], s. 9",
    **WINDOW_DOCS,
}


@nb.njit(**HOT)
def pid_law(p, s, y, v, ref, extra):
    """PID + feed-forward command [V] with ``extra`` [m/s^2] added before 1/b;
    updates the integrator unless clipped to the window ``[s[1], s[2]]``
    (``+-u_max`` without command filters). Returns (u, clipped)."""
    er = ref[0] - y
    uu = (
        p[1] * er + p[2] * s[0] + p[3] * (ref[1] - v) + p[6] * ref[2] + p[7] * p[8] * ref[1] + extra
    ) / p[0]
    u = min(max(uu, s[1]), s[2])  # the window [-u_max, u_max] (controllers.filters)
    clipped = u != uu
    if not clipped:
        s[0] += p[5] * er
    return u, clipped


@nb.njit(**HOT)
def pid_step(p, s, y, v, t, ref, sig):
    """PID step kernel [V]; logs the integral of the error [m s]."""
    u, _ = pid_law(p, s, y, v, ref, 0.0)
    sig[0] = s[0]
    return u


class PID(Controller):
    """PID tuned by pole placement: triple pole at ``-w`` on ``x'' = b u``.

    ``Kd = 3 w``, ``Kp = 3 w^2``, ``Ki = w^3`` unless given explicitly.

    Parameters
    ----------
    bandwidth_hz : float
        ``w / 2 pi`` [Hz]; > 0. Default 40 Hz.
    kp, ki, kd : float, optional
        Explicit gains [1/s^2], [1/s^3], [1/s] (override the bandwidth).
    acceleration_feedforward : bool
        Add ``yd''`` (default True).
    velocity_feedforward : bool
        Add ``a1 yd'`` (nominal viscous term; default False).
    velocity : VelocityEstimator
        Velocity estimator; its low-pass is the derivative filter.
    """

    name: ClassVar[str] = "pid"
    kind: ClassVar[int] = KIND
    kernel: ClassVar[Callable] = staticmethod(pid_step)
    bandwidth_hz: float = Field(40.0, gt=0, description="triple-pole frequency [Hz]")
    kp: float | None = Field(None, gt=0, description="proportional gain [1/s^2]")
    ki: float | None = Field(None, ge=0, description="integral gain [1/s^3]")
    kd: float | None = Field(None, ge=0, description="derivative gain [1/s]")
    acceleration_feedforward: bool = True
    velocity_feedforward: bool = False

    def gains(self) -> tuple[float, float, float]:
        """``(Kp, Ki, Kd)`` after applying the bandwidth rule and overrides."""
        w = 2.0 * np.pi * self.bandwidth_hz
        kp = self.kp if self.kp is not None else 3.0 * w * w
        ki = self.ki if self.ki is not None else w**3
        kd = self.kd if self.kd is not None else 3.0 * w
        return kp, ki, kd

    def pack_pid(self, ctx: ControlContext) -> list[float]:
        kp, ki, kd = self.gains()
        a = ctx.axis
        return [
            a.b,
            kp,
            ki,
            kd,
            a.u_max,
            ctx.Ts,
            float(self.acceleration_feedforward),
            float(self.velocity_feedforward),
            a.a1,
        ]

    def _pack(self, ctx: ControlContext):
        return self.pack_pid(ctx), np.zeros(3), SIGNALS
