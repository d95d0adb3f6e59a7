"""Proportional-derivative controller with acceleration feed-forward.

``u = (yd'' + Kp (yd - y) + Kd (yd' - v)) / b``, clipped at ``u_max``; ``b``
is the nominal input gain of eq. (2). Packed params ``[b, Kp, Kd, u_max]``.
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

KIND = 1
#: Names of the packed parameters and of the state (generated C struct fields).
LAYOUT = ("b", "Kp", "Kd", "u_max")
STATE_LAYOUT = ("u_low", "u_high")
#: Index of ``u_low`` in the state: the clip window (controllers.filters).
WINDOW = 0
SIGNALS = ()
#: What each packed entry is: description [unit], equation of docs/theory.md.
FIELD_DOCS = {
    "b": "nominal input gain K_F K_u / M [m/(s^2 V)], eq. (2)",
    "Kp": "proportional gain w^2 [1/s^2]",
    "Kd": "derivative gain 2 zeta w [1/s]",
    "u_max": "command clip |u| <= u_max [V], eq. (2)",
    **WINDOW_DOCS,
}


@nb.njit(**HOT)
def pd_step(p, s, y, v, t, ref, sig):
    """PD law with acceleration feed-forward [V]."""
    u = (ref[2] + p[1] * (ref[0] - y) + p[2] * (ref[1] - v)) / p[0]
    return min(max(u, s[0]), s[1])  # the window [-u_max, u_max] (controllers.filters)


class PD(Controller):
    """PD with acceleration feed-forward, poles at a double root ``-w``.

    Parameters
    ----------
    bandwidth_hz : float
        Design bandwidth ``w / 2 pi`` [Hz]: ``Kp = w^2``, ``Kd = 2 zeta w``; > 0.
    damping : float
        Damping ratio ``zeta`` [-]; > 0.
    velocity : VelocityEstimator
        Velocity estimator (see :class:`Controller`).
    """

    name: ClassVar[str] = "pd"
    kind: ClassVar[int] = KIND
    kernel: ClassVar[Callable] = staticmethod(pd_step)
    bandwidth_hz: float = Field(40.0, gt=0, description="design bandwidth [Hz]")
    damping: float = Field(1.0, gt=0, description="damping ratio [-]")

    def _pack(self, ctx: ControlContext):
        w = 2.0 * np.pi * self.bandwidth_hz
        params = [ctx.axis.b, w * w, 2.0 * self.damping * w, ctx.axis.u_max]
        return params, np.zeros(2), ()
