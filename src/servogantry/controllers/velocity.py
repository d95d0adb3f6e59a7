"""Velocity estimation from measured position, shared by all controllers.

Methods (``VelocityEstimator.method``):

- ``"lowpass"`` (default): backward difference ``(y_k - y_{k-1})/Ts`` then a
  first-order low-pass discretised exactly, ``v_k = a v_{k-1} + (1 - a) vraw_k``,
  ``a = exp(-2 pi f_c Ts)`` (docs/theory.md section 8.1).
- ``"levant"``: first-order robust exact differentiator (Levant 1998),
  ``z0' = -1.5 L^(1/2) |z0 - y|^(1/2) sign(z0 - y) + z1``,
  ``z1' = -1.1 L sign(z0 - y)``, Euler at ``Ts``, output ``z0'``; ``L``
  bounds the acceleration ``|y''|`` [m/s^2].
- ``"ideal"``: the true velocity, for analysis only (not measurable).

Packed params ``[method, a, Ts, L]``; state ``[y_prev, v, started, z0]``.
"""

from __future__ import annotations

import math
from typing import Literal

import numba as nb
import numpy as np
from pydantic import Field

from servogantry.compiled import INLINE
from servogantry.models.base import Params

LOWPASS = 0
LEVANT = 1
IDEAL = 2
_METHODS = {"lowpass": LOWPASS, "levant": LEVANT, "ideal": IDEAL}
VELOCITY_STATE_SIZE = 4

#: Names of the packed parameters (``to_array``) and of the state, in order
#: (the field names of the generated C structs, :mod:`servogantry.codegen`).
PARAM_LAYOUT = ("method", "a", "Ts", "L")
STATE_LAYOUT = ("y_prev", "v", "started", "z0")
assert len(STATE_LAYOUT) == VELOCITY_STATE_SIZE
#: What each packed entry is: description [unit], equation of docs/theory.md.
FIELD_DOCS = {
    "method": "estimator: 0 backward difference + low-pass, 1 Levant, 2 ideal [-], s. 8",
    "a": "low-pass pole a = exp(-2 pi f_c Ts) of v_k = a v_(k-1) + (1 - a) vraw_k [-], s. 8",
    "Ts": "control period [s], s. 8",
    "L": "Levant differentiator bound L on |y''| [m/s^2], s. 8",
    "y_prev": "previous measured position [m]",
    "v": "velocity estimate (Levant: its z1) [m/s], s. 8",
    "started": "0 until the first sample has been seen, then 1 [-]",
    "z0": "Levant differentiator position state z0 [m]",
}


class VelocityEstimator(Params):
    """How a controller obtains velocity from the encoder.

    Parameters
    ----------
    method : {"lowpass", "levant", "ideal"}
        Estimator (see module docstring); default ``"lowpass"``.
    cutoff_hz : float
        Low-pass cut-off [Hz] of ``"lowpass"``; > 0. Default 2000 Hz.
    lipschitz : float
        Bound ``L`` on ``|y''|`` used by ``"levant"`` [m/s^2]; > 0.
    """

    method: Literal["lowpass", "levant", "ideal"] = "lowpass"
    cutoff_hz: float = Field(2000.0, gt=0, description="low-pass cut-off [Hz]")
    lipschitz: float = Field(3.0, gt=0, description="Levant bound L [m/s^2]")

    def to_array(self, Ts: float) -> np.ndarray:
        """Pack as ``[method, a, Ts, L]`` for the control period ``Ts`` [s]."""
        a = math.exp(-2.0 * math.pi * self.cutoff_hz * Ts)
        return np.array([_METHODS[self.method], a, Ts, self.lipschitz], dtype=np.float64)


def bridge_gap(vp, vs, y: float, periods: float) -> None:
    """Before the step on a sample that comes ``periods`` > 1 control periods after the last
    one (a stall of a deployed loop: stale periods, a late stream): move the low-pass
    estimator's last position ``y_prev`` so that its backward difference spans the gap,
    ``vraw = (y - y_prev) / (periods Ts)``, instead of taking the motion of the whole gap
    for one period's (a velocity spike the law would answer with a kick). The Levant and
    ideal estimators, and an estimator not started yet, are left alone. The C runner does
    the same (``sg_runner.c``, ``bridge_gap``)."""
    if int(vp[0]) == LOWPASS and vs[2] != 0.0 and periods > 1.0 and math.isfinite(y):
        vs[0] = y - (y - vs[0]) / periods


def gap_periods(t_sample: float, t_last: float, Ts: float) -> float:
    """Control periods ``Ts`` [s] between a sample time ``t_sample`` [s] and the last fresh one
    ``t_last`` [s], rounded (1 without a last one)."""
    if not (math.isfinite(t_last) and math.isfinite(t_sample)):
        return 1.0
    return float(max(1.0, math.floor((t_sample - t_last) / Ts + 0.5)))


@nb.njit(**INLINE)
def estimate_velocity(vp, vs, y, v_true):
    """One sample of the velocity estimator [m/s]; updates state ``vs`` in place."""
    method = int(vp[0])
    if method == IDEAL:
        vs[1] = v_true
        return v_true
    if vs[2] == 0.0:
        # first sample: no history, start from rest at the measured position
        vs[0] = y
        vs[3] = y
        vs[1] = 0.0
        vs[2] = 1.0
    Ts = vp[2]
    if method == LOWPASS:
        vraw = (y - vs[0]) / Ts
        vs[1] = vp[1] * vs[1] + (1.0 - vp[1]) * vraw
        vs[0] = y
        return vs[1]
    # Levant first-order robust exact differentiator, Euler step
    err = vs[3] - y
    sgn = 1.0 if err > 0.0 else (-1.0 if err < 0.0 else 0.0)
    L = vp[3]
    v = vs[1] - 1.5 * math.sqrt(L) * math.sqrt(abs(err)) * sgn
    vs[3] += Ts * v
    vs[1] += -Ts * 1.1 * L * sgn
    vs[0] = y
    return v
