"""Plant integration options and the sub-step count they imply."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from servogantry.models.base import ParameterError, Params
from servogantry.models.parameters import Axis
from servogantry.models.plant import MAX_SUBSTEPS


class Integrator(Params):
    """Plant integration between control samples.

    Parameters
    ----------
    method : {"dp5", "rk4"}
        ``"dp5"`` (default): Dormand-Prince 5 with located velocity
        reversals, one step per period by default: more accurate than RK4
        with 10 sub-steps on every reference case, at 0.15x its
        right-hand-side evaluations (benchmarks/README.md, "The default
        integrator"). ``"rk4"``: classic RK4 with ``substeps`` equal
        sub-steps per period (the C reference loop's scheme; the coupled
        gantry, the virtual stage and the plant FMU integrate with it).
    substeps : int
        Sub-steps per control period (minimum); >= 1. Default by method:
        1 for ``"dp5"``, 10 for ``"rk4"``. More are taken when the sticking
        bristle mode ``sqrt(beta0/M)`` or its damping rate times the sub-step
        would exceed ``max_rate_step``.
    max_rate_step : float
        Extra sub-steps are taken whenever the LuGre rate
        ``sigma0 |x2| / g(x2)`` times the sub-step would exceed this bound
        (keeps RK4 stable and accurate at speed); 0 disables. Default 0.5.
    """

    method: Literal["dp5", "rk4"] = Field("dp5", description="plant integration scheme")
    substeps: int = Field(1, ge=1, le=MAX_SUBSTEPS, description="sub-steps per sample (minimum)")
    max_rate_step: float = Field(0.5, ge=0, le=2.5, description="bound on rate * h")

    @model_validator(mode="before")
    @classmethod
    def _substeps_of_the_method(cls, data):
        """``substeps`` left out (or None): the method's default, :data:`DEFAULT_SUBSTEPS`."""
        if isinstance(data, dict) and data.get("substeps") is None:
            method = data.get("method", "dp5")
            data = {**data, "substeps": DEFAULT_SUBSTEPS.get(method, 1)}
        return data

    def as_rk4(self) -> Integrator:
        """The RK4 integrator of the RK4-only paths (coupled gantry, virtual stage,
        plant FMU): this one if it is RK4, else RK4 with its default sub-steps and
        the same ``max_rate_step``."""
        if self.method == "rk4":
            return self
        return Integrator(method="rk4", max_rate_step=self.max_rate_step)


#: Default sub-steps per period of each method (``Integrator.substeps``).
DEFAULT_SUBSTEPS = {"dp5": 1, "rk4": 10}


def minimum_substeps(integrator: Integrator, axis: Axis, friction, Ts: float) -> int:
    """At least ``integrator.substeps``; more when the sticking bristle mode
    (``sqrt(beta0/M)``, damping ``(beta1 + max(sigma2, sigma2_neg) + C)/M``) times the
    sub-step exceeds ``max_rate_step`` (the sliding rate is handled per sample).

    Raises :class:`ParameterError` when that count exceeds :data:`MAX_SUBSTEPS`
    (or overflows: ``beta0 = 1e300``, ``M = 1e-300``), before anything is compiled."""
    if not friction.is_dynamic or integrator.max_rate_step == 0.0:
        return integrator.substeps
    p = friction.to_array()
    beta0, beta1, sigma2 = p[2], p[3], max(p[7], p[11])
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        rate = max(np.sqrt(beta0 / axis.M), (beta1 + sigma2 + axis.C) / axis.M)
        steps = float(rate * Ts / integrator.max_rate_step)
    if not steps <= MAX_SUBSTEPS:  # also inf and NaN (beta0 = 1e300, M = 1e-300)
        raise ParameterError(
            f"friction.beta0 = {beta0:.6g} N/m, beta1 = {beta1:.6g} N s/m with axis.M = "
            f"{axis.M:.6g} kg: the sticking bristle mode needs {steps:.4g} sub-steps per "
            f"sample (Ts = {Ts:.6g} s, integrator.max_rate_step = "
            f"{integrator.max_rate_step:g}), beyond the limit of {MAX_SUBSTEPS} "
            "(integrator.substeps' bound): check the units of beta0, beta1 and M"
        )
    return max(integrator.substeps, math.ceil(steps))


def sliding_substeps(integrator: Integrator, friction, Ts: float, speed: float) -> float:
    """Sub-steps per sample the LuGre sliding rate ``sigma0 |x2| / g(x2)`` asks for
    at ``speed`` [m/s] (``g >= min(Fc, Fs, Fc_neg, Fs_neg)``; 0 for a static friction model);
    a float, possibly beyond :data:`MAX_SUBSTEPS` or inf."""
    if not friction.is_dynamic or integrator.max_rate_step == 0.0:
        return 0.0
    p = friction.to_array()
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        rate = p[1] * abs(speed) / min(p[4], p[5], p[9], p[10])
        return float(np.ceil(rate * Ts / integrator.max_rate_step))
