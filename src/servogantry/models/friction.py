"""Friction models behind one interface: LuGre, Dahl, static Stribeck, Coulomb + viscous.

All models pack into one float64 layout of :data:`PACKED_SIZE` (12) entries
read by the compiled kernels (:data:`LAYOUT`, index constants ``I_KIND`` ...
``I_SIGMA2_NEG``)::

    [kind, sigma0, beta0, beta1, Fc, Fs, vs, sigma2, F0, Fc_neg, Fs_neg, sigma2_neg]

``kind`` 0 is the dynamic single-state family of eqs. (4)-(6) (LuGre; Dahl
is the special case ``beta0 = sigma0``, ``beta1 = 0``, ``Fs = Fc``); kind 1
is a static map of velocity, ``F = g(v) sign(v) + sigma2 v + F0``.

Every model also has a constant force offset ``F0`` [N] (any sign, added to
the friction force always, at rest too: a cable's pull, a gravity component)
and levels for ``v < 0``: ``Fc_neg``, ``Fs_neg`` (models with a stiction
level), ``sigma2_neg``; ``Fc``, ``Fs``, ``sigma2`` apply for ``v >= 0``. Left
out (None) they are the positive ones (packed resolved: such a model runs
exactly as before). ``g(v)`` of eq. (6) takes ``Fc_neg, Fs_neg`` for
``v < 0`` in the state equation (4) and in the steady state alike; the force
is ``beta0 z + beta1 z' + sigma2(v) v + F0`` (eq. (5)), its steady state at
constant ``v != 0`` ``sign(v) g(v) beta0/sigma0 + sigma2(v) v + F0``.

Public name: ``servogantry.friction`` (this very module).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numba as nb
import numpy as np
from pydantic import Field, model_serializer, model_validator

from servogantry.compiled import announce_compilation
from servogantry.models.base import Params
from servogantry.models.friction_kernels import (
    DYNAMIC,
    I_BETA0,
    I_BETA1,
    I_F0,
    I_FC,
    I_FC_NEG,
    I_FS,
    I_FS_NEG,
    I_KIND,
    I_SIGMA0,
    I_SIGMA2,
    I_SIGMA2_NEG,
    I_VS,
    LAYOUT,
    MAX_FORCE_RESPONSE_STEPS,
    PACKED_SIZE,
    STATIC,
    checked_history,
    friction_force,
    friction_state_rate,
    stribeck_g,
    viscous_coefficient,
)

announce_compilation()  # a first compilation of this module's kernels says so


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
    fc = min(fp[I_FC], fp[I_FC_NEG])
    n = int(math.ceil(fp[I_SIGMA0] * vmax / fc * dt / max_rate_step))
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


#: Constraints and descriptions of the optional fields, shared by the four models.
_F0 = {"default": 0.0, "description": "constant force offset, any sign, added always [N]"}
_FC_NEG = {"default": None, "gt": 0, "description": "Coulomb level for v < 0 [N]; None: Fc"}
_FS_NEG = {"default": None, "gt": 0, "description": "stiction level for v < 0 [N]; None: Fs"}
_SIGMA2_NEG = {"default": None, "ge": 0, "description": "viscous, v < 0 [N s/m]; None: sigma2"}

#: The direction-dependent fields and the positive field each defaults to.
NEGATIVE_SIDE = {"Fc_neg": "Fc", "Fs_neg": "Fs", "sigma2_neg": "sigma2"}
_OPTIONAL_DEFAULTS = {"F0": 0.0, **dict.fromkeys(NEGATIVE_SIDE)}


class FrictionModel(Params):
    """Interface of every friction model.

    Subclasses define ``to_array()`` (the packed layout above); the methods
    here are then shared. Every model has these optional fields (the
    module docstring; ``Fs_neg`` only with a stiction level ``Fs``):

    Parameters
    ----------
    F0 : float
        Constant force offset [N], any sign, added to the friction force always
        (at rest too), e.g. a cable's pull. Default 0.
    Fc_neg : float, optional
        Coulomb level for v < 0 [N] (a magnitude); > 0. None: ``Fc``.
    Fs_neg : float, optional
        Stiction level for v < 0 [N] (a magnitude); >= ``Fc_neg``. None: ``Fs``.
    sigma2_neg : float, optional
        Viscous friction for v < 0 [N s/m]; >= 0. None: ``sigma2``.
    """

    kind: ClassVar[int]

    def to_array(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    @model_serializer(mode="wrap")
    def _dump_without_defaults_of_the_options(self, handler):
        """Dumps leave ``F0``, ``Fc_neg``, ``Fs_neg``, ``sigma2_neg`` out at their defaults:
        a symmetric model's records, files and hashes are those it had before them."""
        data = handler(self)
        optional = _OPTIONAL_DEFAULTS
        return {k: v for k, v in data.items() if not (k in optional and v == optional[k])}

    def resolved(self, name: str) -> float:
        """``Fc_neg``, ``Fs_neg`` or ``sigma2_neg``, None resolved to the positive value
        (``Fs_neg`` of a model without ``Fs``: its ``Fc_neg``)."""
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
        neg, pos = p[[I_FC_NEG, I_FS_NEG, I_SIGMA2_NEG]], p[[I_FC, I_FS, I_SIGMA2]]
        return bool(p[I_F0] == 0.0 and np.array_equal(neg, pos))

    def g(self, v: np.ndarray) -> np.ndarray:
        """Stribeck curve ``g(v)`` [N], eq. (6), vectorised; the ``v < 0`` levels below 0."""
        p = self.to_array()
        v = np.asarray(v, dtype=np.float64)
        neg = v < 0.0
        fc = np.where(neg, p[I_FC_NEG], p[I_FC])
        fs = np.where(neg, p[I_FS_NEG], p[I_FS])
        return fc + (fs - fc) * np.exp(-((v / p[I_VS]) ** 2))

    def viscous(self, v: np.ndarray) -> np.ndarray:
        """Viscous coefficient ``sigma2(v)`` [N s/m]: ``sigma2_neg`` for ``v < 0``, vectorised."""
        p = self.to_array()
        return np.where(np.asarray(v, dtype=np.float64) < 0.0, p[I_SIGMA2_NEG], p[I_SIGMA2])

    def steady_state_force(self, v: np.ndarray) -> np.ndarray:
        """Steady-state force at constant velocity [N] (array in, array out).

        ``F_ss = beta0/sigma0 g(v) sign(v) + sigma2(v) v + F0`` for the dynamic
        models (``z_ss = g(v) sign(v) / sigma0``, docs/theory.md section 2), and
        ``g(v) sign(v) + sigma2(v) v + F0`` for the static ones; ``g`` and
        ``sigma2`` of the direction of ``v``. At ``v = 0``: ``F0``.
        """
        p = self.to_array()
        v = np.asarray(v, dtype=np.float64)
        scale = p[I_BETA0] / p[I_SIGMA0] if self.is_dynamic else 1.0
        return scale * self.g(v) * np.sign(v) + self.viscous(v) * v + p[I_F0]

    def steady_state_z(self, v: np.ndarray) -> np.ndarray:
        """Steady-state bristle deflection ``g(v) sign(v) / sigma0`` [m] (dynamic models)."""
        p = self.to_array()
        return self.g(v) * np.sign(v) / p[I_SIGMA0]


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
    F0, Fc_neg, Fs_neg, sigma2_neg : float, optional
        Offset [N] and the levels for v < 0 (:class:`FrictionModel`):
        ``F_f = beta0 z + beta1 z' + sigma2(v) v + F0``, ``g`` of the direction.
    """

    kind: ClassVar[int] = DYNAMIC
    sigma0: float = Field(1e5, gt=0, description="bristle stiffness, state eq. [N/m], eq. (4)")
    beta0: float = Field(1e5, gt=0, description="bristle stiffness, force [N/m], eq. (5)")
    beta1: float = Field(316.2, ge=0, description="bristle damping [N s/m], eq. (5)")
    Fc: float = Field(1.0, gt=0, description="Coulomb level [N], eq. (6)")
    Fs: float = Field(1.5, gt=0, description="stiction level [N], eq. (6)")
    vs: float = Field(1e-3, gt=0, description="Stribeck velocity [m/s], eq. (6)")
    sigma2: float = Field(0.0, ge=0, description="viscous friction [N s/m]")
    F0: float = Field(**_F0)
    Fc_neg: float | None = Field(**_FC_NEG)
    Fs_neg: float | None = Field(**_FS_NEG)
    sigma2_neg: float | None = Field(**_SIGMA2_NEG)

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
    F0, Fc_neg, sigma2_neg : float, optional
        Offset [N] and the levels for v < 0 (:class:`FrictionModel`).
    """

    kind: ClassVar[int] = DYNAMIC
    sigma0: float = Field(1e5, gt=0, description="rest stiffness [N/m]")
    Fc: float = Field(1.0, gt=0, description="Coulomb level [N]")
    sigma2: float = Field(0.0, ge=0, description="viscous friction [N s/m]")
    F0: float = Field(**_F0)
    Fc_neg: float | None = Field(**_FC_NEG)
    sigma2_neg: float | None = Field(**_SIGMA2_NEG)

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
    F0, Fc_neg, Fs_neg, sigma2_neg : float, optional
        Offset [N] and the levels for v < 0 (:class:`FrictionModel`).
    """

    kind: ClassVar[int] = STATIC
    Fc: float = Field(1.0, gt=0, description="Coulomb level [N]")
    Fs: float = Field(1.5, gt=0, description="stiction level [N]")
    vs: float = Field(1e-3, gt=0, description="Stribeck velocity [m/s]")
    sigma2: float = Field(0.0, ge=0, description="viscous friction [N s/m]")
    F0: float = Field(**_F0)
    Fc_neg: float | None = Field(**_FC_NEG)
    Fs_neg: float | None = Field(**_FS_NEG)
    sigma2_neg: float | None = Field(**_SIGMA2_NEG)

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
    F0, Fc_neg, sigma2_neg : float, optional
        Offset [N] and the levels for v < 0 (:class:`FrictionModel`).
    """

    kind: ClassVar[int] = STATIC
    Fc: float = Field(1.0, gt=0, description="Coulomb level [N]")
    sigma2: float = Field(0.0, ge=0, description="viscous friction [N s/m]")
    F0: float = Field(**_F0)
    Fc_neg: float | None = Field(**_FC_NEG)
    sigma2_neg: float | None = Field(**_SIGMA2_NEG)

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
    fp = model.to_array()
    t, v = checked_history(t, v, fp, max_rate_step)
    force = np.empty_like(t)
    z = np.empty_like(t)
    _force_response_kernel(t, v, fp, float(z0), float(max_rate_step), force, z)
    return (force, z) if return_state else force


__all__ = [
    "DYNAMIC", "FRICTION_MODELS", "I_BETA0", "I_BETA1", "I_F0", "I_FC", "I_FC_NEG", "I_FS",
    "I_FS_NEG", "I_KIND", "I_SIGMA0", "I_SIGMA2", "I_SIGMA2_NEG", "I_VS", "LAYOUT",
    "MAX_FORCE_RESPONSE_STEPS", "PACKED_SIZE", "STATIC", "CoulombViscous", "Dahl",
    "FrictionModel", "LuGre", "Stribeck", "force_response", "friction_force",
    "friction_state_rate", "stribeck_g", "viscous_coefficient",
]  # fmt: skip
