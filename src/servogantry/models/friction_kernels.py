"""The compiled friction kernels and the packed layout they read.

The friction models of :mod:`servogantry.models.friction` pack into the
float64 array described there (:data:`LAYOUT`, :data:`PACKED_SIZE` entries,
index constants ``I_KIND`` ... ``I_SIGMA2_NEG``); the functions here are
what the simulator's compiled loops, the C translator and
:func:`~servogantry.models.friction.force_response` run on it. Import them
from :mod:`servogantry.models.friction` (which re-exports them).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from servogantry.compiled import announce_compilation
from servogantry.models.base import ParameterError

announce_compilation()  # a first compilation of this module's kernels says so

DYNAMIC = 0
STATIC = 1

#: Most RK4 sub-steps :func:`~servogantry.models.friction.force_response` takes (about a
#: minute of work).
MAX_FORCE_RESPONSE_STEPS = 1e9

#: Names of the packed friction array's entries, in order.
LAYOUT = ("kind", "sigma0", "beta0", "beta1", "Fc", "Fs", "vs", "sigma2",
          "F0", "Fc_neg", "Fs_neg", "sigma2_neg")  # fmt: skip
#: Length of the packed friction array (``FrictionModel.to_array``).
PACKED_SIZE = len(LAYOUT)
# indices into the packed friction array, in the order of LAYOUT (one assignment each:
# the API reference lists them)
I_KIND = 0
I_SIGMA0 = 1
I_BETA0 = 2
I_BETA1 = 3
I_FC = 4
I_FS = 5
I_VS = 6
I_SIGMA2 = 7
I_F0 = 8
I_FC_NEG = 9
I_FS_NEG = 10
I_SIGMA2_NEG = 11
# the same, for the kernels
_KIND, _SIGMA0, _BETA0, _BETA1, _FC, _FS, _VS, _SIGMA2 = range(8)
_F0, _FC_NEG, _FS_NEG, _SIGMA2_NEG = I_F0, I_FC_NEG, I_FS_NEG, I_SIGMA2_NEG


@nb.njit(cache=True, inline="always")
def stribeck_g(v, fp):
    """Stribeck curve ``g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)`` [N], eq. (6);
    ``Fc_neg``, ``Fs_neg`` in place of ``Fc``, ``Fs`` for ``v < 0``.

    Parameters
    ----------
    v : float
        Velocity [m/s].
    fp : array, shape (PACKED_SIZE,)
        Packed friction (:data:`LAYOUT`).
    """
    w = v / fp[_VS]
    if v < 0.0:
        return fp[_FC_NEG] + (fp[_FS_NEG] - fp[_FC_NEG]) * math.exp(-(w * w))
    return fp[_FC] + (fp[_FS] - fp[_FC]) * math.exp(-(w * w))


@nb.njit(cache=True, inline="always")
def viscous_coefficient(v, fp):
    """Viscous coefficient ``sigma2`` [N s/m] at velocity ``v``: ``sigma2_neg`` for ``v < 0``.

    Parameters
    ----------
    v, fp : float, array
        Velocity [m/s] and packed friction, as for :func:`stribeck_g`.
    """
    if v < 0.0:
        return fp[_SIGMA2_NEG]
    return fp[_SIGMA2]


@nb.njit(cache=True, inline="always")
def friction_state_rate(v, z, fp):
    """Bristle deflection rate ``z' = v - sigma0 |v| / g(v) z`` [m/s], eq. (4); 0 for a
    static map.

    Parameters
    ----------
    v : float
        Velocity [m/s].
    z : float
        Bristle deflection [m].
    fp : array, shape (PACKED_SIZE,)
        Packed friction (:data:`LAYOUT`).
    """
    if fp[_KIND] != DYNAMIC:
        return 0.0
    return v - fp[_SIGMA0] * abs(v) / stribeck_g(v, fp) * z


@nb.njit(cache=True, inline="always")
def friction_force(v, z, zdot, fp):
    """Friction force [N]: ``beta0 z + beta1 z' + sigma2(v) v + F0``, eq. (5), or the
    static map ``g(v) sign(v) + sigma2(v) v + F0``.

    Parameters
    ----------
    v : float
        Velocity [m/s].
    z : float
        Bristle deflection [m] (unused by a static map).
    zdot : float
        Its rate [m/s], :func:`friction_state_rate`.
    fp : array, shape (PACKED_SIZE,)
        Packed friction (:data:`LAYOUT`).
    """
    if fp[_KIND] == DYNAMIC:
        return fp[_BETA0] * z + fp[_BETA1] * zdot + viscous_coefficient(v, fp) * v + fp[_F0]
    sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    return stribeck_g(v, fp) * sgn + viscous_coefficient(v, fp) * v + fp[_F0]


def checked_history(t, v, fp, max_rate_step: float) -> tuple[np.ndarray, np.ndarray]:
    """``(t, v)`` of :func:`~servogantry.models.friction.force_response` as contiguous
    float64, checked: 1-D of equal length, finite, ``t`` strictly increasing,
    ``max_rate_step > 0`` and the RK4 sub-steps of eq. (4) for the packed friction ``fp``
    (``sigma0 |v|_max / min(Fc, Fc_neg)`` over the span) within
    :data:`MAX_FORCE_RESPONSE_STEPS`, bounded before the compiled cast to int.

    Parameters
    ----------
    t, v : array_like
        Sample times [s] and velocities [m/s].
    fp : array, shape (PACKED_SIZE,)
        Packed friction (:data:`LAYOUT`).
    max_rate_step : float
        Bound on ``rate * h`` of the sub-steps.

    Raises
    ------
    ParameterError
        One of the above fails.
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
    if fp[_KIND] == DYNAMIC and t.size > 1:
        rate = fp[_SIGMA0] * np.max(np.abs(v)) / min(fp[_FC], fp[_FC_NEG])
        steps = rate * float(np.sum(np.diff(t))) / max_rate_step + t.size
        if not steps <= MAX_FORCE_RESPONSE_STEPS:
            raise ParameterError(
                f"force_response: about {steps:.3g} RK4 sub-steps needed (sigma0 |v|_max / Fc "
                f"= {rate:.3g} 1/s over {t[-1] - t[0]:.3g} s at max_rate_step = "
                f"{max_rate_step:g}); the limit is {MAX_FORCE_RESPONSE_STEPS:.0e}"
            )
    return t, v
