"""Compiled extended plant: two-mass stage, further modes, actuator lag and delay.

The equations are those of :mod:`servogantry.models.dynamics`; this module
holds their right-hand side on an array state and the two integrators of
:mod:`servogantry.models.plant` written for it: classic RK4 with equal
sub-steps and Dormand-Prince 5 with located reversals of the motor velocity
(the kink of ``|x1'|`` in the LuGre state equation sits on the motor mass).

State ``x`` (``Dynamics.n_states`` entries): ``[x1, x1', z, xl, xl', F, q_1,
q_1', ...]``: motor position [m] and velocity [m/s], bristle deflection [m],
load position [m] and velocity [m/s] (unused on a rigid stage), actuator
force [N] (with a lag), modal coordinates [m] and their rates [m/s]. The
commanded force ``f`` [N] (``K_F K_u u`` of the delayed command) is linear
over each integration piece: ``f_start + f_slope (t - t_start)``.
"""

from __future__ import annotations

import math

import numba as nb

from servogantry.compiled import HOT, INLINE
from servogantry.models.dynamics import HEADER
from servogantry.models.friction import friction_force, friction_state_rate
from servogantry.models.plant import _DP_A, _DP_C, _velocity_zero, disturbance_force

#: Rows of the scratch array the extended steps need (7 stages + 3 states).
EXT_WORK_ROWS = 10


@nb.njit(**INLINE)
def encoder_point(x, xp):
    """True position [m] and velocity [m/s] where the encoder reads: the load
    (two-mass stage, encoder on the load) or the motor, plus every further mode."""
    if xp[0] != 0.0 and xp[5] != 0.0:
        y = x[3]
        v = x[4]
    else:
        y = x[0]
        v = x[1]
    for i in range(int(xp[10])):
        y += x[6 + 2 * i]
        v += x[7 + 2 * i]
    return y, v


@nb.njit(**HOT)
def ext_rhs(t, x, f_cmd, ap, fp, dp, xp, dx):
    """``x'`` of the extended plant into ``dx`` (module docstring); ``f_cmd``
    is the commanded force [N] at ``t``."""
    v1 = x[1]
    zdot = friction_state_rate(v1, x[2], fp)
    ff = friction_force(v1, x[2], zdot, fp)
    d = disturbance_force(t, x[0], dp)
    force = x[5] if xp[6] != 0.0 else f_cmd
    coupling = 0.0
    m1 = ap[0]
    if xp[0] != 0.0:
        coupling = xp[3] * (x[0] - x[3]) + xp[4] * (v1 - x[4])
        m1 = xp[1]
        dx[3] = x[4]
        dx[4] = coupling / xp[2]
    else:
        dx[3] = 0.0
        dx[4] = 0.0
    dx[0] = v1
    dx[1] = (force - ap[1] * v1 - ap[2] * x[0] - ff + d - coupling) / m1
    dx[2] = zdot
    dx[5] = (f_cmd - x[5]) / xp[7] if xp[6] != 0.0 else 0.0
    for i in range(int(xp[10])):
        j = HEADER + 3 * i
        q = x[6 + 2 * i]
        qd = x[7 + 2 * i]
        dx[6 + 2 * i] = qd
        dx[7 + 2 * i] = force * xp[j + 2] - xp[j + 1] * qd - xp[j] * xp[j] * q


@nb.njit(**INLINE)
def _rk4_steps(t0, h, n, x, f0, fs, ap, fp, dp, xp, work):
    """``n`` RK4 steps of ``h`` from ``t0``; commanded force ``f0 + fs (t - t0)``."""
    ns = x.shape[0]
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    for j in range(n):
        tj = j * h
        t = t0 + tj
        ext_rhs(t, x, f0 + fs * tj, ap, fp, dp, xp, k1)
        for i in range(ns):
            tmp[i] = x[i] + 0.5 * h * k1[i]
        ext_rhs(t + 0.5 * h, tmp, f0 + fs * (tj + 0.5 * h), ap, fp, dp, xp, k2)
        for i in range(ns):
            tmp[i] = x[i] + 0.5 * h * k2[i]
        ext_rhs(t + 0.5 * h, tmp, f0 + fs * (tj + 0.5 * h), ap, fp, dp, xp, k3)
        for i in range(ns):
            tmp[i] = x[i] + h * k3[i]
        ext_rhs(t + h, tmp, f0 + fs * (tj + h), ap, fp, dp, xp, k4)
        for i in range(ns):
            x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return 4 * n


@nb.njit(**INLINE)
def _dp5_step(t, h, x, t0, f0, fs, ap, fp, dp, xp, work, out):
    """One Dormand-Prince 5 step of ``h`` from ``(t, x)`` into ``out``; the slope
    at ``(t, x)`` is ``work[0]``; force ``f0 + fs (s - t0)``."""
    ns = x.shape[0]
    tmp = work[7]
    for s in range(1, 6):
        for i in range(ns):
            acc = 0.0
            for j in range(s):
                acc += _DP_A[s, j] * work[j, i]
            tmp[i] = x[i] + h * acc
        ts = t + _DP_C[s] * h
        ext_rhs(ts, tmp, f0 + fs * (ts - t0), ap, fp, dp, xp, work[s])
    for i in range(ns):
        acc = 0.0
        for j in range(6):
            acc += _DP_A[6, j] * work[j, i]
        out[i] = x[i] + h * acc


@nb.njit(**INLINE)
def _dp5_steps(t0, h, n, x, f0, fs, ap, fp, dp, xp, work):
    """``n`` Dormand-Prince 5 steps of ``h`` from ``t0``, a step whose motor
    velocity changes sign redone as two that meet at the reversal (as
    :func:`servogantry.models.plant.plant_step_dp5`)."""
    ns = x.shape[0]
    out, mid = work[8], work[9]
    evals = 0
    for j in range(n):
        t = t0 + j * h
        ext_rhs(t, x, f0 + fs * (t - t0), ap, fp, dp, xp, work[0])
        _dp5_step(t, h, x, t0, f0, fs, ap, fp, dp, xp, work, out)
        evals += 6
        if x[1] * out[1] < 0.0:
            a0 = work[0, 1]
            ext_rhs(t + h, out, f0 + fs * (t + h - t0), ap, fp, dp, xp, work[6])
            h1 = _velocity_zero(x[1], a0, out[1], work[6, 1], h) * h
            _dp5_step(t, h1, x, t0, f0, fs, ap, fp, dp, xp, work, mid)
            ext_rhs(t + h1, mid, f0 + fs * (t + h1 - t0), ap, fp, dp, xp, work[0])
            _dp5_step(t + h1, h - h1, mid, t0, f0, fs, ap, fp, dp, xp, work, out)
            evals += 12
        for i in range(ns):
            x[i] = out[i]
    return evals


@nb.njit(**INLINE)
def ext_piece(method, t0, length, n, x, f0, fs, ap, fp, dp, xp, work):
    """Integrate over ``[t0, t0 + length]`` in ``n`` equal steps (``method``: 0
    RK4, 1 Dormand-Prince 5); returns the right-hand-side evaluations."""
    h = length / n
    if method == 1:
        return _dp5_steps(t0, h, n, x, f0, fs, ap, fp, dp, xp, work)
    return _rk4_steps(t0, h, n, x, f0, fs, ap, fp, dp, xp, work)


@nb.njit(**INLINE)
def _history(hist, j):
    """Commanded force ``hist[j]`` [N]; 0 before the run (``j < 0``)."""
    return hist[j] if j >= 0 else 0.0


@nb.njit(**HOT)
def ext_advance(k, Ts, x, hist, linear, ap, fp, dp, xp, method, n, work):
    """One control period from ``t_k``: the commanded force is ``hist`` (per
    sample [N]) delayed by ``xp[8]`` whole periods plus ``xp[9]`` seconds, held
    (``linear = False``) or linear between samples (an open-loop force table,
    which then needs ``hist[k + 1]``). A fractional delay switches the command
    inside the period: two pieces, ``n`` steps per period shared by length."""
    m = int(xp[8])
    r = xp[9]
    t = k * Ts
    evals = 0
    if r > 0.0:
        j = k - m - 1
        h0 = _history(hist, j)
        slope = (_history(hist, j + 1) - h0) / Ts if linear else 0.0
        n_a = max(1, int(math.ceil(n * r / Ts)))
        evals += ext_piece(method, t, r, n_a, x, h0 + slope * (Ts - r), slope, ap, fp, dp, xp,
                           work)  # fmt: skip
    j = k - m
    h0 = _history(hist, j)
    slope = (_history(hist, j + 1) - h0) / Ts if linear else 0.0
    n_b = max(1, int(math.ceil(n * (Ts - r) / Ts)))
    evals += ext_piece(method, t + r, Ts - r, n_b, x, h0, slope, ap, fp, dp, xp, work)
    return evals
