"""The compiled step of N stages with flexible dynamics or command filters.

:func:`step_extended_stages` is :func:`~servogantry.envs.kernel.step_stages` for the
simulator's extended path (:mod:`servogantry.simulation.engine.extended`): the
same per-sample helpers in the same order (the encoder point of a two-mass stage
or its modes, the law's clip window from the filter chain, the law, window limit,
filters, clip, then the plant with its delayed, lagged force). The action (or the
base's command plus the residual) is the law's command, before the filters: the
loop-shaping filters act on every command, as they do in a run of ``simulate``.
``LOG`` rows hold ``[u applied, position, velocity, z, law command]`` of the
encoder point.
"""

from __future__ import annotations

import math

import numba as nb

from servogantry.compiled import HOT
from servogantry.controllers.filters import set_window, shape_command
from servogantry.controllers.registry import controller_step
from servogantry.envs.kernel import observe, record_sample, reward
from servogantry.simulation.engine.extended import log_and_advance, sense_extended

__all__ = ["sense_first_extended", "step_extended_stages", "step_extended_stages_parallel"]


@nb.njit(**HOT)
def sense_first_extended(i, X, XP, XV, NOISE, Q, DELAY, NDELAY, VP, VSTATE, Y, V):
    """Sample 0 of stage ``i`` (after a reset): its reading and velocity estimate."""
    noise = NOISE[i] if NOISE.shape[0] > 1 else NOISE[0]
    Y[i], V[i] = sense_extended(0, X[i], XP[i], XV[i], noise, Q[i], DELAY[i, : NDELAY[i] + 1],
                                VP[i], VSTATE[i])  # fmt: skip


def _step_extended_stages(
    decimation, n, Ts, X, AP, FP, DP, XP, XV, REF, REF_ROW, NOISE, Q, DELAY, NDELAY, KIND, CP,
    CS, WI, U_LAW, FFP, FFS, VP, VSTATE, SIG, HIST, WORK, METHOD, SUBSTEPS, MAX_RATE,
    POS_LIMIT, RESIDUAL, ACTION, Y, V, U_PREV, ACC, STEADY, SUMS, STATUS, DONE, EVALS, LOG,
    WEIGHTS, OBS_FLAGS, SKIP, OBS, REWARD,
):  # fmt: skip
    """Advance every running stage by ``decimation`` samples (module docstring; the
    arrays as :func:`~servogantry.envs.kernel.step_stages`, with the extended state
    ``X``, its parameters ``XP``, the encoder point ``XV``, the force history
    ``HIST``, the filters ``FFP``/``FFS`` and the law's window ``WI``/``U_LAW``)."""
    for i in nb.prange(X.shape[0]):  # a plain range in the serial build
        SUMS[i, 0] = 0.0
        SUMS[i, 1] = 0.0
        SUMS[i, 2] = 0.0
        if SKIP[i]:
            continue
        if STATUS[i] != 0:
            REWARD[i] = 0.0
            continue
        x, xp, xv = X[i], XP[i], XV[i]
        ref = REF[REF_ROW[i]]
        noise = NOISE[i] if NOISE.shape[0] > 1 else NOISE[0]
        delay = DELAY[i, : NDELAY[i] + 1]
        y = Y[i]
        v = V[i]
        k0 = DONE[i]
        for k in range(k0, min(k0 + decimation, n)):
            if k > k0:
                y, v = sense_extended(k, x, xp, xv, noise, Q[i], delay, VP[i], VSTATE[i])
            lo, hi = set_window(CS[i], WI[i], FFP[i], FFS[i], U_LAW[i], 0.0)
            c = ACTION[i]
            if RESIDUAL[i]:
                c += controller_step(KIND[i], CP[i], CS[i], y, v, k * Ts, ref[k], SIG[i])
            if not math.isfinite(c):
                STATUS[i] = 3
                break
            u = shape_command(c, lo, hi, FFP[i], FFS[i], 0.0, AP[i, 4])
            HIST[i, k] = AP[i, 3] * u
            record_sample(i, k, xv, ref[k, 0], u, c, ACC, STEADY, SUMS, U_PREV, LOG)
            code = log_and_advance(k, Ts, x, xv, u, y, v, AP[i], FP[i], DP[i], xp, ref, HIST[i],
                                   False, METHOD[i], SUBSTEPS[i], MAX_RATE[i], POS_LIMIT[i],
                                   LOG[i, :0], EVALS[i], WORK[i])  # fmt: skip
            DONE[i] = k + 1
            if code != 0:
                STATUS[i] = code
                break
        if STATUS[i] == 0 and DONE[i] < n:
            Y[i], V[i] = sense_extended(DONE[i], x, xp, xv, noise, Q[i], delay, VP[i],
                                        VSTATE[i])  # fmt: skip
        REWARD[i] = reward(SUMS[i], STATUS[i], WEIGHTS)
        observe(i, n, X, ref, Y, V, U_PREV, DONE, OBS_FLAGS, OBS[i])


#: The extended step on one core.
step_extended_stages = nb.njit(**HOT)(_step_extended_stages)
#: The extended step across numba's threads.
step_extended_stages_parallel = nb.njit(parallel=True, **HOT)(_step_extended_stages)
