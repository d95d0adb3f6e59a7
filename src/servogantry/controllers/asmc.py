"""The paper's adaptive sliding-mode controller with dual LuGre observer.

Implements docs/theory.md: sliding variable (8), control law (9) with the
fractional-power reaching term, dual observer (10)-(11), adaptive laws
(12)-(15), and the practical options of section 8 (boundary layer,
projection, dead zone, anti-windup freeze, Euler or exponential observer
update) and section 10 (per-unit adaptation rates, leakage, desired
compensation, integral surface). The conventional SMC baseline (section 9)
is the same kernel with friction compensation and adaptation off.

Nominal asymmetry and offset (docs/theory.md section 2): ``g`` in ``r = |x2|/g(x2)``
takes ``Fc_neg, Fs_neg`` for a negative velocity; the ASMC adds the known ``F0/M`` of
(7) to (9), not adapted; the SMC compensates no friction, ``F0`` included.

Order within a sample (as in the anchor loop): form ``u`` from the current
estimates, then advance the adaptive laws and the observers with the values
used to form ``u``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import ClassVar, Literal

import numba as nb
import numpy as np
from pydantic import Field, model_validator

from servogantry.compiled import HOT
from servogantry.controllers.base import ControlContext, Controller
from servogantry.controllers.filters import WINDOW_DOCS
from servogantry.models.base import ParameterError
from servogantry.models.friction import LuGre

KIND = 3

# packed parameter layout
LAYOUT = (
    "b", "a1", "a2", "M", "sigma0", "Fc", "Fs", "vs",
    "lam", "k1", "k2", "alpha", "phi", "l0", "l1",
    "gamma1", "gamma2", "gamma3", "gammaD",
    "theta1_nom", "theta2_nom", "theta3_nom",
    "theta1_min", "theta1_max", "theta2_min", "theta2_max", "theta3_min", "theta3_max",
    "D_max", "u_max", "Ts",
    "adapt", "compensate", "antiwindup", "dead_zone_D", "dead_zone_theta",
    "exponential_observer", "leakage", "desired_compensation", "integral_surface",
    "couple_theta23", "Fc_neg", "Fs_neg", "F0",
)  # fmt: skip
(
    _B, _A1, _A2, _M, _SIGMA0, _FC, _FS, _VS,
    _LAM, _K1, _K2, _ALPHA, _PHI, _L0, _L1,
    _G1, _G2, _G3, _GD,
    _TH1N, _TH2N, _TH3N,
    _TH1MIN, _TH1MAX, _TH2MIN, _TH2MAX, _TH3MIN, _TH3MAX,
    _DMAX, _UMAX, _TS,
    _ADAPT, _COMP, _AW, _DZD, _DZT, _EXPOBS, _LEAK, _DESIRED, _INTEGRAL,
    _COUPLE23, _FC_NEG, _FS_NEG, _F0,
) = range(len(LAYOUT))  # fmt: skip

# state layout
STATE_LAYOUT = ("z0_hat", "z1_hat", "theta1_hat", "theta2_hat", "theta3_hat", "D_hat", "int_e",
                "u_low", "u_high")  # fmt: skip
_Z0, _Z1, _TH1, _TH2, _TH3, _D, _IE, _ULO, _UHI = range(len(STATE_LAYOUT))
STATE_SIZE = 9
#: Index of ``u_low`` in the state (``u_high`` follows): the clip window (controllers.filters).
WINDOW = _ULO
SIGNALS = (
    "s", "z0_hat", "z1_hat", "theta1_hat", "theta2_hat", "theta3_hat", "D_hat",
    "friction_estimate",
)  # fmt: skip

#: What each packed entry is: description [unit], equation of docs/theory.md (the
#: generated C headers document their struct fields with these; a controller's
#: pydantic field description of the same name takes precedence).
FIELD_DOCS = {
    "b": "nominal input gain K_F K_u / M [m/(s^2 V)], eq. (2)",
    "a1": "nominal a1 = C/M [1/s], eq. (2)",
    "a2": "nominal a2 = K/M [1/s^2], eq. (2)",
    "M": "nominal moving mass [kg], eq. (1)",
    "sigma0": "nominal bristle stiffness in the state equation [N/m], eq. (4)",
    "Fc": "nominal Coulomb force of g(v) [N], eq. (6)",
    "Fs": "nominal static force of g(v) [N], eq. (6)",
    "vs": "nominal Stribeck velocity of g(v) [m/s], eq. (6)",
    "lam": "surface slope lambda [1/s], eq. (8)",
    "k1": "linear reaching gain [1/s], eq. (9)",
    "k2": "fractional-power reaching gain [(m/s)^(1-alpha)/s], eq. (9)",
    "alpha": "fractional power, 0 < alpha < 1 [-], eq. (9)",
    "phi": "boundary layer of sat(s/phi) replacing sign(s) [m/s], s. 8",
    "l0": "observer gain l0 [-], eq. (10)",
    "l1": "observer gain l1 [N s/m], eq. (11)",
    "gamma1": "adaptation gain gamma1 [1/(m^2 s^2)] (SI), eq. (12)",
    "gamma2": "adaptation gain gamma2 [1/m^2] (SI), eq. (13)",
    "gamma3": "adaptation gain gamma3 [N^2/m^4] (SI), eq. (14)",
    "gammaD": "adaptation gain gammaD [1/s^2] (SI), eq. (15)",
    "theta1_nom": "nominal theta1 = beta0/M, target of the leakage [1/s^2], eq. (7)",
    "theta2_nom": "nominal theta2 = beta1/M, target of the leakage [1/s], eq. (7)",
    "theta3_nom": "nominal theta3 = beta1 sigma0/M, target of the leakage [N/(m s)], eq. (7)",
    "theta1_min": "projection lower bound of theta1_hat [1/s^2], s. 8",
    "theta1_max": "projection upper bound of theta1_hat [1/s^2], s. 8",
    "theta2_min": "projection lower bound of theta2_hat [1/s], s. 8",
    "theta2_max": "projection upper bound of theta2_hat [1/s], s. 8",
    "theta3_min": "projection lower bound of theta3_hat [N/(m s)], s. 8",
    "theta3_max": "projection upper bound of theta3_hat [N/(m s)], s. 8",
    "D_max": "projection upper bound of D_hat [m/s^2], eq. (15) and s. 8",
    "u_max": "command clip |u| <= u_max; adaptation freezes while clipped [V], s. 8",
    "Ts": "control period: forward-Euler step of (10)-(15) [s], s. 8",
    "adapt": "1: run the adaptive laws (12)-(15); 0: estimates fixed [-]",
    "compensate": "1: friction compensation term of (9) on; 0: SMC [-], eq. (9)",
    "antiwindup": "1: freeze adaptation while u clips [-], s. 8",
    "dead_zone_D": "D_hat adapts only while |s| >= this [m/s], eq. (15) and s. 8",
    "dead_zone_theta": "theta_hat adapt only while |s| >= this [m/s], s. 10",
    "exponential_observer": "1: exact update of the linear-in-z part of (10)-(11) [-], s. 8",
    "leakage": "sigma-modification rate of theta_hat and D_hat [1/s], s. 10",
    "desired_compensation": "1: friction regressors on yd' instead of x2 [-], s. 10",
    "integral_surface": "1: s = e' + 2 lambda e + lambda^2 int e [-], s. 10",
    "couple_theta23": "1: theta3_hat = sigma0 theta2_hat, merged regressor [-], eq. (7)",
    "Fc_neg": "nominal Coulomb force of g(v) for v < 0 [N], eq. (6)",
    "Fs_neg": "nominal static force of g(v) for v < 0 [N], eq. (6)",
    "F0": "nominal constant friction offset, compensated as F0/M in (9) [N], eq. (7)",
    "z0_hat": "dual-observer estimate z0_hat of z (theta1 term) [m], eq. (10)",
    "z1_hat": "dual-observer estimate z1_hat of z (theta3 term) [m], eq. (11)",
    "theta1_hat": "estimate of theta1 = beta0/M [1/s^2], eq. (12)",
    "theta2_hat": "estimate of theta2 = beta1/M [1/s], eq. (13)",
    "theta3_hat": "estimate of theta3 = beta1 sigma0/M [N/(m s)], eq. (14)",
    "D_hat": "estimate of the disturbance bound D (SMC: the fixed gain) [m/s^2], eq. (15)",
    "int_e": "integral of e of the integral surface [m s], s. 10",
    **WINDOW_DOCS,
    "s": "sliding variable s [m/s], eq. (8)",
    "friction_estimate": "M (theta_hat terms of (9)): the compensated friction [N], eq. (7)",
}


@nb.njit(**HOT)
def _clamp(x, lo, hi):
    return min(max(x, lo), hi)


@nb.njit(**HOT)
def _observer_update(z, a, v, correction, Ts, exponential):
    """One period of ``z' = v - a z + correction``: forward Euler or the exact update.

    Forward Euler is unstable for ``a Ts > 2`` (fast sliding, ``|x2| >
    2 g / (sigma0 Ts)``, 0.2 m/s by default); beyond ``a Ts = 1`` the exact
    update is used instead, so the Euler option only differs where Euler is
    accurate."""
    if (exponential and a * Ts > 1e-12) or a * Ts > 1.0:
        decay = math.exp(-a * Ts)
        return decay * z + (1.0 - decay) / a * (v + correction)
    return z + Ts * (v - a * z + correction)


@nb.njit(**HOT)
def asmc_step(p, st, y, v, t, ref, sig):
    """ASMC step [V]: eqs. (8)-(15) with the section 8 and 10 options."""
    Ts = p[_TS]
    lam = p[_LAM]
    # (8): e = x1 - yd, s = e' + lambda e (or the integral surface of section 10)
    e = y - ref[0]
    ed = v - ref[1]
    if p[_INTEGRAL] != 0.0:
        s = ed + 2.0 * lam * e + lam * lam * st[_IE]
        surface_rate = 2.0 * lam * ed + lam * lam * e
    else:
        s = ed + lam * e
        surface_rate = lam * ed
    # friction regressors on the measured (or desired) velocity; r = |x2|/g(x2), g by direction
    vc = ref[1] if p[_DESIRED] != 0.0 else v
    w = vc / p[_VS]
    if vc < 0.0:
        g = p[_FC_NEG] + (p[_FS_NEG] - p[_FC_NEG]) * math.exp(-(w * w))
    else:
        g = p[_FC] + (p[_FS] - p[_FC]) * math.exp(-(w * w))
    r = abs(vc) / g
    z0 = st[_Z0]
    z1 = st[_Z1]
    sgn = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    sat = _clamp(s / p[_PHI], -1.0, 1.0)
    # (9), summed term by term in the order of the equation
    uu = p[_A2] * y + p[_A1] * v + ref[2] - surface_rate
    comp = 0.0
    if p[_COMP] != 0.0:
        f1 = st[_TH1] * z0
        f2 = st[_TH2] * vc
        f3 = st[_TH3] * r * z1
        comp = f1 + f2 - f3 + p[_F0] / p[_M]  # the offset of (7): known, not adapted
        uu = uu + f1 + f2 - f3 + p[_F0] / p[_M]
    uu = (uu - p[_K1] * s - p[_K2] * abs(s) ** p[_ALPHA] * sgn - st[_D] * sat) / p[_B]
    u = _clamp(uu, st[_ULO], st[_UHI])  # the window [-u_max, u_max] (controllers.filters)
    frozen = p[_AW] != 0.0 and u != uu
    if p[_ADAPT] != 0.0 and not frozen:
        leak = p[_LEAK]
        if abs(s) >= p[_DZT]:
            st[_TH1] += Ts * (-p[_G1] * z0 * s)  # (12)
            if p[_COUPLE23] != 0.0:
                # theta3 = sigma0 theta2: (13)-(14) merge on the regressor x2 - sigma0 r z1
                st[_TH2] += Ts * (-p[_G2] * (vc - p[_SIGMA0] * r * z1) * s)
            else:
                st[_TH2] += Ts * (-p[_G2] * vc * s)  # (13)
                st[_TH3] += Ts * (p[_G3] * r * z1 * s)  # (14)
        if leak != 0.0:
            st[_TH1] -= Ts * leak * (st[_TH1] - p[_TH1N])
            st[_TH2] -= Ts * leak * (st[_TH2] - p[_TH2N])
            st[_TH3] -= Ts * leak * (st[_TH3] - p[_TH3N])
        st[_TH1] = _clamp(st[_TH1], p[_TH1MIN], p[_TH1MAX])
        st[_TH2] = _clamp(st[_TH2], p[_TH2MIN], p[_TH2MAX])
        st[_TH3] = _clamp(st[_TH3], p[_TH3MIN], p[_TH3MAX])
        if p[_COUPLE23] != 0.0:
            st[_TH3] = p[_SIGMA0] * st[_TH2]
        d_before = st[_D]
        if abs(s) >= p[_DZD]:
            st[_D] += Ts * p[_GD] * abs(s)  # (15), outside the dead zone
        if leak != 0.0:
            st[_D] -= Ts * leak * d_before
        st[_D] = _clamp(st[_D], 0.0, p[_DMAX])
    if p[_INTEGRAL] != 0.0 and not frozen:
        st[_IE] += Ts * e
    # dual observer (10)-(11)
    a = p[_SIGMA0] * r
    exponential = p[_EXPOBS] != 0.0
    st[_Z0] = _observer_update(z0, a, vc, -p[_L0] * s, Ts, exponential)
    st[_Z1] = _observer_update(z1, a, vc, p[_L1] * r * s, Ts, exponential)
    sig[0] = s
    sig[1] = z0
    sig[2] = z1
    sig[3] = st[_TH1]
    sig[4] = st[_TH2]
    sig[5] = st[_TH3]
    sig[6] = st[_D]
    sig[7] = p[_M] * comp
    return u


def _nominal_thetas(ctx: ControlContext) -> tuple[float, float, float]:
    """``theta1 = beta0/M, theta2 = beta1/M, theta3 = beta1 sigma0/M``, eq. (7)."""
    f = ctx.friction
    if not isinstance(f, LuGre):
        raise ParameterError(
            f"asmc/smc: the nominal friction model must be LuGre, got {type(f).__name__}"
        )
    M = ctx.axis.M
    return f.beta0 / M, f.beta1 / M, f.beta1 * f.sigma0 / M


class _SlidingMode(Controller):
    """Gains shared by SMC and ASMC: surface (8) and reaching law of (9)."""

    bandwidth_hz: float = Field(40.0, gt=0, description="lambda = k1 = 2 pi f [Hz]")
    lam: float | None = Field(None, gt=0, description="surface slope lambda [1/s], eq. (8)")
    k1: float | None = Field(None, gt=0, description="linear reaching gain [1/s], eq. (9)")
    k2: float = Field(2.0, ge=0, description="fractional-power gain [(m/s)^(1-alpha)/s], (9)")
    alpha: float = Field(0.5, gt=0, lt=1, description="fractional power [-], eq. (9)")
    phi: float = Field(1e-3, gt=0, description="boundary layer of sat(s/phi) [m/s], s. 8")
    surface: Literal["first-order", "integral"] = "first-order"

    def surface_gains(self) -> tuple[float, float]:
        w = 2.0 * np.pi * self.bandwidth_hz
        return (self.lam or w), (self.k1 or w)

    def _base(self, ctx: ControlContext) -> dict[str, float]:
        lam, k1 = self.surface_gains()
        a, f = ctx.axis, ctx.friction
        g_params = ((f.sigma0, f.Fc, f.Fs, f.vs, f.resolved("Fc_neg"), f.resolved("Fs_neg"), f.F0)
                    if isinstance(f, LuGre) else (1.0,) * 6 + (0.0,))  # fmt: skip
        return {
            "b": a.b, "a1": a.a1, "a2": a.a2, "M": a.M,
            "sigma0": g_params[0], "Fc": g_params[1], "Fs": g_params[2], "vs": g_params[3],
            "Fc_neg": g_params[4], "Fs_neg": g_params[5], "F0": g_params[6],
            "lam": lam, "k1": k1, "k2": self.k2, "alpha": self.alpha, "phi": self.phi,
            "u_max": a.u_max, "Ts": ctx.Ts,
            "integral_surface": float(self.surface == "integral"),
        }  # fmt: skip


def _pack_layout(values: dict[str, float]) -> np.ndarray:
    missing = set(LAYOUT) - set(values)
    extra = set(values) - set(LAYOUT)
    assert not missing and not extra, (missing, extra)
    return np.array([values[k] for k in LAYOUT], dtype=np.float64)


class ASMC(_SlidingMode):
    """Adaptive sliding-mode control with dual LuGre observer, eqs. (8)-(15).

    Parameters
    ----------
    bandwidth_hz : float
        ``lambda = k1 = 2 pi bandwidth_hz`` unless ``lam``/``k1`` given [Hz].
    lam, k1 : float, optional
        Surface slope (8) and linear reaching gain (9) [1/s].
    k2 : float
        Fractional-power reaching gain, eq. (9).
    alpha : float
        Fractional power, 0 < alpha < 1, eq. (9).
    phi : float
        Boundary layer of ``sat(s/phi)`` replacing ``sign(s)`` [m/s].
    surface : {"first-order", "integral"}
        (8), or ``s = e' + 2 lambda e + lambda^2 int e`` (section 10).
    l0, l1 : float
        Dual-observer gains of eqs. (10) [-] and (11) [N s/m].
    adaptation : {"per-unit", "si"}
        How the adaptation gains are given. ``"per-unit"``: rates [1/s] of the
        normalised estimates ``rho_i = theta_i_hat/theta_i_nom`` with the
        regressor scaled by ``F_s/M`` and s by ``phi``, i.e.
        ``gamma_i = rate_i theta_i_nom^2 M / (F_s phi)``,
        ``gamma_D = rate_D F_s / (M phi)`` (the same laws (12)-(15), readable
        gains). ``"si"``: ``gamma1..gammaD`` directly.
    rate_theta1, rate_theta2, rate_theta3, rate_D : float
        Per-unit adaptation rates [1/s].
    gamma1, gamma2, gamma3, gammaD : float, optional
        SI adaptation gains of (12)-(15) (used when ``adaptation="si"``).
    adapt : bool
        False freezes the estimates at their initial values (ablation).
    theta_init, theta_min, theta_max : float
        Initial value and projection bounds, as fractions of the nominal
        ``theta_i`` of eq. (7) [-].
    D_init, D_max : float
        Initial value and upper projection bound of ``D_hat`` [m/s^2].
    dead_zone : float, optional
        ``D_hat`` adapts only while ``|s| >= dead_zone`` [m/s]; default ``phi``.
    theta_dead_zone : float
        ``theta_hat`` adapts only while ``|s| >=`` this [m/s]; default 0.
    antiwindup : bool
        Freeze adaptation (and the integral surface) while ``u`` clips.
    observer : {"euler", "exponential"}
        Forward Euler (switching to the exact update where Euler would be
        unstable, ``sigma0 r Ts > 1``), or the exact update of the
        linear-in-z part throughout.
    leakage : float
        sigma-modification rate [1/s]: ``theta_hat`` relaxes to nominal and
        ``D_hat`` to 0 at this rate (0: off; default 0.2 stops the slow drift
        of section 10 without losing the adaptation).
    compensation : {"measured", "desired"}
        Friction regressors on the measured velocity, or on ``yd'``.
    couple_theta23 : bool
        Use the identity ``theta3 = sigma0 theta2`` of eq. (7): adapt
        ``theta2`` on the merged regressor ``x2 - sigma0 r z1_hat`` and set
        ``theta3_hat = sigma0 theta2_hat``. During sliding ``r z1 -> x2/sigma0``,
        so the separate regressors of (13) and (14) become collinear and
        their estimates wander along the unidentifiable direction; at speed
        (point-to-point) that wandering bursts into oscillation. Default False
        (the paper's three independent estimates).
    velocity : VelocityEstimator
        Velocity estimator.
    """

    name: ClassVar[str] = "asmc"
    kind: ClassVar[int] = KIND
    kernel: ClassVar[Callable] = staticmethod(asmc_step)
    l0: float = Field(10.0, gt=0, description="observer gain l0 [-], eq. (10)")
    l1: float = Field(10.0, gt=0, description="observer gain l1 [N s/m], eq. (11)")
    adaptation: Literal["per-unit", "si"] = "per-unit"
    rate_theta1: float = Field(15.0, ge=0, description="per-unit rate [1/s], eq. (12)")
    rate_theta2: float = Field(15.0, ge=0, description="per-unit rate [1/s], eq. (13)")
    rate_theta3: float = Field(15.0, ge=0, description="per-unit rate [1/s], eq. (14)")
    rate_D: float = Field(0.667, ge=0, description="per-unit rate [1/s], eq. (15)")
    gamma1: float | None = Field(None, ge=0, description="SI gain, eq. (12)")
    gamma2: float | None = Field(None, ge=0, description="SI gain, eq. (13)")
    gamma3: float | None = Field(None, ge=0, description="SI gain, eq. (14)")
    gammaD: float | None = Field(None, ge=0, description="SI gain, eq. (15)")
    adapt: bool = True
    theta_init: float = Field(1.0, gt=0, description="theta_hat(0) / theta_nom [-]")
    theta_min: float = Field(0.1, ge=0, description="projection lower bound / nominal [-]")
    theta_max: float = Field(3.0, gt=0, description="projection upper bound / nominal [-]")
    D_init: float = Field(0.0, ge=0, description="D_hat(0) [m/s^2]")
    D_max: float = Field(2.0, ge=0, description="D_hat upper bound [m/s^2]")
    dead_zone: float | None = Field(None, ge=0, description="D_hat dead zone [m/s]")
    theta_dead_zone: float = Field(0.0, ge=0, description="theta_hat dead zone [m/s]")
    antiwindup: bool = True
    observer: Literal["euler", "exponential"] = "euler"
    leakage: float = Field(0.2, ge=0, description="sigma-modification rate [1/s]")
    compensation: Literal["measured", "desired"] = "measured"
    couple_theta23: bool = False

    @model_validator(mode="after")
    def _check(self) -> ASMC:
        if not self.theta_min <= self.theta_init <= self.theta_max:
            raise ValueError(
                f"theta_init = {self.theta_init!r} must lie in [theta_min, theta_max] = "
                f"[{self.theta_min!r}, {self.theta_max!r}]"
            )
        if self.D_init > self.D_max:
            raise ValueError(f"D_init = {self.D_init!r} must be <= D_max = {self.D_max!r}")
        if self.adaptation == "si" and None in (self.gamma1, self.gamma2, self.gamma3, self.gammaD):
            raise ValueError('adaptation = "si" needs gamma1, gamma2, gamma3 and gammaD')
        return self

    def si_gains(self, ctx: ControlContext) -> tuple[float, float, float, float]:
        """``(gamma1, gamma2, gamma3, gammaD)`` of eqs. (12)-(15) in SI units."""
        if self.adaptation == "si":
            return self.gamma1, self.gamma2, self.gamma3, self.gammaD
        th = _nominal_thetas(ctx)
        M, Fs = ctx.axis.M, ctx.friction.Fs
        rates = (self.rate_theta1, self.rate_theta2, self.rate_theta3)
        g = tuple(rate * t * t * M / (Fs * self.phi) for rate, t in zip(rates, th, strict=True))
        return (*g, self.rate_D * Fs / (M * self.phi))

    def _pack(self, ctx: ControlContext):
        th = _nominal_thetas(ctx)
        g1, g2, g3, gD = self.si_gains(ctx)
        values = self._base(ctx) | {
            "l0": self.l0, "l1": self.l1,
            "gamma1": g1, "gamma2": g2, "gamma3": g3, "gammaD": gD,
            "theta1_nom": th[0], "theta2_nom": th[1], "theta3_nom": th[2],
            "theta1_min": self.theta_min * th[0], "theta1_max": self.theta_max * th[0],
            "theta2_min": self.theta_min * th[1], "theta2_max": self.theta_max * th[1],
            "theta3_min": self.theta_min * th[2], "theta3_max": self.theta_max * th[2],
            "D_max": self.D_max,
            "adapt": float(self.adapt), "compensate": 1.0, "antiwindup": float(self.antiwindup),
            "dead_zone_D": self.phi if self.dead_zone is None else self.dead_zone,
            "dead_zone_theta": self.theta_dead_zone,
            "exponential_observer": float(self.observer == "exponential"),
            "leakage": self.leakage,
            "desired_compensation": float(self.compensation == "desired"),
            "couple_theta23": float(self.couple_theta23),
        }  # fmt: skip
        state = np.zeros(STATE_SIZE)
        state[_TH1], state[_TH2], state[_TH3] = (self.theta_init * t for t in th)
        state[_D] = self.D_init
        return _pack_layout(values), state, SIGNALS


class SMC(_SlidingMode):
    """Conventional SMC: (9) without friction compensation or adaptation.

    Parameters
    ----------
    bandwidth_hz, lam, k1, k2, alpha, phi, surface
        As for :class:`ASMC`.
    switching_gain : float
        Fixed ``D`` of the ``D sat(s/phi)`` term [m/s^2]; it must cover the
        friction and disturbance accelerations (default 2 = ASMC's D_max).
    velocity : VelocityEstimator
        Velocity estimator.
    """

    name: ClassVar[str] = "smc"
    kind: ClassVar[int] = KIND
    kernel: ClassVar[Callable] = staticmethod(asmc_step)
    switching_gain: float = Field(2.0, ge=0, description="fixed switching gain D [m/s^2]")

    def _pack(self, ctx: ControlContext):
        zeros = dict.fromkeys(set(LAYOUT) - set(self._base(ctx)), 0.0)
        values = zeros | self._base(ctx) | {
            "D_max": self.switching_gain, "l0": 1.0, "l1": 1.0, "phi": self.phi,
            "antiwindup": 1.0, "dead_zone_D": self.phi,
        }  # fmt: skip
        state = np.zeros(STATE_SIZE)
        state[_D] = self.switching_gain
        return _pack_layout(values), state, SIGNALS
