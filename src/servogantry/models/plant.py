"""Compiled plant of eqs. (1)-(6): right-hand side and the per-sample integrators.

State ``x = [x1, x2, z]``: position [m], velocity [m/s], bristle deflection
[m]. Plant right-hand sides take ``(t, x, force, params...)``
(python-control's ``(t, x, u, params)`` order). Packed layouts: axis
``[M, C, K, K_F K_u, u_max]`` (``Axis.to_array``), friction
(``models.friction``), disturbance (``Disturbance.to_array``).

Two schemes advance the plant over one control period (``Integrator.method``):
classic RK4 with a fixed number of sub-steps (the anchor's scheme) and
Dormand-Prince 5 with located velocity reversals (eq. (4) has a kink at
``x2 = 0`` through ``|x2|``; a step across it is only second-order accurate
whatever the method, so a step whose velocity changes sign is redone as two
steps that meet at the reversal). The hot path is compiled with numpy's
error model (no zero-division checks: a division by zero gives inf or NaN,
which the engine reports as divergence). The common case, LuGre friction
with a sine-only disturbance, runs a specialised right-hand side with no
run-time model branches (about 1.4x faster than the general one).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from servogantry.compiled import HOT, INLINE
from servogantry.models.friction import (
    DYNAMIC,
    friction_force,
    friction_state_rate,
    stribeck_g,
)

N_STATES = 3
TWO_PI = 2.0 * math.pi
RK4 = 0
DP5 = 1
#: ``Integrator.method`` name -> compiled scheme id.
METHODS = {"rk4": RK4, "dp5": DP5}
#: Rows of the scratch array ``work`` the plant steps need.
WORK_ROWS = 9

# Dormand-Prince 5(4) tableau (Hairer, Norsett & Wanner, Table II.5.2): the
# stage times c, the stage weights a (row i: stage i + 1) and the 5th-order
# weights b (= the last row of a: the scheme is FSAL).
_DP_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_DP_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])  # fmt: skip


@nb.njit(**HOT)
def disturbance_force(t, y, dp):
    """External force ``d(t, y)`` [N] from the packed disturbance ``dp``."""
    d = 0.0
    n = int(dp[0])
    for i in range(n):
        a = dp[1 + 3 * i]
        f = dp[2 + 3 * i]
        ph = dp[3 + 3 * i]
        d += a * math.sin(TWO_PI * f * t + ph)
    j = 1 + 3 * n
    m = int(dp[j])
    for i in range(m):
        if t >= dp[j + 1 + 2 * i]:
            d += dp[j + 2 + 2 * i]
    r = j + 1 + 2 * m
    if dp[r] != 0.0:
        d += dp[r] * math.sin(TWO_PI * y / dp[r + 1] + dp[r + 2])
    return d


@nb.njit(**HOT)
def plant_slopes(t, x1, x2, z, force, ap, fp, dp):
    """Eqs. (2) and (4): ``(x1', x2', z')`` with ``M x2' = F - C x2 - K x1 - F_f + d``.

    ``force`` is the applied actuator force ``K_F K_u u`` [N]; any friction
    model and disturbance.
    """
    zdot = friction_state_rate(x2, z, fp)
    ff = friction_force(x2, z, zdot, fp)
    d = disturbance_force(t, x1, dp)
    return x2, (force - ap[1] * x2 - ap[2] * x1 - ff + d) / ap[0], zdot


@nb.njit(**INLINE)
def lugre_sine_slopes(t, x1, x2, z, force, ap, fp, dp):
    """:func:`plant_slopes` for LuGre friction (eqs. (4)-(6)) and a disturbance
    of sines only: the same arithmetic without the model branches."""
    w = x2 / fp[6]
    g = fp[4] + (fp[5] - fp[4]) * math.exp(-(w * w))
    zdot = x2 - fp[1] * abs(x2) / g * z
    ff = fp[2] * z + fp[3] * zdot + fp[7] * x2
    d = 0.0
    for i in range(int(dp[0])):
        d += dp[1 + 3 * i] * math.sin(TWO_PI * dp[2 + 3 * i] * t + dp[3 + 3 * i])
    return x2, (force - ap[1] * x2 - ap[2] * x1 - ff + d) / ap[0], zdot


@nb.njit(**HOT)
def is_lugre_with_sines(fp, dp):
    """True when :func:`lugre_sine_slopes` applies: dynamic friction, and a
    disturbance without steps or position ripple."""
    j = 1 + 3 * int(dp[0])
    return fp[0] == DYNAMIC and dp[j] == 0.0 and dp[j + 1] == 0.0


@nb.njit(**INLINE)
def any_slopes(special, t, x1, x2, z, force, ap, fp, dp):
    """:func:`lugre_sine_slopes` if ``special`` else :func:`plant_slopes`."""
    if special:
        return lugre_sine_slopes(t, x1, x2, z, force, ap, fp, dp)
    return plant_slopes(t, x1, x2, z, force, ap, fp, dp)


@nb.njit(**HOT)
def plant_rhs(t, x, force, ap, fp, dp, dx):
    """:func:`plant_slopes` on arrays: writes ``x'`` into the preallocated ``dx``."""
    dx[0], dx[1], dx[2] = plant_slopes(t, x[0], x[1], x[2], force, ap, fp, dp)


@nb.njit(**HOT)
def substep_count(x, fp, Ts, substeps, max_rate_step):
    """Sub-steps for one sample: at least ``substeps``, more when the LuGre
    rate ``sigma0 |x2| / g(x2)`` times the sub-step exceeds ``max_rate_step``."""
    n = substeps
    if fp[0] == DYNAMIC and max_rate_step > 0.0:
        rate = fp[1] * abs(x[1]) / stribeck_g(x[1], fp)
        need = int(math.ceil(rate * Ts / max_rate_step))
        if need > n:
            n = need
    return n


# The two RK4 loops below differ only in the right-hand side they call: numba
# cannot cache a loop that takes the right-hand side as an argument, and a
# run-time branch per evaluation costs about 20 %.
@nb.njit(**INLINE)
def _rk4_lugre_sines(t0, h, n, x1, x2, z, force0, slope, ap, fp, dp):
    """``n`` RK4 steps of :func:`lugre_sine_slopes`; force ``force0 + slope (t - t0)``."""
    for j in range(n):
        tj = j * h
        t = t0 + tj
        fa = force0 + slope * tj
        fm = force0 + slope * (tj + 0.5 * h)
        fb = force0 + slope * (tj + h)
        a1, a2, a3 = lugre_sine_slopes(t, x1, x2, z, fa, ap, fp, dp)
        b1, b2, b3 = lugre_sine_slopes(t + 0.5 * h, x1 + 0.5 * h * a1, x2 + 0.5 * h * a2,
                                       z + 0.5 * h * a3, fm, ap, fp, dp)  # fmt: skip
        c1, c2, c3 = lugre_sine_slopes(t + 0.5 * h, x1 + 0.5 * h * b1, x2 + 0.5 * h * b2,
                                       z + 0.5 * h * b3, fm, ap, fp, dp)  # fmt: skip
        d1, d2, d3 = lugre_sine_slopes(t + h, x1 + h * c1, x2 + h * c2, z + h * c3, fb,
                                       ap, fp, dp)  # fmt: skip
        x1 = x1 + h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        x2 = x2 + h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        z = z + h / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
    return x1, x2, z


@nb.njit(**INLINE)
def _rk4_general(t0, h, n, x1, x2, z, force0, slope, ap, fp, dp):
    """:func:`_rk4_lugre_sines` for any plant (:func:`plant_slopes`)."""
    for j in range(n):
        tj = j * h
        t = t0 + tj
        fa = force0 + slope * tj
        fm = force0 + slope * (tj + 0.5 * h)
        fb = force0 + slope * (tj + h)
        a1, a2, a3 = plant_slopes(t, x1, x2, z, fa, ap, fp, dp)
        b1, b2, b3 = plant_slopes(t + 0.5 * h, x1 + 0.5 * h * a1, x2 + 0.5 * h * a2,
                                  z + 0.5 * h * a3, fm, ap, fp, dp)  # fmt: skip
        c1, c2, c3 = plant_slopes(t + 0.5 * h, x1 + 0.5 * h * b1, x2 + 0.5 * h * b2,
                                  z + 0.5 * h * b3, fm, ap, fp, dp)  # fmt: skip
        d1, d2, d3 = plant_slopes(t + h, x1 + h * c1, x2 + h * c2, z + h * c3, fb, ap, fp, dp)
        x1 = x1 + h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        x2 = x2 + h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        z = z + h / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
    return x1, x2, z


@nb.njit(**INLINE)
def plant_step_rk4(t0, Ts, x, force0, force1, ap, fp, dp, substeps, max_rate_step, work):
    """Advance ``x`` in place from ``t0`` to ``t0 + Ts`` (classic RK4).

    The force is linear from ``force0`` to ``force1`` over the sample
    (``force1 = force0``: zero-order hold). ``work`` is unused (the scratch
    of :func:`plant_step`). Returns the number of right-hand-side evaluations.
    """
    n = substep_count(x, fp, Ts, substeps, max_rate_step)
    h = Ts / n
    slope = (force1 - force0) / Ts
    if is_lugre_with_sines(fp, dp):
        x[0], x[1], x[2] = _rk4_lugre_sines(t0, h, n, x[0], x[1], x[2], force0, slope, ap, fp, dp)
    else:
        x[0], x[1], x[2] = _rk4_general(t0, h, n, x[0], x[1], x[2], force0, slope, ap, fp, dp)
    return 4 * n


@nb.njit(**INLINE)
def _dp5_trial(special, t, h, x, force_t, fslope, ap, fp, dp, k, out):
    """One Dormand-Prince 5 step of size ``h`` from ``(t, x)`` into ``out``.

    ``k[0]`` must hold the slope at ``(t, x)``; stages go to ``k[1..6]``
    (``k[6]``: the slope at the end, FSAL). ``force_t`` is the force at ``t``,
    changing at ``fslope`` [N/s].
    """
    for s in range(1, 7):
        for i in range(N_STATES):
            acc = 0.0
            for m in range(s):
                acc += _DP_A[s, m] * k[m, i]
            out[i] = x[i] + h * acc
        ts = t + _DP_C[s] * h
        k[s, 0], k[s, 1], k[s, 2] = any_slopes(
            special, ts, out[0], out[1], out[2], force_t + fslope * _DP_C[s] * h, ap, fp, dp
        )


@nb.njit(**HOT)
def _velocity_zero(v0, a0, v1, a1, h):
    """Fraction ``theta`` of the step where the cubic Hermite interpolant of
    the velocity (values ``v0, v1``, slopes ``a0, a1``) crosses zero; needs
    ``v0 v1 < 0``. Bisection to 1e-12 of the step (40 halvings)."""
    lo, hi = 0.0, 1.0
    for _ in range(40):
        th = 0.5 * (lo + hi)
        t2 = th * th
        t3 = t2 * th
        v = ((2 * t3 - 3 * t2 + 1) * v0 + (t3 - 2 * t2 + th) * h * a0
             + (-2 * t3 + 3 * t2) * v1 + (t3 - t2) * h * a1)  # fmt: skip
        if (v > 0.0) == (v0 > 0.0):
            lo = th
        else:
            hi = th
    return 0.5 * (lo + hi)


@nb.njit(**HOT)
def plant_step_dp5(t0, Ts, x, force0, force1, ap, fp, dp, substeps, max_rate_step, work):
    """Advance ``x`` from ``t0`` to ``t0 + Ts`` with Dormand-Prince 5, located reversals.

    ``substeps`` equal steps (more at speed, as :func:`substep_count`). A step
    whose velocity changes sign is redone as two: up to the zero of the
    velocity's cubic Hermite interpolant, then on to the step's end (restores
    the 5th order that the kink of ``|x2|`` in eq. (4) destroys). Force linear
    from ``force0`` to ``force1``. ``work``: (``WORK_ROWS``, 3) scratch.
    Returns the number of right-hand-side evaluations.
    """
    special = is_lugre_with_sines(fp, dp)
    n = substep_count(x, fp, Ts, substeps, max_rate_step)
    h = Ts / n
    fslope = (force1 - force0) / Ts
    k = work[0:7]
    out = work[7]
    mid = work[8]
    evals = 0
    for j in range(n):
        t = t0 + j * h
        ft = force0 + fslope * (j * h)
        k[0, 0], k[0, 1], k[0, 2] = any_slopes(special, t, x[0], x[1], x[2], ft, ap, fp, dp)
        _dp5_trial(special, t, h, x, ft, fslope, ap, fp, dp, k, out)
        evals += 7
        if x[1] * out[1] < 0.0:
            th = _velocity_zero(x[1], k[0, 1], out[1], k[6, 1], h)
            h1 = th * h
            _dp5_trial(special, t, h1, x, ft, fslope, ap, fp, dp, k, mid)
            t1 = t + h1
            f1 = ft + fslope * h1
            k[0, 0], k[0, 1], k[0, 2] = any_slopes(special, t1, mid[0], mid[1], mid[2], f1,
                                                   ap, fp, dp)  # fmt: skip
            _dp5_trial(special, t1, h - h1, mid, f1, fslope, ap, fp, dp, k, out)
            evals += 13
        x[0] = out[0]
        x[1] = out[1]
        x[2] = out[2]
    return evals


@nb.njit(**INLINE)
def plant_step(method, t0, Ts, x, force0, force1, ap, fp, dp, substeps, max_rate_step, work):
    """One control period with scheme ``method`` (``RK4`` or ``DP5``); see
    :func:`plant_step_rk4` and :func:`plant_step_dp5`."""
    if method == DP5:
        return plant_step_dp5(t0, Ts, x, force0, force1, ap, fp, dp, substeps, max_rate_step,
                              work)  # fmt: skip
    return plant_step_rk4(t0, Ts, x, force0, force1, ap, fp, dp, substeps, max_rate_step, work)
