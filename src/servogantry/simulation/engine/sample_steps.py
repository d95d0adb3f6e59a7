"""The compiled steps of one sample: sense, control, log, advance.

Steps 1-5 of the loop at ``t_k`` (see :mod:`servogantry.simulation.engine`),
each a per-sample helper that numba inlines into the sample loops (``INLINE``
of :mod:`servogantry.compiled`); the gantry and batch loops reuse them.
"""

from __future__ import annotations

import math

import numba as nb

from servogantry.compiled import INLINE
from servogantry.controllers.registry import controller_step
from servogantry.controllers.velocity import estimate_velocity
from servogantry.models.friction import friction_force, friction_state_rate
from servogantry.models.plant import (
    MAX_SUBSTEPS,
    _rk4_lugre_sines,
    disturbance_force,
    dp5_lugre_sines,
    lugre_sine_terms,
    plant_step,
)
from servogantry.simulation.results import CORE_SIGNALS

N_CORE = len(CORE_SIGNALS)


@nb.njit(**INLINE)
def sense_encoder(k, x, noise, q, delay_buf):
    """Encoder sample at ``t_k`` of the position ``x[0]``: noise, quantisation,
    whole-sample delay."""
    return sense_value(k, x[0], noise, q, delay_buf)


@nb.njit(**INLINE)
def sense_value(k, position, noise, q, delay_buf):
    """Encoder sample at ``t_k`` of the true ``position`` [m] (:func:`sense_encoder`)."""
    nbuf = delay_buf.shape[0]
    yraw = position + noise[k]
    ym = q * math.floor(yraw / q + 0.5) if q > 0.0 else yraw
    if k == 0:
        for i in range(nbuf):
            delay_buf[i] = ym
    delay_buf[k % nbuf] = ym
    return delay_buf[(k + 1) % nbuf]


@nb.njit(**INLINE)
def log_row(k, x, u, y, v_est, ff, d, ref, log):
    """Write row ``k`` of ``log`` (layout ``CORE_SIGNALS``): friction force
    ``ff`` and disturbance ``d`` at ``t_k`` given."""
    row = log[k]
    row[0] = ref[k, 0]
    row[1] = ref[k, 1]
    row[2] = ref[k, 2]
    row[3] = x[0]
    row[4] = x[1]
    row[5] = x[2]
    row[6] = ff
    row[7] = d
    row[8] = u
    row[9] = y
    row[10] = v_est
    row[11] = x[0] - ref[k, 0]


@nb.njit(**INLINE)
def log_state(k, Ts, x, u, y, v_est, fp, dp, ref, log):
    """Write row ``k`` of ``log`` (layout ``CORE_SIGNALS``) at ``t_k``."""
    t = k * Ts
    zdot = friction_state_rate(x[1], x[2], fp)
    log_row(k, x, u, y, v_est, friction_force(x[1], x[2], zdot, fp), disturbance_force(t, x[0], dp),
            ref, log)  # fmt: skip


@nb.njit(**INLINE)
def state_status(x, position_limit):
    """``Status`` code of a plant state after a step (0: fine)."""
    if not (math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])):
        return 1
    if abs(x[0]) > position_limit:
        return 2
    return 0


@nb.njit(**INLINE)
def control_sample(k, Ts, x, ref_k, noise, q, delay_buf, kind, cp, cs, vp, vstate, sig, u_max,
                   command_limit):  # fmt: skip
    """Steps 2-4 at ``t_k``: encoder, velocity estimate, controller, clipping.

    Returns ``(u, y, v_est, status code)``: code 3 for a non-finite command,
    4 for ``|u| > command_limit`` before clipping (0: fine).
    """
    y = sense_encoder(k, x, noise, q, delay_buf)
    v_est = estimate_velocity(vp, vstate, y, x[1])
    u = controller_step(kind, cp, cs, y, v_est, k * Ts, ref_k, sig)
    if not math.isfinite(u):
        return u, y, v_est, 3
    if abs(u) > command_limit:
        return u, y, v_est, 4
    return min(max(u, -u_max), u_max), y, v_est, 0


@nb.njit(**INLINE)
def advance(k, Ts, x, f0, f1, ap, fp, dp, method, substeps, max_rate_step, position_limit,
            counters, work):  # fmt: skip
    """Step 5: integrate the plant over ``[t_k, t_k + Ts]``; returns a ``Status`` code."""
    counters[0] += plant_step(method, k * Ts, Ts, x, f0, f1, ap, fp, dp, substeps,
                              max_rate_step, work)  # fmt: skip
    return state_status(x, position_limit)


@nb.njit(**INLINE)
def lugre_sample_start(k, Ts, x, u, y, v_est, ap, fp, dp, ref, log, substeps, max_rate_step):
    """Step 1 and the sub-step count for LuGre friction and a sine disturbance,
    the command ``u`` held: one :func:`~servogantry.models.plant.lugre_sine_terms`
    at ``t_k`` gives the logged friction force and disturbance and ``g(x2)``.
    The same numbers as :func:`log_state` and
    :func:`~servogantry.models.plant.substep_count`, without their model
    branches (less to compile). ``log`` may have no rows (no log). Returns
    ``(force f0, sub-steps n, x1', x2', z' at t_k)``."""
    f0 = ap[3] * u
    a1, a2, a3, ff, d, g = lugre_sine_terms(k * Ts, x[0], x[1], x[2], f0, ap, fp, dp)
    if log.shape[0] > 0:
        log_row(k, x, u, y, v_est, ff, d, ref, log)
    n = substeps
    if max_rate_step > 0.0:
        steps = fp[1] * abs(x[1]) / g * Ts / max_rate_step
        if not steps <= MAX_SUBSTEPS:  # also NaN and inf: bounded before the cast to int
            steps = MAX_SUBSTEPS
        need = int(math.ceil(steps))
        if need > n:
            n = need
    return f0, n, a1, a2, a3


@nb.njit(**INLINE)
def lugre_dp5_sample(k, Ts, x, u, y, v_est, ap, fp, dp, ref, log, substeps, max_rate_step,
                     position_limit, counters):  # fmt: skip
    """Steps 1 and 5 for LuGre friction and a sine disturbance with
    Dormand-Prince 5 (:func:`~servogantry.models.plant.dp5_lugre_sines`), the
    command ``u`` held: the first stage is the evaluation at ``t_k`` of
    :func:`lugre_sample_start`. The same numbers as :func:`log_state` then
    :func:`advance` (``method = DP5``), one evaluation of the right-hand side
    fewer. ``log`` may have no rows (no log). Returns a ``Status`` code."""
    f0, n, a1, a2, a3 = lugre_sample_start(k, Ts, x, u, y, v_est, ap, fp, dp, ref, log,
                                           substeps, max_rate_step)  # fmt: skip
    x[0], x[1], x[2], evals = dp5_lugre_sines(k * Ts, Ts / n, n, x[0], x[1], x[2], a1, a2, a3,
                                              f0, 0.0, ap, fp, dp)  # fmt: skip
    counters[0] += evals + 1
    return state_status(x, position_limit)


@nb.njit(**INLINE)
def lugre_rk4_sample(k, Ts, x, u, y, v_est, ap, fp, dp, ref, log, substeps, max_rate_step,
                     position_limit, counters):  # fmt: skip
    """:func:`lugre_dp5_sample` with RK4 (``_rk4_lugre_sines`` of
    :mod:`~servogantry.models.plant`): the same numbers as :func:`log_state`
    then :func:`advance` (``method = RK4``). Returns a ``Status`` code."""
    f0, n, _, _, _ = lugre_sample_start(k, Ts, x, u, y, v_est, ap, fp, dp, ref, log, substeps,
                                        max_rate_step)  # fmt: skip
    x[0], x[1], x[2] = _rk4_lugre_sines(k * Ts, Ts / n, n, x[0], x[1], x[2], f0, (f0 - f0) / Ts,
                                        ap, fp, dp)  # fmt: skip
    counters[0] += 4 * n
    return state_status(x, position_limit)
