"""PID plus a fixed-parameter LuGre observer compensator (ablation baseline).

The observer copies eq. (4) driven by the measured velocity,
``z_hat' = v - sigma0 |v|/g(v) z_hat`` (exact exponential update per
sample), and the nominal eq. (5) gives ``F_hat = beta0 z_hat + beta1
z_hat' + sigma2(v) v + F0``; ``F_hat / M`` is added to the PID of :mod:`pid`.
The nominal model's direction-dependent terms are copied as the plant has
them (docs/theory.md section 2): ``g`` of eq. (6) with ``Fc_neg, Fs_neg``
and the viscous ``sigma2_neg`` for ``v < 0``; the constant offset ``F0`` is
fed forward in full, at rest too.

Packed params: the PID layout, then ``[M, sigma0, beta0, beta1, Fc, Fs, vs,
sigma2, F0, Fc_neg, Fs_neg, sigma2_neg]``; state ``[I, z_hat]``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import ClassVar

import numba as nb
import numpy as np

from servogantry.compiled import HOT
from servogantry.controllers import pid
from servogantry.controllers.base import ControlContext
from servogantry.controllers.filters import WINDOW_DOCS
from servogantry.controllers.pid import PID, pid_law
from servogantry.models.base import ParameterError
from servogantry.models.friction import LuGre

KIND = 5
SIGNALS = ("integral", "z_hat", "friction_estimate")
_P = 9  # offset of the observer parameters
#: Names of the packed parameters and of the state (generated C struct fields).
LAYOUT = (*pid.LAYOUT, "M", "sigma0", "beta0", "beta1", "Fc", "Fs", "vs", "sigma2",
          "F0", "Fc_neg", "Fs_neg", "sigma2_neg")  # fmt: skip
STATE_LAYOUT = ("integral", "u_low", "u_high", "z_hat")
#: Index of ``u_low`` in the state (``u_high`` follows), as in :mod:`~servogantry.controllers.pid`.
WINDOW = 1
assert LAYOUT.index("M") == _P and LAYOUT.index("sigma2_neg") == _P + 11
#: What each packed entry is: description [unit], equation of docs/theory.md.
FIELD_DOCS = pid.FIELD_DOCS | {
    "M": "nominal moving mass [kg], eq. (1)",
    "sigma0": "nominal bristle stiffness in the state equation [N/m], eq. (4)",
    "beta0": "nominal bristle stiffness [N/m], eq. (5)",
    "beta1": "nominal bristle damping [N s/m], eq. (5)",
    "Fc": "nominal Coulomb force [N], eq. (6)",
    "Fs": "nominal static force [N], eq. (6)",
    "vs": "nominal Stribeck velocity [m/s], eq. (6)",
    "sigma2": "nominal viscous friction coefficient [N s/m], eq. (5)",
    "F0": "nominal constant friction offset, fed forward [N], eq. (5)",
    "Fc_neg": "nominal Coulomb force for v < 0 [N], eq. (6)",
    "Fs_neg": "nominal static force for v < 0 [N], eq. (6)",
    "sigma2_neg": "nominal viscous friction coefficient for v < 0 [N s/m], eq. (5)",
    **WINDOW_DOCS,
    "z_hat": "observed bristle deflection z_hat [m], eq. (4)",
    "friction_estimate": "F_hat = beta0 z_hat + beta1 z_hat' + sigma2 v + F0 [N], eq. (5)",
}


@nb.njit(**HOT)
def pid_lugre_step(p, s, y, v, t, ref, sig):
    """PID + LuGre observer compensation [V]; logs I, z_hat [m], F_hat [N]."""
    sigma0 = p[_P + 1]
    w = v / p[_P + 6]
    # eq. (6) and the viscous coefficient of the direction of v
    if v < 0.0:
        g = p[_P + 9] + (p[_P + 10] - p[_P + 9]) * math.exp(-(w * w))
        sigma2 = p[_P + 11]
    else:
        g = p[_P + 4] + (p[_P + 5] - p[_P + 4]) * math.exp(-(w * w))
        sigma2 = p[_P + 7]
    a = sigma0 * abs(v) / g
    zdot = v - a * s[3]
    f_hat = p[_P + 2] * s[3] + p[_P + 3] * zdot + sigma2 * v + p[_P + 8]
    u, _ = pid_law(p, s, y, v, ref, f_hat / p[_P])
    sig[0] = s[0]
    sig[1] = s[3]
    sig[2] = f_hat
    # exact update of the linear-in-z observer over one period
    Ts = p[5]
    if a * Ts > 1e-12:
        decay = math.exp(-a * Ts)
        s[3] = decay * s[3] + (1.0 - decay) / a * v
    else:
        s[3] += Ts * v
    return u


class PIDLuGre(PID):
    """PID (see :class:`PID`) plus nominal LuGre friction compensation.

    Uses the controller's nominal friction model (must be LuGre) and mass:
    its direction-dependent ``Fc_neg``, ``Fs_neg``, ``sigma2_neg`` in the
    observer and ``F_hat``, its offset ``F0`` fed forward (module docstring).
    """

    name: ClassVar[str] = "pid-lugre"
    kind: ClassVar[int] = KIND
    kernel: ClassVar[Callable] = staticmethod(pid_lugre_step)

    def _pack(self, ctx: ControlContext):
        f = ctx.friction
        if not isinstance(f, LuGre):
            raise ParameterError("pid-lugre: the nominal friction model must be LuGre")
        params = [
            *self.pack_pid(ctx),
            ctx.axis.M,
            f.sigma0,
            f.beta0,
            f.beta1,
            f.Fc,
            f.Fs,
            f.vs,
            f.sigma2,
            f.F0,
            f.resolved("Fc_neg"),
            f.resolved("Fs_neg"),
            f.resolved("sigma2_neg"),
        ]
        return params, np.zeros(4), SIGNALS
