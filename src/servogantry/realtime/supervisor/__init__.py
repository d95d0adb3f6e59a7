"""Safety supervisor: the last stage in front of every command.

The supervisor sits between the controller and the amplifier, in the
real-time loop and in simulation alike. Each sample it checks its inputs,
latches a trip on the first violation, and shapes the command.

Detection rules, checked in this order at each sample ``t_k`` (the first
that holds names the trip; nothing is checked once tripped):

1. ``NON_FINITE_MEASUREMENT``: the position ``y`` or its sample time
   ``t_y`` is NaN or infinite.
2. ``STALE_SENSOR`` (watchdog): ``t_k - t_fresh > stale_timeout``, where
   ``t_fresh`` is the loop time of the last *fresh* sample, one whose sample
   time ``t_y`` is later than every sample time seen before (a repeated,
   frozen or out-of-order sample is not fresh). ``t_fresh`` starts at the
   first call, so a sensor that never delivers trips too.
3. ``ENCODER_JUMP``: a fresh sample moved further from the previous fresh
   sample than the stage can travel: ``|y - y_prev| > max_speed (t_y - t_y_prev)``.
4. ``NON_FINITE_REFERENCE``: the reference ``yd`` or the time is NaN or infinite.
5. ``SOFT_LIMIT``: ``y < position_min`` or ``y > position_max``.
6. ``FOLLOWING_ERROR``: ``|y - yd| > following_error_max``.
7. ``NON_FINITE_COMMAND``: the controller's output is NaN or infinite.
8. ``AMPLIFIER_MISMATCH``: for ``amplifier_samples`` consecutive fresh
   samples, the command the amplifier reports applying (``u_applied``,
   NaN: not reported, rule skipped) differs by more than
   ``amplifier_tolerance`` from each of the last eight commands sent (the
   report may lag the command by up to eight samples; a repeated sample is
   not counted). Its safe state is always ``"zero"``: a brake through an
   amplifier that does not follow is moot.

``STOP_REQUESTED`` is a trip asked for from outside (Ctrl-C in the loop).

Command shaping, every sample, tripped or not:

- healthy: ``target = clip(u_ctrl, -u_max, u_max)``;
- tripped, safe state ``"zero"``: ``target = 0``;
- tripped, safe state ``"stop"`` (controlled stop): a velocity brake
  ``target = clip(-stop_gain v_hat, -u_max, u_max)``, ``v_hat`` the
  filtered backward difference of the fresh samples (``velocity_filter``), until
  ``|v_hat| <= stop_speed`` on a fresh sample or ``stop_timeout`` has passed
  since the trip, then ``0``. Sensor trips (rules 1-3) always go to
  ``"zero"``: the brake needs a sensor it can trust; a sensor fault during
  the brake switches it to ``"zero"`` as well.
- rate limit: ``u_k = clip(target, u_(k-1) - rate_max Ts, u_(k-1) + rate_max Ts)``,
  ``u_(-1) = 0``, with the nominal period ``Ts``. Since ``|u_(k-1)| <= u_max``
  and ``|target| <= u_max``, ``|u_k| <= u_max`` always.

A trip latches (reason and time kept) until :meth:`Supervisor.reset`.

The step is a compiled (numba), allocation-free kernel on two float64
arrays, :func:`supervisor_step`; :class:`Supervisor` is the thin stateful
wrapper used by the loops.

Where each part lives:

- :mod:`~servogantry.realtime.supervisor.reasons`: :class:`TripReason`;
- :mod:`~servogantry.realtime.supervisor.config`: :class:`SupervisorConfig`;
- :mod:`~servogantry.realtime.supervisor.kernel`: :func:`supervisor_step` and
  the layouts of its two arrays;
- :mod:`~servogantry.realtime.supervisor.wrapper`: :class:`Supervisor` and
  :class:`SupervisorStatus`.
"""

from servogantry.realtime.supervisor.config import SupervisorConfig
from servogantry.realtime.supervisor.kernel import (
    MODE_STOP,
    MODE_ZERO,
    PARAM_LAYOUT,
    STATE_LAYOUT,
    STATE_SIZE,
    initial_state,
    supervisor_step,
    supervisor_trip,
)
from servogantry.realtime.supervisor.reasons import SENSOR_TRIPS, TripReason
from servogantry.realtime.supervisor.wrapper import Supervisor, SupervisorStatus

__all__ = [
    "MODE_STOP",
    "MODE_ZERO",
    "PARAM_LAYOUT",
    "SENSOR_TRIPS",
    "STATE_LAYOUT",
    "STATE_SIZE",
    "Supervisor",
    "SupervisorConfig",
    "SupervisorStatus",
    "TripReason",
    "initial_state",
    "supervisor_step",
    "supervisor_trip",
]
