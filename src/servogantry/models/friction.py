"""Friction models behind one interface: LuGre, Dahl, static Stribeck, Coulomb + viscous.

All models pack into one float64 layout of :data:`PACKED_SIZE` (12) entries
read by the compiled kernels (:data:`LAYOUT`, index constants ``I_KIND`` ...
``I_SIGMA2_NEG``)::

    [kind, sigma0, beta0, beta1, Fc, Fs, vs, sigma2, F0, Fc_neg, Fs_neg, sigma2_neg]

``kind`` 0 is the dynamic single-state family of eqs. (4)-(6) (LuGre; Dahl
is the special case ``beta0 = sigma0``, ``beta1 = 0``, ``Fs = Fc``); kind 1
is a static map of velocity, ``F = g(v) sign(v) + sigma2 v + F0``.

Every model also has a constant force offset ``F0`` [N] (any sign; added to
the friction force always, at rest too: a cable's pull or a gravity
component) and direction-dependent levels: ``Fc_neg``, ``Fs_neg`` (models
with a stiction level) and ``sigma2_neg`` apply for ``v < 0``, the positive
``Fc``, ``Fs``, ``sigma2`` for ``v >= 0``. Left out (None) they equal the
positive ones, and packing writes the resolved value, so a model without
them packs and runs exactly as a symmetric one. With them the Stribeck
curve of eq. (6) is

    g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)                  v >= 0
    g(v) = Fc_neg + (Fs_neg - Fc_neg) exp(-(v/vs)^2)      v < 0

in the state equation (4) and in the steady state alike, and the force is
``beta0 z + beta1 z' + sigma2(v) v + F0`` (eq. (5)); the steady state at
constant ``v != 0`` is ``sign(v) g(v) beta0/sigma0 + sigma2(v) v + F0``.

Public name: ``servogantry.friction`` (this very module).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numba as nb
import numpy as np
from pydantic import Field, model_validator

from servogantry.compiled import announce_compilation
from servogantry.models.base import ParameterError, Params

announce_compilation()  # a first compilation of this module's kernels says so

DYNAMIC = 0
STATIC = 1

#: Most RK4 sub-steps :func:`force_response` takes (about a minute of work).
MAX_FORCE_RESPONSE_STEPS = 1e9

#: Names of the packed friction array's entries, in order.
LAYOUT = ("kind", "sigma0", "beta0", "beta1", "Fc", "Fs", "vs", "sigma2",
          "F0", "Fc_neg", "Fs_neg", "sigma2_neg")  # fmt: skip
#: Length of the packed friction array (``FrictionModel.to_array``).
PACKED_SIZE = len(LAYOUT)
#: Indices into the packed friction array.
(I_KIND, I_SIGMA0, I_BETA0, I_BETA1, I_FC, I_FS, I_VS, I_SIGMA2,
 I_F0, I_FC_NEG, I_FS_NEG, I_SIGMA2_NEG) = range(PACKED_SIZE)  # fmt: skip
# the same, for the kernels
_KIND, _SIGMA0, _BETA0, _BETA1, _FC, _FS, _VS, _SIGMA2 = range(8)
_F0, _FC_NEG, _FS_NEG, _SIGMA2_NEG = I_F0, I_FC_NEG, I_FS_NEG, I_SIGMA2_NEG


@nb.njit(cache=True, inline="always")
def stribeck_g(v, fp):
    """Stribeck curve ``g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)`` [N], eq. (6);
    ``Fc_neg``, ``Fs_neg`` in place of ``Fc``, ``Fs`` for ``v < 0``."""
    w = v / fp[_VS]
    if v < 0.0:
        return fp[_FC_NEG] + (fp[_FS_NEG] - fp[_FC_NEG]) * math.exp(-(w * w))
    return fp[_FC] + (fp[_FS] - fp[_FC]) * math.exp(-(w * w))


@nb.njit(cache=True, inline="always")
def viscous_coefficient(v, fp):
    """Viscous coefficient ``sigma2`` [N s/m] at velocity ``v``: ``sigma2_neg`` for ``v < 0``."""
    if v < 0.0:
        return fp[_SIGMA2_NEG]
    return fp[_SIGMA2]


@nb.njit(cache=True, inline="always")
def friction_state_rate(v, z, fp):
    """Bristle deflection rate ``z' = v - sigma0 |v| / g(v) z`` [m/s], eq. (4)."""
    if fp[_KIND] != DYNAMIC:
        return 0.0
    return v - fp[_SIGMA0] * abs(v) / stribeck_g(v, fp) * z


@nb.njit(cache=True, inline="always")
def friction_force(v, z, zdot, fp):
    """Friction force [N]: ``beta0 z + beta1 z' + sigma2(v) v + F0``, eq. (5), or the
    static map ``g(v) sign(v) + sigma2(v) v + F0``."""
    if fp[_KIND] == DYNAMIC:
        return fp[_BETA0] * z + fp[_BETA1] * zdot + viscous_coefficient(v, fp) * v + fp[_F0]
    sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    return stribeck_g(v, fp) * sgn + viscous_coefficient(v, fp) * v + fp[_F0]


@nb.njit(cache=True)
def _rk4_z(z, v0, v1, h, fp):
    """One RK4 step of eq. (4) over ``h`` with v linear from v0 to v1."""
    vm = 0.5 * (v0 + v1)
    k1 = friction_state_rate(v0, z, fp)
    k2 = friction_state_rate(vm, z + 0.5 * h * k1, fp)
    k3 = friction_state_rate(vm, z + 0.5 * h * k2, fp)
    k4 = friction_state_rate(v1, z + h * k3, fp)
    return z + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@nb.njit(cache=True)
def _integrate_z(z, v0, v1, dt, fp, max_rate_step):
    """Advance z over one interval of linear velocity, sub-stepped so that
    ``rate * h <= max_rate_step`` with ``rate = sigma0 |v| / min(Fc, Fc_neg)`` (its bound)."""
    vmax = max(abs(v0), abs(v1))
    fc = min(fp[_FC], fp[_FC_NEG])
    n = int(math.ceil(fp[_SIGMA0] * vmax / fc * dt / max_rate_step))
    n = max(n, 1)
    h = dt / n
    for j in range(n):
        va = v0 + (v1 - v0) * (j / n)
        vb = v0 + (v1 - v0) * ((j + 1) / n)
        z = _rk4_z(z, va, vb, h, fp)
    return z


@nb.njit(cache=True)
def _force_response_kernel(t, v, fp, z0, max_rate_step, force, z_out):
    z = z0
    for i in range(t.shape[0]):
        if i > 0:
            v0 = v[i - 1]
            v1 = v[i]
            dt = t[i] - t[i - 1]
            if v0 * v1 < 0.0:
                # the right-hand side has a kink at v = 0: split there exactly
                tc = dt * v0 / (v0 - v1)
                z = _integrate_z(z, v0, 0.0, tc, fp, max_rate_step)
                z = _integrate_z(z, 0.0, v1, dt - tc, fp, max_rate_step)
            else:
                z = _integrate_z(z, v0, v1, dt, fp, max_rate_step)
        zdot = friction_state_rate(v[i], z, fp)
        force[i] = friction_force(v[i], z, zdot, fp)
        z_out[i] = z


def _check_stiction_above_coulomb(model):
    if model.Fs < model.Fc:
        raise ValueError(f"Fs = {model.Fs!r} must be >= Fc = {model.Fc!r} (stiction >= Coulomb)")
    return model


def _check_negative_side(model):
    """``Fs_neg >= Fc_neg`` for the models with a stiction level, None resolved."""
    fc, fs = model.resolved("Fc_neg"), model.resolved("Fs_neg")
    if fs < fc:
        shown = {n: repr(getattr(model, n)) for n in ("Fc_neg", "Fs_neg")}
        for n, value in (("Fc_neg", "Fc"), ("Fs_neg", "Fs")):
            if getattr(model, n) is None:
                shown[n] = f"None (= {value} = {getattr(model, value)!r})"
        raise ValueError(
            f"Fs_neg = {shown['Fs_neg']} must be >= Fc_neg = {shown['Fc_neg']} "
            "(stiction >= Coulomb for v < 0)"
        )
    return model


def _offset_field():
    return Field(0.0, description="constant force offset, any sign, added always [N]")


def _coulomb_neg_field():
    return Field(None, gt=0, description="Coulomb level for v < 0 [N]; None: Fc")


def _stiction_neg_field():
    return Field(None, gt=0, description="stiction level for v < 0 [N]; None: Fs")


def _viscous_neg_field():
    return Field(None, ge=0, description="viscous friction for v < 0 [N s/m]; None: sigma2")


#: The direction-dependent fields and the positive field each defaults to.
NEGATIVE_SIDE = {"Fc_neg": "Fc", "Fs_neg": "Fs", "sigma2_neg": "sigma2"}


class FrictionModel(Params):
    """Interface of every friction model.

    Subclasses define ``to_array()`` (the packed layout above); the methods
    here are then shared. Every model has the offset ``F0`` [N] and the
    levels for ``v < 0`` (``Fc_neg``, ``sigma2_neg`` and, with a stiction
    level, ``Fs_neg``); see the module docstring.
    """

    kind: ClassVar[int]

    def to_array(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def resolved(self, name: str) -> float:
        """A direction-dependent field (``Fc_neg``, ``Fs_neg``, ``sigma2_neg``) with None
        resolved to its positive counterpart (``Fs_neg`` of a model without ``Fs``:
        its ``Fc`` side)."""
        value = getattr(self, name, None)
        if value is not None:
            return float(value)
        positive = NEGATIVE_SIDE[name]
        if positive == "Fs" and "Fs" not in type(self).model_fields:
            return self.resolved("Fc_neg")
        return float(getattr(self, positive))

    def _negative_side(self) -> list[float]:
        """``[F0, Fc_neg, Fs_neg, sigma2_neg]`` of the packed layout, resolved."""
        return [float(self.F0), *(self.resolved(n) for n in NEGATIVE_SIDE)]

    @property
    def is_dynamic(self) -> bool:
        """True when the model has an internal state z (LuGre, Dahl)."""
        return self.kind == DYNAMIC

    @property
    def is_symmetric(self) -> bool:
        """True when no ``v < 0`` level differs from its ``v >= 0`` one and ``F0 == 0``."""
        p = self.to_array()
        return bool(
            p[_F0] == 0.0
            and p[_FC_NEG] == p[_FC]
            and p[_FS_NEG] == p[_FS]
            and p[_SIGMA2_NEG] == p[_SIGMA2]
        )

    def g(self, v: np.ndarray) -> np.ndarray:
        """Stribeck curve ``g(v)`` [N], eq. (6), vectorised; the ``v < 0`` levels below 0."""
        p = self.to_array()
        v = np.asarray(v, dtype=np.float64)
        neg = v < 0.0
        fc = np.where(neg, p[_FC_NEG], p[_FC])
        fs = np.where(neg, p[_FS_NEG], p[_FS])
        return fc + (fs - fc) * np.exp(-((v / p[_VS]) ** 2))

    def viscous(self, v: np.ndarray) -> np.ndarray:
        """Viscous coefficient ``sigma2(v)`` [N s/m]: ``sigma2_neg`` for ``v < 0``, vectorised."""
        p = self.to_array()
        return np.where(np.asarray(v, dtype=np.float64) < 0.0, p[_SIGMA2_NEG], p[_SIGMA2])

    def steady_state_force(self, v: np.ndarray) -> np.ndarray:
        """Steady-state force at constant velocity [N] (array in, array out).

        ``F_ss = beta0/sigma0 g(v) sign(v) + sigma2(v) v + F0`` for the dynamic
        models (``z_ss = g(v) sign(v) / sigma0``, docs/theory.md section 2), and
        ``g(v) sign(v) + sigma2(v) v + F0`` for the static ones; ``g`` and
        ``sigma2`` of the direction of ``v``. At ``v = 0``: ``F0``.
        """
        p = self.to_array()
        v = np.asarray(v, dtype=np.float64)
        scale = p[_BETA0] / p[_SIGMA0] if self.is_dynamic else 1.0
        return scale * self.g(v) * np.sign(v) + self.viscous(v) * v + p[_F0]

    def steady_state_z(self, v: np.ndarray) -> np.ndarray:
        """Steady-state bristle deflection ``g(v) sign(v) / sigma0`` [m] (dynamic models)."""
        p = self.to_array()
        return self.g(v) * np.sign(v) / p[_SIGMA0]


class LuGre(FrictionModel):
    """LuGre dynamic friction, eqs. (4)-(6), with the paper's split stiffness.

    Parameters
    ----------
    sigma0 : float
        Bristle stiffness in the state equation [N/m], eq. (4); > 0.
    beta0 : float
        Bristle stiffness in the force [N/m], eq. (5); > 0.
    beta1 : float
        Bristle damping [N s/m], eq. (5); >= 0.
    Fc : float
        Coulomb friction level [N], eq. (6), for v >= 0; > 0.
    Fs : float
        Stiction level [N], eq. (6), for v >= 0; >= Fc.
    vs : float
        Stribeck velocity [m/s], eq. (6); > 0.
    sigma2 : float
        Optional viscous friction [N s/m] added to eq. (5), for v >= 0; >= 0.
    F0 : float
        Constant force offset [N], any sign, added to the friction force always
        (at rest too): ``F_f = beta0 z + beta1 z' + sigma2(v) v + F0``. Default 0.
    Fc_neg : float, optional
        Coulomb level for v < 0 [N] (a magnitude); > 0. None: ``Fc``.
    Fs_neg : float, optional
        Stiction level for v < 0 [N] (a magnitude); >= ``Fc_neg``. None: ``Fs``.
    sigma2_neg : float, optional
        Viscous friction for v < 0 [N s/m]; >= 0. None: ``sigma2``.
    """

    kind: ClassVar[int] = DYNAMIC
    sigma0: float = Field(1e5, gt=0, description="bristle stiffness, state eq. [N/m], eq. (4)")
    beta0: float = Field(1e5, gt=0, description="bristle stiffness, force [N/m], eq. (5)")
    beta1: float = Field(316.2, ge=0, description="bristle damping [N s/m], eq. (5)")
    Fc: float = Field(1.0, gt=0, description="Coulomb level [N], eq. (6)")
    Fs: float = Field(1.5, gt=0, description="stiction level [N], eq. (6)")
    vs: float = Field(1e-3, gt=0, description="Stribeck velocity [m/s], eq. (6)")
    sigma2: float = Field(0.0, ge=0, description="viscous friction [N s/m]")
    F0: float = _offset_field()
    Fc_neg: float | None = _coulomb_neg_field()
    Fs_neg: float | None = _stiction_neg_field()
    sigma2_neg: float | None = _viscous_neg_field()

    @model_validator(mode="after")
    def _fs_above_fc(self) -> LuGre:
        return _check_negative_side(_check_stiction_above_coulomb(self))

    def to_array(self) -> np.ndarray:
        return np.array(
            [DYNAMIC, self.sigma0, self.beta0, self.beta1, self.Fc, self.Fs, self.vs, self.sigma2,
             *self._negative_side()],
            dtype=np.float64,
        )  # fmt: skip


class Dahl(FrictionModel):
    """Dahl model: ``z' = v - sigma0 |v| / Fc z``, ``F = sigma0 z + sigma2 v + F0``.

    ``Fc_neg`` and ``sigma2_neg`` replace ``Fc`` and ``sigma2`` for v < 0.

    Parameters
    ----------
    sigma0 : float
        Rest stiffness [N/m]; > 0.
    Fc : float
        Coulomb level [N], for v >= 0; > 0.
    sigma2 : float
        Viscous friction [N s/m], for v >= 0; >= 0.
    F0 : float
        Constant force offset [N], any sign, added always (at rest too). Default 0.
    Fc_neg : float, optional
        Coulomb level for v < 0 [N] (a magnitude); > 0. None: ``Fc``.
    sigma2_neg : float, optional
        Viscous friction for v < 0 [N s/m]; >= 0. None: ``sigma2``.
    """

    kind: ClassVar[int] = DYNAMIC
    sigma0: float = Field(1e5, gt=0, description="rest stiffness [N/m]")
    Fc: float = Field(1.0, gt=0, description="Coulomb level [N]")
    sigma2: float = Field(0.0, ge=0, description="viscous friction [N s/m]")
    F0: float = _offset_field()
    Fc_neg: float | None = _coulomb_neg_field()
    sigma2_neg: float | None = _viscous_neg_field()

    def to_array(self) -> np.ndarray:
        return np.array(
            [DYNAMIC, self.sigma0, self.sigma0, 0.0, self.Fc, self.Fc, 1.0, self.sigma2,
             *self._negative_side()],
            dtype=np.float64,
        )  # fmt: skip


class Stribeck(FrictionModel):
    """Static Stribeck friction ``F = g(v) sign(v) + sigma2 v + F0``, g of eq. (6).

    A static map has no presliding: at v = 0 it gives ``F0`` (0 N by
    default; no stiction memory). Use LuGre for stick-slip and presliding.
    ``Fc_neg``, ``Fs_neg``, ``sigma2_neg`` replace ``Fc``, ``Fs``, ``sigma2``
    for v < 0.

    Parameters
    ----------
    Fc : float
        Coulomb level [N], for v >= 0; > 0.
    Fs : float
        Stiction level [N], for v >= 0; >= Fc.
    vs : float
        Stribeck velocity [m/s]; > 0.
    sigma2 : float
        Viscous friction [N s/m], for v >= 0; >= 0.
    F0 : float
        Constant force offset [N], any sign, added always (at rest too). Default 0.
    Fc_neg : float, optional
        Coulomb level for v < 0 [N] (a magnitude); > 0. None: ``Fc``.
    Fs_neg : float, optional
        Stiction level for v < 0 [N] (a magnitude); >= ``Fc_neg``. None: ``Fs``.
    sigma2_neg : float, optional
        Viscous friction for v < 0 [N s/m]; >= 0. None: ``sigma2``.
    """

    kind: ClassVar[int] = STATIC
    Fc: float = Field(1.0, gt=0, description="Coulomb level [N]")
    Fs: float = Field(1.5, gt=0, description="stiction level [N]")
    vs: float = Field(1e-3, gt=0, description="Stribeck velocity [m/s]")
    sigma2: float = Field(0.0, ge=0, description="viscous friction [N s/m]")
    F0: float = _offset_field()
    Fc_neg: float | None = _coulomb_neg_field()
    Fs_neg: float | None = _stiction_neg_field()
    sigma2_neg: float | None = _viscous_neg_field()

    @model_validator(mode="after")
    def _fs_above_fc(self) -> Stribeck:
        return _check_negative_side(_check_stiction_above_coulomb(self))

    def to_array(self) -> np.ndarray:
        return np.array(
            [STATIC, 1.0, 1.0, 0.0, self.Fc, self.Fs, self.vs, self.sigma2,
             *self._negative_side()],
            dtype=np.float64,
        )  # fmt: skip


class CoulombViscous(FrictionModel):
    """Coulomb plus viscous friction ``F = Fc sign(v) + sigma2 v + F0``.

    ``Fc_neg`` and ``sigma2_neg`` replace ``Fc`` and ``sigma2`` for v < 0.

    Parameters
    ----------
    Fc : float
        Coulomb level [N], for v >= 0; > 0.
    sigma2 : float
        Viscous friction [N s/m], for v >= 0; >= 0.
    F0 : float
        Constant force offset [N], any sign, added always (at rest too). Default 0.
    Fc_neg : float, optional
        Coulomb level for v < 0 [N] (a magnitude); > 0. None: ``Fc``.
    sigma2_neg : float, optional
        Viscous friction for v < 0 [N s/m]; >= 0. None: ``sigma2``.
    """

    kind: ClassVar[int] = STATIC
    Fc: float = Field(1.0, gt=0, description="Coulomb level [N]")
    sigma2: float = Field(0.0, ge=0, description="viscous friction [N s/m]")
    F0: float = _offset_field()
    Fc_neg: float | None = _coulomb_neg_field()
    sigma2_neg: float | None = _viscous_neg_field()

    def to_array(self) -> np.ndarray:
        return np.array(
            [STATIC, 1.0, 1.0, 0.0, self.Fc, self.Fc, 1.0, self.sigma2, *self._negative_side()],
            np.float64,
        )


FRICTION_MODELS: dict[str, type[FrictionModel]] = {
    "lugre": LuGre,
    "dahl": Dahl,
    "stribeck": Stribeck,
    "coulomb_viscous": CoulombViscous,
}


def force_response(
    model: FrictionModel,
    t: np.ndarray,
    v: np.ndarray,
    *,
    z0: float = 0.0,
    max_rate_step: float = 0.05,
    return_state: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Friction force for a prescribed velocity history.

    Velocity is linear between the samples; eq. (4) is integrated by RK4
    sub-stepped so that ``sigma0 |v| / min(Fc, Fc_neg) * h <= max_rate_step`` and split
    exactly at every zero crossing of v (where eq. (4) has a kink).

    Parameters
    ----------
    model : FrictionModel
        Any model of this module.
    t : array, shape (n,)
        Strictly increasing sample times [s].
    v : array, shape (n,)
        Velocity at those times [m/s].
    z0 : float
        Initial bristle deflection [m] (default 0).
    max_rate_step : float
        Bound on ``rate * h`` of the sub-steps (accuracy knob; default 0.05).
    return_state : bool
        Also return z at the samples.

    Returns
    -------
    F : array, shape (n,)
        Friction force [N] at each t; and ``z`` [m] if ``return_state``.
    """
    t = np.ascontiguousarray(t, dtype=np.float64)
    v = np.ascontiguousarray(v, dtype=np.float64)
    if t.ndim != 1 or v.shape != t.shape:
        raise ParameterError(f"t and v must be 1-D of equal length, got {t.shape} and {v.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise ParameterError("t and v must be finite (no NaN or inf)")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise ParameterError("t must be strictly increasing")
    if not max_rate_step > 0:
        raise ParameterError(f"max_rate_step = {max_rate_step!r}: must be > 0")
    fp = model.to_array()
    if fp[_KIND] == DYNAMIC and t.size > 1:
        # sub-steps _integrate_z takes, bounded before the compiled cast to int
        rate = fp[_SIGMA0] * np.max(np.abs(v)) / min(fp[_FC], fp[_FC_NEG])
        steps = rate * float(np.sum(np.diff(t))) / max_rate_step + t.size
        if not steps <= MAX_FORCE_RESPONSE_STEPS:
            raise ParameterError(
                f"force_response: about {steps:.3g} RK4 sub-steps needed (sigma0 |v|_max / Fc "
                f"= {rate:.3g} 1/s over {t[-1] - t[0]:.3g} s at max_rate_step = "
                f"{max_rate_step:g}); the limit is {MAX_FORCE_RESPONSE_STEPS:.0e}"
            )
    force = np.empty_like(t)
    z = np.empty_like(t)
    _force_response_kernel(t, v, fp, float(z0), float(max_rate_step), force, z)
    return (force, z) if return_state else force


__all__ = [
    "FRICTION_MODELS",
    "LAYOUT",
    "PACKED_SIZE",
    "CoulombViscous",
    "Dahl",
    "FrictionModel",
    "LuGre",
    "Stribeck",
    "force_response",
]
