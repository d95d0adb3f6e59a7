"""The industrial drive cascade: position P loop, velocity P/PI loop, delay, clip.

The loop of a servo drive (docs/controllers.md, "cascade"), one sample at ``t_k``:

- position loop (P): velocity demand ``v_d = Kp (yd - y) + k_v yd'``
  (``Kp = position_gain`` [1/s], ``k_v = velocity_feedforward`` [-]);
- velocity feedback: the controller's velocity estimate ``v`` (encoder
  differences through :class:`~servogantry.controllers.velocity.VelocityEstimator`)
  through a first-order low-pass discretised exactly,
  ``v_f = a v_f + (1 - a) v``, ``a = exp(-2 pi f_v Ts)``
  (``f_v = velocity_filter_hz``);
- velocity loop (P or PI): ``c = Kv (e_v + I / Ti) + k_a yd'' / b`` with
  ``e_v = v_d - v_f``, ``Kv = velocity_gain`` [V s/m], ``Ti =
  velocity_integral_time`` [s] (none: P only, ``I`` stays 0), ``k_a =
  acceleration_feedforward`` [-] and ``b = K_F K_u / M`` the nominal input
  gain; clipped to ``+-u_max`` (and to the filter chain's window,
  :mod:`servogantry.controllers.filters`). Anti-windup by conditional
  integration: ``I += Ts e_v`` only while ``c`` is not clipped;
- output delay: the command returned is the one formed ``n =
  delay_samples`` samples earlier (0 to :data:`MAX_DELAY`; the first ``n``
  samples return 0 V), as a drive's computation and output stage delay it.

Packed params ``[Kp, kff_v, Kv, Ki, a, Ts, kff_a, b, u_max, n]`` (``Ki = 1 /
Ti``, 0 for P only); state ``[v_f, I, u_low, u_high, d1, ..., d8]`` (``d_j``
the command formed ``j`` samples ago).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import ClassVar

import numba as nb
import numpy as np
from pydantic import Field, field_validator

from servogantry.compiled import HOT
from servogantry.controllers.base import ControlContext, Controller
from servogantry.controllers.filters import WINDOW_DOCS
from servogantry.models.base import ParameterError

KIND = 6
#: Longest output delay [samples].
MAX_DELAY = 8
#: Most the default velocity-loop bandwidth may be [Hz] (fast sample rates).
MAX_DEFAULT_BANDWIDTH_HZ = 100.0
#: Phase lag [rad] the default velocity-loop crossover may lose to the sample delays
#: (``w_v (n + 1) Ts``: the output delay, the hold and the encoder difference).
DELAY_PHASE_BUDGET = 0.3
#: Default velocity filter corner over the velocity-loop bandwidth [-].
FILTER_RATIO = 5.0
#: Default ``w_v Ti`` [-]: the PI zero a factor 4 below the velocity-loop crossover.
INTEGRAL_RATIO = 4.0
#: Default velocity-loop bandwidth over the position gain [-].
POSITION_RATIO = 4.0

SIGNALS = ("velocity_demand", "velocity_filtered", "velocity_integral")
#: Names of the packed parameters and of the state (generated C struct fields).
LAYOUT = ("Kp", "kff_v", "Kv", "Ki", "a", "Ts", "kff_a", "b", "u_max", "n")
_KP, _KFFV, _KV, _KI, _A, _TS, _KFFA, _B, _UMAX, _N = range(len(LAYOUT))
STATE_LAYOUT = ("v_f", "integral", "u_low", "u_high",
                "d1", "d2", "d3", "d4", "d5", "d6", "d7", "d8")  # fmt: skip
_VF, _I, _ULO, _UHI, _D1, _D2, _D3, _D4, _D5, _D6, _D7, _D8 = range(len(STATE_LAYOUT))
assert len(STATE_LAYOUT) == 4 + MAX_DELAY
#: Index of ``u_low`` in the state (``u_high`` follows): the clip window (controllers.filters).
WINDOW = _ULO
#: What each packed entry is: description [unit] (docs/controllers.md, cascade).
FIELD_DOCS = {
    "Kp": "position-loop gain: v_d = Kp (yd - y) + kff_v yd' [1/s]",
    "kff_v": "velocity feed-forward factor on yd' [-]",
    "Kv": "velocity-loop gain: c = Kv (v_d - v_f + Ki I) [V s/m]",
    "Ki": "velocity-loop integral gain 1 / Ti (0: P only) [1/s]",
    "a": "velocity filter pole a = exp(-2 pi f_v Ts) of v_f = a v_f + (1 - a) v [-]",
    "Ts": "control period of the integrator I += Ts (v_d - v_f) [s]",
    "kff_a": "acceleration feed-forward factor on yd'' / b [-]",
    "b": "nominal input gain K_F K_u / M [m/(s^2 V)], eq. (2)",
    "u_max": "command clip |c| <= u_max; the integrator freezes while clipped [V]",
    "n": "output delay: the command formed n samples earlier is returned [samples]",
    "v_f": "low-pass filtered velocity v_f [m/s]",
    "integral": "integral I of the velocity error v_d - v_f [m]",
    **WINDOW_DOCS,
    **{f"d{j}": f"command formed {j} sample(s) ago [V]" for j in range(1, MAX_DELAY + 1)},
    "velocity_demand": "velocity demand v_d of the position loop [m/s]",
    "velocity_filtered": "filtered velocity v_f fed back to the velocity loop [m/s]",
    "velocity_integral": "integral I of the velocity error [m]",
}


@nb.njit(**HOT)
def delayed_command(s, n, c):
    """The command formed ``n`` samples ago (``c`` itself for ``n = 0``) [V];
    shifts the delay line ``d1..d8`` of state ``s`` by one sample, ``d1 = c``. Written
    out entry by entry: the C translator's subset has no loops nor variable indices."""
    out = c
    if n > 7.5:
        out = s[_D8]
    elif n > 6.5:
        out = s[_D7]
    elif n > 5.5:
        out = s[_D6]
    elif n > 4.5:
        out = s[_D5]
    elif n > 3.5:
        out = s[_D4]
    elif n > 2.5:
        out = s[_D3]
    elif n > 1.5:
        out = s[_D2]
    elif n > 0.5:
        out = s[_D1]
    s[_D8] = s[_D7]
    s[_D7] = s[_D6]
    s[_D6] = s[_D5]
    s[_D5] = s[_D4]
    s[_D4] = s[_D3]
    s[_D3] = s[_D2]
    s[_D2] = s[_D1]
    s[_D1] = c
    return out


@nb.njit(**HOT)
def cascade_step(p, s, y, v, t, ref, sig):
    """Drive cascade step kernel [V] (module docstring); logs v_d [m/s], v_f [m/s], I [m]."""
    vd = p[_KP] * (ref[0] - y) + p[_KFFV] * ref[1]
    vf = p[_A] * s[_VF] + (1.0 - p[_A]) * v
    s[_VF] = vf
    ev = vd - vf
    cc = p[_KV] * (ev + p[_KI] * s[_I]) + p[_KFFA] * ref[2] / p[_B]
    lo = max(s[_ULO], -p[_UMAX])
    hi = min(s[_UHI], p[_UMAX])
    c = min(max(cc, lo), hi)
    if c == cc:  # conditional integration: frozen while clipped (anti-windup)
        s[_I] += p[_TS] * ev
    sig[0] = vd
    sig[1] = vf
    sig[2] = s[_I]
    return delayed_command(s, p[_N], c)


class Cascade(Controller):
    """The industrial drive cascade: position P, velocity P/PI on a filtered velocity.

    The law is the module docstring's. Gains left unset are designed from the
    nominal axis and the control period (docs/controllers.md): the
    velocity-loop crossover ``w_v = 2 pi bandwidth_hz``, by default
    ``min(2 pi 100 Hz, 0.3 / ((n + 1) Ts))`` (at most 0.3 rad of phase lost
    to the delays); ``Kv = w_v M / (K_F K_u)``, ``Ti = 4 / w_v``, ``f_v = 5
    bandwidth_hz`` (below the Nyquist frequency), ``Kp = w_v / 4``. Give a
    drive's own settings explicitly to replay it.

    Parameters
    ----------
    bandwidth_hz : float, optional
        Velocity-loop design bandwidth ``w_v / 2 pi`` [Hz]; > 0. Default: the
        rule above.
    position_gain : float, optional
        Position-loop gain ``Kp`` [1/s] (velocity demand per position error); > 0.
    velocity_gain : float, optional
        Velocity-loop gain ``Kv`` [V s/m] (volts per velocity error); > 0.
    velocity_integral_time : float, optional
        Velocity-loop integral time ``Ti`` [s]; >= 0; 0 or None with
        ``velocity_gain`` given: P only. Default with designed gains ``4 / w_v``.
    velocity_filter_hz : float, optional
        Corner of the first-order low-pass on the fed-back velocity [Hz]; > 0
        and below the Nyquist frequency ``1 / (2 Ts)``. Default ``5
        bandwidth_hz``, at most ``1 / (4 Ts)``.
    velocity_feedforward : float
        Factor on ``yd'`` added to the velocity demand [-]; in [0, 2]. Default 1.
    acceleration_feedforward : float
        Factor on ``yd'' / b`` added to the command [-]; in [0, 2]. Default 0.
    delay_samples : int
        Output delay [samples]; 0 to 8. Default 1.
    u_max : float, optional
        Command clip [V]; > 0. Default the nominal axis's ``u_max``.
    velocity : VelocityEstimator
        The velocity ``v`` the filter acts on (default backward difference +
        2 kHz low-pass).
    """

    name: ClassVar[str] = "cascade"
    kind: ClassVar[int] = KIND
    kernel: ClassVar[Callable] = staticmethod(cascade_step)
    bandwidth_hz: float | None = Field(
        None, gt=0, description="velocity-loop design bandwidth [Hz]"
    )
    position_gain: float | None = Field(None, gt=0, description="position-loop gain Kp [1/s]")
    velocity_gain: float | None = Field(None, gt=0, description="velocity-loop gain Kv [V s/m]")
    velocity_integral_time: float | None = Field(
        None, ge=0, description="velocity-loop integral time Ti [s] (0: P only)"
    )
    velocity_filter_hz: float | None = Field(
        None, gt=0, description="velocity low-pass corner [Hz]"
    )
    velocity_feedforward: float = Field(1.0, ge=0, le=2, description="factor on yd' [-]")
    acceleration_feedforward: float = Field(0.0, ge=0, le=2, description="factor on yd''/b [-]")
    delay_samples: int = Field(1, ge=0, le=MAX_DELAY, description="output delay [samples]")
    u_max: float | None = Field(None, gt=0, description="command clip [V]")

    @field_validator("delay_samples", mode="before")
    @classmethod
    def _whole(cls, v):
        # a whole float (YAML 2.0, JSON, --set) is the integer
        if isinstance(v, float) and v.is_integer():
            return int(v)
        if isinstance(v, float):
            raise ValueError(f"must be a whole number of samples, 0 to {MAX_DELAY}")
        return v

    def design_bandwidth_hz(self, Ts: float) -> float:
        """The velocity-loop bandwidth [Hz]: ``bandwidth_hz`` or the default rule."""
        if self.bandwidth_hz is not None:
            return self.bandwidth_hz
        w = min(2.0 * math.pi * MAX_DEFAULT_BANDWIDTH_HZ,
                DELAY_PHASE_BUDGET / ((self.delay_samples + 1) * Ts))  # fmt: skip
        return w / (2.0 * math.pi)

    def cascade_gains(self, ctx: ControlContext) -> dict[str, float]:
        """The gains in use for ``ctx``: ``position_gain`` [1/s], ``velocity_gain``
        [V s/m], ``velocity_integral_time`` [s] (0: P only), ``velocity_filter_hz``
        [Hz], after the design rule (class docstring) and the explicit values."""
        w = 2.0 * math.pi * self.design_bandwidth_hz(ctx.Ts)
        a = ctx.axis
        ti = self.velocity_integral_time
        if ti is None:
            ti = INTEGRAL_RATIO / w if self.velocity_gain is None else 0.0
        fv = self.velocity_filter_hz
        if fv is None:
            fv = min(FILTER_RATIO * w / (2.0 * math.pi), 0.25 / ctx.Ts)
        return {
            "position_gain": self.position_gain or w / POSITION_RATIO,
            "velocity_gain": self.velocity_gain or w * a.M / (a.K_F * a.K_u),
            "velocity_integral_time": ti,
            "velocity_filter_hz": fv,
        }

    def _pack(self, ctx: ControlContext):
        g = self.cascade_gains(ctx)
        nyquist = 0.5 / ctx.Ts
        if not g["velocity_filter_hz"] < nyquist:
            raise ParameterError(
                f"cascade.velocity_filter_hz = {g['velocity_filter_hz']:g} Hz: must be in "
                f"(0, {nyquist:g}) Hz, below the Nyquist frequency (Ts = {ctx.Ts:g} s)"
            )
        ti = g["velocity_integral_time"]
        params = [
            g["position_gain"],
            self.velocity_feedforward,
            g["velocity_gain"],
            1.0 / ti if ti > 0.0 else 0.0,
            math.exp(-2.0 * math.pi * g["velocity_filter_hz"] * ctx.Ts),
            ctx.Ts,
            self.acceleration_feedforward,
            ctx.axis.b,
            self.u_max if self.u_max is not None else ctx.axis.u_max,
            float(self.delay_samples),
        ]
        return params, np.zeros(len(STATE_LAYOUT)), SIGNALS
