"""The compiled supervisor step and the layouts of its two arrays.

An allocation-free numba kernel on a parameter array (``PARAM_LAYOUT``,
packed by :meth:`SupervisorConfig.to_array
<servogantry.realtime.supervisor.config.SupervisorConfig.to_array>`) and a
state array (``STATE_LAYOUT``, :func:`initial_state`). The detection rules
and the command shaping are in :mod:`servogantry.realtime.supervisor`.

The kernels stay within the subset of :mod:`servogantry.codegen.translate`
(no loops): the C real-time runner (``servogantry codegen --runner``) runs
their translation, which computes the same commands bit for bit.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from servogantry.compiled import announce_compilation

announce_compilation()  # a first compilation of this module's kernels says so

MODE_ZERO = 0
MODE_STOP = 1

#: Packed parameter layout of :func:`supervisor_step`.
PARAM_LAYOUT = (
    "u_max", "du_max", "position_min", "position_max", "following_error_max",
    "stale_timeout", "max_speed", "safe_state", "stop_gain", "stop_speed", "stop_timeout",
    "velocity_filter", "Ts", "amplifier_tolerance", "amplifier_samples",
)  # fmt: skip
(_UMAX, _DU, _PMIN, _PMAX, _FE, _STALE, _VMAX, _SAFE, _KSTOP, _VSTOP, _TSTOP, _TFILT,
 _TS, _ATOL, _ANUM) = range(len(PARAM_LAYOUT))  # fmt: skip
#: State layout of :func:`supervisor_step`.
STATE_LAYOUT = (
    "tripped", "reason", "trip_time", "u_prev", "t_fresh", "y_prev", "t_y_prev", "have_prev",
    "started", "v_hat", "mode", "safe", "mismatches", "u_prev2", "u_prev3", "u_prev4",
    "u_prev5", "u_prev6", "u_prev7", "u_prev8",
)  # fmt: skip
(_TRIPPED, _REASON, _TTRIP, _UPREV, _TFRESH, _YPREV, _TYPREV, _HAVE, _STARTED, _VHAT, _MODE,
 _SAFEFLAG, _NMISMATCH, _UHIST) = range(14)  # fmt: skip
#: Commands sent that an applied-command report may match: u_(k-1) .. u_(k-8)
#: (``u_prev`` .. ``u_prev8`` of ``STATE_LAYOUT``; written out in :func:`_near_sent`).
APPLIED_WINDOW = 8
#: Reason code of ``AMPLIFIER_MISMATCH`` (``TripReason``), whose safe state is ``"zero"``.
AMPLIFIER_MISMATCH = 9
#: Reason code of ``OVERRUN`` (the loop missed its deadlines), whose safe state is ``"zero"``.
OVERRUN = 10
STATE_SIZE = len(STATE_LAYOUT)


def initial_state() -> np.ndarray:
    """A fresh supervisor state (layout ``STATE_LAYOUT``): healthy, ``u_(-1) = 0``."""
    s = np.zeros(STATE_SIZE)
    s[_YPREV] = np.nan
    s[_TYPREV] = -np.inf
    return s


@nb.njit(cache=True)
def supervisor_trip(p, s, reason, t):
    """Latch a trip with ``reason`` at time ``t`` [s] unless already tripped.

    Returns True if this call latched it, False if a trip was already latched.
    """
    if s[_TRIPPED] != 0.0:
        return False
    s[_TRIPPED] = 1.0
    s[_REASON] = reason
    s[_TTRIP] = t
    sensor = reason == 1 or reason == 2 or reason == 3
    amplifier = reason == AMPLIFIER_MISMATCH  # a brake through a failed amplifier is moot
    amplifier = amplifier or reason == OVERRUN  # nor is a brake run by a loop that runs late
    s[_MODE] = MODE_ZERO if (sensor or amplifier or p[_SAFE] == MODE_ZERO) else MODE_STOP
    return True


@nb.njit(cache=True)
def _near_sent(s, u_applied, tol):
    """``u_applied`` is within ``tol`` [V] of one of the last APPLIED_WINDOW commands sent.

    Written out for the eight commands ``u_(k-1) .. u_(k-8)`` of ``STATE_LAYOUT``
    (no loop: the kernel is translated to C by :mod:`servogantry.codegen.translate`).
    """
    return (
        abs(u_applied - s[_UPREV]) <= tol
        or abs(u_applied - s[_UHIST]) <= tol
        or abs(u_applied - s[_UHIST + 1]) <= tol
        or abs(u_applied - s[_UHIST + 2]) <= tol
        or abs(u_applied - s[_UHIST + 3]) <= tol
        or abs(u_applied - s[_UHIST + 4]) <= tol
        or abs(u_applied - s[_UHIST + 5]) <= tol
        or abs(u_applied - s[_UHIST + 6]) <= tol
    )


@nb.njit(cache=True)
def supervisor_step(p, s, t, y, t_y, yd, u_ctrl, u_applied=math.nan):
    """One supervisor sample: check, latch, shape; returns the safe command [V].

    Parameters
    ----------
    p : ndarray, shape (15,)
        ``SupervisorConfig.to_array(Ts, axis)``.
    s : ndarray, shape (20,)
        State (``initial_state()``), updated in place.
    t : float
        Loop time [s].
    y : float
        Measured position [m].
    t_y : float
        Time the position was sampled [s], in the sensor's own clock (only
        differences and order are used).
    yd : float
        Reference position [m].
    u_ctrl : float
        The controller's command [V] (anything, NaN included).
    u_applied : float
        The command the amplifier reports applying [V], with this position
        sample (NaN: not reported, rule 8 skipped).

    Returns
    -------
    float
        The command to send [V]: within ``+-u_max`` and the rate limit.
    """
    if s[_STARTED] == 0.0:
        s[_STARTED] = 1.0
        s[_TFRESH] = t
    # sensor bookkeeping, every sample (the brake needs v_hat after a trip too)
    finite_y = math.isfinite(y) and math.isfinite(t_y)
    fresh = finite_y and t_y > s[_TYPREV]
    jump = False
    if fresh:
        if s[_HAVE] != 0.0:
            dt = t_y - s[_TYPREV]
            dy = y - s[_YPREV]
            jump = abs(dy) > p[_VMAX] * dt  # rule 3
            gain = 1.0 if p[_TFILT] <= dt else dt / p[_TFILT]
            s[_VHAT] += gain * (dy / dt - s[_VHAT])  # v_hat += min(1, dt/tau) (dy/dt - v_hat)
        s[_YPREV] = y
        s[_TYPREV] = t_y
        s[_TFRESH] = t
        s[_HAVE] = 1.0
    stale = (t - s[_TFRESH]) > p[_STALE]  # rule 2 (False for NaN t: caught by rule 4)
    # rule 8: the applied command, reported with a fresh sample, must be within the
    # tolerance of one of the last APPLIED_WINDOW commands sent (the report may lag)
    if not math.isfinite(u_applied):
        s[_NMISMATCH] = 0.0
    elif fresh:
        near = _near_sent(s, u_applied, p[_ATOL])
        s[_NMISMATCH] = 0.0 if near else s[_NMISMATCH] + 1.0
    if s[_TRIPPED] == 0.0:
        reason = 0
        if not finite_y:
            reason = 1
        elif stale:
            reason = 2
        elif jump:
            reason = 3
        elif not (math.isfinite(yd) and math.isfinite(t)):
            reason = 4
        elif y < p[_PMIN] or y > p[_PMAX]:
            reason = 5
        elif abs(y - yd) > p[_FE]:
            reason = 6
        elif not math.isfinite(u_ctrl):
            reason = 7
        elif s[_NMISMATCH] >= p[_ANUM]:
            reason = AMPLIFIER_MISMATCH
        if reason != 0:
            supervisor_trip(p, s, reason, t)
    u_max = p[_UMAX]
    if s[_TRIPPED] == 0.0:
        target = min(max(u_ctrl, -u_max), u_max)
    else:
        if s[_MODE] == MODE_STOP:
            if (not finite_y) or stale or jump:
                s[_MODE] = MODE_ZERO  # the sensor failed during the stop
            elif (t - s[_TTRIP] >= p[_TSTOP]) or (fresh and abs(s[_VHAT]) <= p[_VSTOP]):
                s[_MODE] = MODE_ZERO  # stopped (or out of time)
        brake = min(max(-p[_KSTOP] * s[_VHAT], -u_max), u_max)  # u = -stop_gain v_hat
        target = brake if s[_MODE] == MODE_STOP else 0.0
    # rate limit against the last command sent
    du = p[_DU]
    up = s[_UPREV]
    if target > up + du:
        u = up + du
    elif target < up - du:
        u = up - du
    else:
        u = target
    # shift the commands sent: u_(k-2) .. u_(k-8) (written out, see _near_sent)
    s[_UHIST + 6] = s[_UHIST + 5]
    s[_UHIST + 5] = s[_UHIST + 4]
    s[_UHIST + 4] = s[_UHIST + 3]
    s[_UHIST + 3] = s[_UHIST + 2]
    s[_UHIST + 2] = s[_UHIST + 1]
    s[_UHIST + 1] = s[_UHIST]
    s[_UHIST] = up
    s[_UPREV] = u
    s[_SAFEFLAG] = 1.0 if (s[_TRIPPED] != 0.0 and s[_MODE] == MODE_ZERO and u == 0.0) else 0.0
    return u
