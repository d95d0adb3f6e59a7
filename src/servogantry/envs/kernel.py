"""The compiled step of N stages: ``decimation`` control samples each, in parallel.

:func:`step_stages` runs, for every stage ``i`` still running (``STATUS[i] == 0``),
the samples ``DONE[i] <= k < DONE[i] + decimation`` of the simulator's sampled-data loop,
with the very per-sample helpers :func:`~servogantry.simulation.simulate` runs
(:func:`~servogantry.simulation.engine.sense_encoder`, the velocity estimator,
:func:`~servogantry.controllers.registry.controller_step`, the plant step of the
stage's integrator): the command at sample ``k`` is the action, or in residual
mode the built-in controller's command plus the action, clipped to ``u_max``.
The encoder reading and the velocity estimate of the next sample are taken at
the end of the step (what the next observation shows); the next step starts
from them, so every sample is sensed once, in the simulator's order. Every
array is allocated by the caller: the loop allocates nothing.
"""

from __future__ import annotations

import math

import numba as nb

from servogantry.compiled import HOT, INLINE
from servogantry.controllers.registry import controller_step
from servogantry.controllers.velocity import estimate_velocity
from servogantry.models.plant import DP5
from servogantry.simulation.engine.sample_steps import (
    advance,
    lugre_dp5_sample,
    lugre_rk4_sample,
    sense_encoder,
)
from servogantry.simulation.metrics import accumulate_metrics

__all__ = [
    "PARALLEL_FROM",
    "observe",
    "reward",
    "sense_first",
    "step_stages",
    "step_stages_parallel",
]

#: Fewest stages stepped by the parallel build: below, starting the threads costs more
#: than it saves (and on a loaded machine each start may wait a scheduler slice).
PARALLEL_FROM = 64

#: Per-step sums kept for the reward: ``[sum e^2, sum |u_k - u_(k-1)|, samples]``.
STEP_SUMS = 3


@nb.njit(**INLINE)
def record_sample(i, k, x, reference, u, law, ACC, STEADY, SUMS, U_PREV, LOG):
    """Stage ``i``'s bookkeeping of sample ``k``, before its step: the episode's metrics
    (``ACC[i]``), the reward's sums ``SUMS[i]`` (sum e^2, sum |u_k - u_(k-1)|, samples),
    the last command ``U_PREV[i]`` and, when logging, the row ``LOG[i, k]`` (applied
    command ``u`` [V], the state ``x`` (position [m], velocity [m/s], z [m]), the law's
    command ``law`` [V]); ``x`` is the measured mass's state, ``reference`` [m]."""
    e = x[0] - reference
    accumulate_metrics(ACC[i], k, e, u, U_PREV[i], STEADY[i])
    SUMS[i, 0] += e * e
    if k > 0:
        SUMS[i, 1] += abs(u - U_PREV[i])
    SUMS[i, 2] += 1.0
    U_PREV[i] = u
    if LOG.shape[1] > 0:
        LOG[i, k, 0] = u
        LOG[i, k, 1] = x[0]
        LOG[i, k, 2] = x[1]
        LOG[i, k, 3] = x[2]
        LOG[i, k, 4] = law


@nb.njit(**HOT)
def _sample(i, k, Ts, X, AP, FP, DP, REF, NOISE, Q, DELAY, NDELAY, VP, VSTATE):
    """Encoder reading and velocity estimate of stage ``i`` at sample ``k`` (one row of
    ``NOISE`` is every stage's when the stages are noise-free)."""
    x = X[i]
    noise = NOISE[i] if NOISE.shape[0] > 1 else NOISE[0]
    y = sense_encoder(k, x, noise, Q[i], DELAY[i, : NDELAY[i] + 1])
    return y, estimate_velocity(VP[i], VSTATE[i], y, x[1])


@nb.njit(**HOT)
def reward(sums, status, weights):
    """``-w0 sum e^2 - w1 sum |du|``, less ``w2`` after a failure (the bank's reward)."""
    r = -weights[0] * sums[0] - weights[1] * sums[1]
    if status != 0:
        r -= weights[2]
    return r


@nb.njit(**HOT)
def observe(i, n, X, ref, Y, V, U_PREV, DONE, OBS_FLAGS, out):
    """Stage ``i``'s observation into ``out``: ``y, r, r', r'', u_prev`` [, ``v``]
    [, ``x1, x2, z``] at its next sample."""
    k = min(DONE[i], n - 1)
    out[0] = Y[i]
    out[1] = ref[k, 0]
    out[2] = ref[k, 1]
    out[3] = ref[k, 2]
    out[4] = U_PREV[i]
    c = 5
    if OBS_FLAGS[0]:
        out[c] = V[i]
        c += 1
    if OBS_FLAGS[1]:
        out[c] = X[i, 0]
        out[c + 1] = X[i, 1]
        out[c + 2] = X[i, 2]


@nb.njit(**HOT)
def sense_first(i, Ts, X, AP, FP, DP, REF, NOISE, Q, DELAY, NDELAY, VP, VSTATE, Y, V):
    """Sample 0 of stage ``i`` (after a reset): its reading and velocity estimate."""
    Y[i], V[i] = _sample(i, 0, Ts, X, AP, FP, DP, REF, NOISE, Q, DELAY, NDELAY, VP, VSTATE)


def _step_stages(
    decimation, n, Ts, X, AP, FP, DP, REF, REF_ROW, NOISE, Q, DELAY, NDELAY, KIND, CP,
    CS, VP, VSTATE, SIG, WORK, METHOD, SUBSTEPS, MAX_RATE, POS_LIMIT, LUGRE_SINES, RESIDUAL,
    ACTION, Y, V, U_PREV, ACC, STEADY, SUMS, STATUS, DONE, EVALS, LOG, WEIGHTS, OBS_FLAGS,
    SKIP, OBS, REWARD,
):  # fmt: skip
    """Advance every running stage by ``decimation`` samples from its ``DONE[i]``
        (module docstring).

        ``REF[REF_ROW[i]]`` is stage ``i``'s reference ``(n, 3)``; ``ACC[i]`` its episode
        metrics (:func:`~servogantry.simulation.metrics.accumulate_metrics`); ``SUMS[i]``
        the step's reward sums (reset here); ``LOG`` ``(N, n, 4)`` or ``(N, 0, 4)``:
        ``[u, x1, x2, z, u]`` at each sample when it has rows (the last: the law's command,
    as the extended step logs it). A stage stops with a
        ``Status`` code in ``STATUS[i]`` and its samples done in ``DONE[i]``. Then the
        step's reward ``REWARD[i]`` (:func:`reward`, ``WEIGHTS``) and the next
        observation ``OBS[i]`` (:func:`observe`, ``OBS_FLAGS``); stages with ``SKIP[i]``
        are left as they are (just reset by the caller).
    """
    for i in nb.prange(X.shape[0]):  # a plain range in the serial build
        SUMS[i, 0] = 0.0
        SUMS[i, 1] = 0.0
        SUMS[i, 2] = 0.0
        if SKIP[i]:
            continue
        if STATUS[i] != 0:
            REWARD[i] = 0.0
            continue
        x = X[i]
        ref = REF[REF_ROW[i]]
        y = Y[i]
        v = V[i]
        k0 = DONE[i]
        k1 = min(k0 + decimation, n)
        for k in range(k0, k1):
            if k > k0:
                y, v = _sample(i, k, Ts, X, AP, FP, DP, REF, NOISE, Q, DELAY, NDELAY, VP,
                               VSTATE)  # fmt: skip
            u = ACTION[i]
            if RESIDUAL[i]:
                u += controller_step(KIND[i], CP[i], CS[i], y, v, k * Ts, ref[k], SIG[i])
            if not math.isfinite(u):
                STATUS[i] = 3
                break
            u = min(max(u, -AP[i, 4]), AP[i, 4])
            record_sample(i, k, x, ref[k, 0], u, u, ACC, STEADY, SUMS, U_PREV, LOG)
            empty = LOG[i, :0]
            ap, fp, dp = AP[i], FP[i], DP[i]
            if LUGRE_SINES[i] and METHOD[i] == DP5:
                code = lugre_dp5_sample(k, Ts, x, u, y, v, ap, fp, dp, ref, empty, SUBSTEPS[i],
                                        MAX_RATE[i], POS_LIMIT[i], EVALS[i])  # fmt: skip
            elif LUGRE_SINES[i]:
                code = lugre_rk4_sample(k, Ts, x, u, y, v, ap, fp, dp, ref, empty, SUBSTEPS[i],
                                        MAX_RATE[i], POS_LIMIT[i], EVALS[i])  # fmt: skip
            else:
                code = advance(k, Ts, x, AP[i, 3] * u, AP[i, 3] * u, AP[i], FP[i], DP[i],
                               METHOD[i], SUBSTEPS[i], MAX_RATE[i], POS_LIMIT[i], EVALS[i],
                               WORK[i])  # fmt: skip
            DONE[i] = k + 1
            if code != 0:
                STATUS[i] = code
                break
        if STATUS[i] == 0 and DONE[i] < n:
            Y[i], V[i] = _sample(i, DONE[i], Ts, X, AP, FP, DP, REF, NOISE, Q, DELAY, NDELAY,
                                 VP, VSTATE)  # fmt: skip
        REWARD[i] = reward(SUMS[i], STATUS[i], WEIGHTS)
        observe(i, n, X, ref, Y, V, U_PREV, DONE, OBS_FLAGS, OBS[i])


#: The step on one core (the stages one after another).
step_stages = nb.njit(**HOT)(_step_stages)
#: The step across numba's threads (``prange`` over the stages).
step_stages_parallel = nb.njit(parallel=True, **HOT)(_step_stages)
