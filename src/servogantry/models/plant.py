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
#: Most sub-steps per control period: ``Integrator.substeps``'s bound, the
#: bound of the sub-step count a stiff friction asks for (refused up front by
#: ``minimum_substeps``) and the cap of the per-sample count at speed.
MAX_SUBSTEPS = 100_000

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
def lugre_levels(x2, fp):
    """``(g(x2), sigma2(x2))`` of the direction of ``x2``: eq. (6) with ``Fc, Fs`` for
    ``x2 >= 0`` and ``Fc_neg, Fs_neg`` below, and the viscous coefficient of that
    direction (packed layout of :mod:`servogantry.models.friction`)."""
    w = x2 / fp[6]
    if x2 < 0.0:
        return fp[9] + (fp[10] - fp[9]) * math.exp(-(w * w)), fp[11]
    return fp[4] + (fp[5] - fp[4]) * math.exp(-(w * w)), fp[7]


@nb.njit(**INLINE)
def lugre_sine_slopes(t, x1, x2, z, force, ap, fp, dp):
    """:func:`plant_slopes` for LuGre friction (eqs. (4)-(6)) and a disturbance
    of sines only: the same arithmetic without the model branches (the
    direction of ``x2`` picks the levels, :func:`lugre_levels`; ``F0`` added)."""
    g, s2 = lugre_levels(x2, fp)
    zdot = x2 - fp[1] * abs(x2) / g * z
    ff = fp[2] * z + fp[3] * zdot + s2 * x2 + fp[8]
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


@nb.njit(**HOT)
def plant_rhs(t, x, force, ap, fp, dp, dx):
    """:func:`plant_slopes` on arrays: writes ``x'`` into the preallocated ``dx``."""
    dx[0], dx[1], dx[2] = plant_slopes(t, x[0], x[1], x[2], force, ap, fp, dp)


@nb.njit(**HOT)
def substep_count(x, fp, Ts, substeps, max_rate_step):
    """Sub-steps for one sample: at least ``substeps``, more when the LuGre
    rate ``sigma0 |x2| / g(x2)`` times the sub-step exceeds ``max_rate_step``;
    at most :data:`MAX_SUBSTEPS` (or ``substeps``)."""
    n = substeps
    if fp[0] == DYNAMIC and max_rate_step > 0.0:
        rate = fp[1] * abs(x[1]) / stribeck_g(x[1], fp)
        steps = rate * Ts / max_rate_step
        if not steps <= MAX_SUBSTEPS:  # also NaN and inf: bounded before the cast to int
            steps = MAX_SUBSTEPS
        need = int(math.ceil(steps))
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


# Dormand-Prince 5 tableau as scalars (the same values as _DP_A, _DP_C), for
# the straight-line stages below.
_C2, _C3, _C4, _C5 = _DP_C[1], _DP_C[2], _DP_C[3], _DP_C[4]
_A21 = _DP_A[1, 0]
_A31, _A32 = _DP_A[2, 0], _DP_A[2, 1]
_A41, _A42, _A43 = _DP_A[3, 0], _DP_A[3, 1], _DP_A[3, 2]
_A51, _A52, _A53, _A54 = _DP_A[4, 0], _DP_A[4, 1], _DP_A[4, 2], _DP_A[4, 3]
_A61, _A62, _A63, _A64, _A65 = _DP_A[5, 0], _DP_A[5, 1], _DP_A[5, 2], _DP_A[5, 3], _DP_A[5, 4]
_B1, _B3, _B4, _B5, _B6 = _DP_A[6, 0], _DP_A[6, 2], _DP_A[6, 3], _DP_A[6, 4], _DP_A[6, 5]


@nb.njit(**INLINE)
def lugre_sine_terms(t, x1, x2, z, force, ap, fp, dp):
    """:func:`lugre_sine_slopes` plus what the log and the sub-step count
    reuse: ``(x1', x2', z', friction force, disturbance, g(x2))``."""
    g, s2 = lugre_levels(x2, fp)
    zdot = x2 - fp[1] * abs(x2) / g * z
    ff = fp[2] * z + fp[3] * zdot + s2 * x2 + fp[8]
    d = 0.0
    for i in range(int(dp[0])):
        d += dp[1 + 3 * i] * math.sin(TWO_PI * dp[2 + 3 * i] * t + dp[3 + 3 * i])
    return x2, (force - ap[1] * x2 - ap[2] * x1 - ff + d) / ap[0], zdot, ff, d, g


# The stages of one Dormand-Prince 5 step, written out with scalar state:
# stages 2-6 and the 5th-order solution (row 7 of the tableau). The slope at
# the solution (stage 7, first-same-as-last) has weight zero in it; it is
# evaluated only where a reversal is located. The sums run in the tableau's
# order (a zero weight adds an exact zero), so the results are those of the
# loop over the tableau. Two copies, one per right-hand side (see the RK4
# loops above).
@nb.njit(**HOT)
def _dp5_stages_lugre_sines(t, h, x1, x2, z, a1, a2, a3, ft, fs, ap, fp, dp):
    """One step of size ``h`` from ``(t, x)`` with slope ``a`` there; force
    ``ft + fs (s - t)``; :func:`lugre_sine_slopes`. Returns the new state."""
    b1, b2, b3 = lugre_sine_slopes(t + _C2 * h, x1 + h * (_A21 * a1), x2 + h * (_A21 * a2),
                                   z + h * (_A21 * a3), ft + fs * _C2 * h, ap, fp, dp)  # fmt: skip
    c1, c2, c3 = lugre_sine_slopes(
        t + _C3 * h, x1 + h * (_A31 * a1 + _A32 * b1), x2 + h * (_A31 * a2 + _A32 * b2),
        z + h * (_A31 * a3 + _A32 * b3), ft + fs * _C3 * h, ap, fp, dp,
    )  # fmt: skip
    d1, d2, d3 = lugre_sine_slopes(
        t + _C4 * h, x1 + h * (_A41 * a1 + _A42 * b1 + _A43 * c1),
        x2 + h * (_A41 * a2 + _A42 * b2 + _A43 * c2), z + h * (_A41 * a3 + _A42 * b3 + _A43 * c3),
        ft + fs * _C4 * h, ap, fp, dp,
    )  # fmt: skip
    e1, e2, e3 = lugre_sine_slopes(
        t + _C5 * h, x1 + h * (_A51 * a1 + _A52 * b1 + _A53 * c1 + _A54 * d1),
        x2 + h * (_A51 * a2 + _A52 * b2 + _A53 * c2 + _A54 * d2),
        z + h * (_A51 * a3 + _A52 * b3 + _A53 * c3 + _A54 * d3), ft + fs * _C5 * h, ap, fp, dp,
    )  # fmt: skip
    f1, f2, f3 = lugre_sine_slopes(
        t + 1.0 * h, x1 + h * (_A61 * a1 + _A62 * b1 + _A63 * c1 + _A64 * d1 + _A65 * e1),
        x2 + h * (_A61 * a2 + _A62 * b2 + _A63 * c2 + _A64 * d2 + _A65 * e2),
        z + h * (_A61 * a3 + _A62 * b3 + _A63 * c3 + _A64 * d3 + _A65 * e3),
        ft + fs * 1.0 * h, ap, fp, dp,
    )  # fmt: skip
    return (x1 + h * (_B1 * a1 + 0.0 * b1 + _B3 * c1 + _B4 * d1 + _B5 * e1 + _B6 * f1),
            x2 + h * (_B1 * a2 + 0.0 * b2 + _B3 * c2 + _B4 * d2 + _B5 * e2 + _B6 * f2),
            z + h * (_B1 * a3 + 0.0 * b3 + _B3 * c3 + _B4 * d3 + _B5 * e3 + _B6 * f3))  # fmt: skip


#: :func:`_dp5_stages_lugre_sines` inlined at the numba IR level, for
#: :func:`dp5_lugre_sines` (one copy there).
_dp5_stages_lugre_inline = nb.njit(**INLINE)(_dp5_stages_lugre_sines.py_func)


@nb.njit(**HOT)
def _dp5_stages_general(t, h, x1, x2, z, a1, a2, a3, ft, fs, ap, fp, dp):
    """:func:`_dp5_stages_lugre_sines` for any plant (:func:`plant_slopes`)."""
    b1, b2, b3 = plant_slopes(t + _C2 * h, x1 + h * (_A21 * a1), x2 + h * (_A21 * a2),
                              z + h * (_A21 * a3), ft + fs * _C2 * h, ap, fp, dp)  # fmt: skip
    c1, c2, c3 = plant_slopes(
        t + _C3 * h, x1 + h * (_A31 * a1 + _A32 * b1), x2 + h * (_A31 * a2 + _A32 * b2),
        z + h * (_A31 * a3 + _A32 * b3), ft + fs * _C3 * h, ap, fp, dp,
    )  # fmt: skip
    d1, d2, d3 = plant_slopes(
        t + _C4 * h, x1 + h * (_A41 * a1 + _A42 * b1 + _A43 * c1),
        x2 + h * (_A41 * a2 + _A42 * b2 + _A43 * c2), z + h * (_A41 * a3 + _A42 * b3 + _A43 * c3),
        ft + fs * _C4 * h, ap, fp, dp,
    )  # fmt: skip
    e1, e2, e3 = plant_slopes(
        t + _C5 * h, x1 + h * (_A51 * a1 + _A52 * b1 + _A53 * c1 + _A54 * d1),
        x2 + h * (_A51 * a2 + _A52 * b2 + _A53 * c2 + _A54 * d2),
        z + h * (_A51 * a3 + _A52 * b3 + _A53 * c3 + _A54 * d3), ft + fs * _C5 * h, ap, fp, dp,
    )  # fmt: skip
    f1, f2, f3 = plant_slopes(
        t + 1.0 * h, x1 + h * (_A61 * a1 + _A62 * b1 + _A63 * c1 + _A64 * d1 + _A65 * e1),
        x2 + h * (_A61 * a2 + _A62 * b2 + _A63 * c2 + _A64 * d2 + _A65 * e2),
        z + h * (_A61 * a3 + _A62 * b3 + _A63 * c3 + _A64 * d3 + _A65 * e3),
        ft + fs * 1.0 * h, ap, fp, dp,
    )  # fmt: skip
    return (x1 + h * (_B1 * a1 + 0.0 * b1 + _B3 * c1 + _B4 * d1 + _B5 * e1 + _B6 * f1),
            x2 + h * (_B1 * a2 + 0.0 * b2 + _B3 * c2 + _B4 * d2 + _B5 * e2 + _B6 * f2),
            z + h * (_B1 * a3 + 0.0 * b3 + _B3 * c3 + _B4 * d3 + _B5 * e3 + _B6 * f3))  # fmt: skip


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
def dp5_lugre_sines(t0, h, n, x1, x2, z, a1, a2, a3, force0, fslope, ap, fp, dp):
    """``n`` Dormand-Prince 5 steps of :func:`lugre_sine_slopes` from ``t0``,
    located reversals (see :func:`plant_step_dp5`); ``a`` is the slope at
    ``(t0, x)`` (evaluated by the caller, which reuses its terms); force
    ``force0 + fslope (t - t0)``. Returns ``(x1, x2, z, evaluations)``.

    The step is :func:`dp5_general`'s with one copy of the stages, inlined
    (:func:`_dp5_stages_lugre_inline`) and run up to three times: the step,
    and where the velocity changes sign the step up to the reversal and the
    step on from it; the same operations in the same order. Inlined, the
    common path passes nothing between compiled functions (the call of the
    separate stages cost 10-20 % of the default loop); one copy compiles in
    about the time the separate stages took."""
    evals = 0
    for j in range(n):
        t = t0 + j * h
        ft = force0 + fslope * (j * h)
        if j > 0:
            a1, a2, a3 = lugre_sine_slopes(t, x1, x2, z, ft, ap, fp, dp)
            evals += 1
        # one stage computation per pass: (time, size, state, slope, force) of the step
        st, sh, s1, s2, s3, k1, k2, k3, sf = t, h, x1, x2, z, a1, a2, a3, ft
        h1 = 0.0
        part = 0  # 0: the whole step; 1: up to the reversal; 2: on from it
        while True:
            o1, o2, o3 = _dp5_stages_lugre_inline(st, sh, s1, s2, s3, k1, k2, k3, sf, fslope,
                                                  ap, fp, dp)  # fmt: skip
            if part == 0:
                evals += 5
                if not x2 * o2 < 0.0:
                    break
                _, v1, _ = lugre_sine_slopes(t + 1.0 * h, o1, o2, o3, ft + fslope * 1.0 * h,
                                             ap, fp, dp)  # fmt: skip
                h1 = _velocity_zero(x2, a2, o2, v1, h) * h
                sh = h1
                part = 1
            elif part == 1:
                st = t + h1
                sf = ft + fslope * h1
                k1, k2, k3 = lugre_sine_slopes(st, o1, o2, o3, sf, ap, fp, dp)
                s1, s2, s3 = o1, o2, o3
                sh = h - h1
                part = 2
            else:
                evals += 12
                break
        x1, x2, z = o1, o2, o3
    return x1, x2, z, evals


@nb.njit(**HOT)
def dp5_general(t0, h, n, x1, x2, z, a1, a2, a3, force0, fslope, ap, fp, dp):
    """:func:`dp5_lugre_sines` for any plant (:func:`plant_slopes`)."""
    evals = 0
    for j in range(n):
        t = t0 + j * h
        ft = force0 + fslope * (j * h)
        if j > 0:
            a1, a2, a3 = plant_slopes(t, x1, x2, z, ft, ap, fp, dp)
            evals += 1
        o1, o2, o3 = _dp5_stages_general(t, h, x1, x2, z, a1, a2, a3, ft, fslope, ap, fp, dp)
        evals += 5
        if x2 * o2 < 0.0:
            _, v1, _ = plant_slopes(t + 1.0 * h, o1, o2, o3, ft + fslope * 1.0 * h, ap, fp, dp)
            h1 = _velocity_zero(x2, a2, o2, v1, h) * h
            m1, m2, m3 = _dp5_stages_general(t, h1, x1, x2, z, a1, a2, a3, ft, fslope,
                                             ap, fp, dp)  # fmt: skip
            t1 = t + h1
            f1 = ft + fslope * h1
            b1, b2, b3 = plant_slopes(t1, m1, m2, m3, f1, ap, fp, dp)
            o1, o2, o3 = _dp5_stages_general(t1, h - h1, m1, m2, m3, b1, b2, b3, f1, fslope,
                                             ap, fp, dp)  # fmt: skip
            evals += 12
        x1, x2, z = o1, o2, o3
    return x1, x2, z, evals


@nb.njit(**HOT)
def plant_step_dp5(t0, Ts, x, force0, force1, ap, fp, dp, substeps, max_rate_step, work):
    """Advance ``x`` from ``t0`` to ``t0 + Ts`` with Dormand-Prince 5, located reversals.

    ``substeps`` equal steps (more at speed, as :func:`substep_count`). A step
    whose velocity changes sign is redone as two: up to the zero of the
    velocity's cubic Hermite interpolant, then on to the step's end (restores
    the 5th order that the kink of ``|x2|`` in eq. (4) destroys). Six
    right-hand-side evaluations per step (the slope at the step's end only
    where a reversal is located), 18 for a step with a reversal. Force linear
    from ``force0`` to ``force1``. ``work`` is unused (kept for the common
    signature of the plant steps). Returns the number of right-hand-side
    evaluations.
    """
    n = substep_count(x, fp, Ts, substeps, max_rate_step)
    h = Ts / n
    fslope = (force1 - force0) / Ts
    if is_lugre_with_sines(fp, dp):
        a1, a2, a3 = lugre_sine_slopes(t0, x[0], x[1], x[2], force0, ap, fp, dp)
        x[0], x[1], x[2], evals = dp5_lugre_sines(t0, h, n, x[0], x[1], x[2], a1, a2, a3,
                                                  force0, fslope, ap, fp, dp)  # fmt: skip
    else:
        a1, a2, a3 = plant_slopes(t0, x[0], x[1], x[2], force0, ap, fp, dp)
        x[0], x[1], x[2], evals = dp5_general(t0, h, n, x[0], x[1], x[2], a1, a2, a3, force0,
                                              fslope, ap, fp, dp)  # fmt: skip
    return evals + 1


@nb.njit(**INLINE)
def plant_step(method, t0, Ts, x, force0, force1, ap, fp, dp, substeps, max_rate_step, work):
    """One control period with scheme ``method`` (``RK4`` or ``DP5``); see
    :func:`plant_step_rk4` and :func:`plant_step_dp5`."""
    if method == DP5:
        return plant_step_dp5(t0, Ts, x, force0, force1, ap, fp, dp, substeps, max_rate_step,
                              work)  # fmt: skip
    return plant_step_rk4(t0, Ts, x, force0, force1, ap, fp, dp, substeps, max_rate_step, work)
