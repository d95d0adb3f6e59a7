"""The loop's timing policy: how it is clocked, what a stale period does, the hold budget.

- **Sampling** (``sync``): ``"hardware"``, the loop is clocked by the
  hardware's samples (each period's release is the arrival of the position
  packet after the one used last); ``"clock"``, by its own clock (each
  release ``t0 + k T`` reads the newest packet). See
  :mod:`servogantry.realtime.loop.runner`.
- **Stale periods** (``stale``): a period without a new sample. The only
  policy, ``"hold"``: the controller is not stepped, the last command stays
  applied (re-sent, through the supervisor), the period is counted.
- **Hold budget** (``max_late`` [s]): the loop trips ``OVERRUN`` when the
  command computed from the last fresh sample has been held longer than one
  period plus ``max_late``.
"""

from __future__ import annotations

import math

from servogantry.models.base import ParameterError
from servogantry.realtime.loop.log import LOG_COLUMNS
from servogantry.simulation.engine import check_work

#: Highest loop rate [Hz]: a period under 10 us is below what the loop (a
#: Python thread: read, compiled step, write, log) can hold on any machine.
MAX_RATE = 100_000.0

#: How the loop is clocked: by the hardware's samples, or by its own clock.
SYNC_MODES = ("hardware", "clock")
#: What a period without a new sample does (room for more policies).
STALE_POLICIES = ("hold",)
#: The hold budget when none is given, in periods: ``max_late = 10 T`` (10 ms at 1 kHz).
DEFAULT_MAX_LATE_PERIODS = 10
#: Relative slack on the hold limit ``T + max_late``: rounding of ``t0 + k T`` in
#: simulated time must not trip a budget of 0.
HOLD_SLACK = 1e-9


def check_loop_work(rate: float, n: int, in_memory: bool) -> None:
    """Refuse, before anything is allocated, a loop faster than :data:`MAX_RATE` or
    whose ``n`` samples (reference, jitter and compute time, and the log rows when
    held in memory) need more memory than ``work_limit("memory")`` (2 GiB)."""
    if not rate <= MAX_RATE:
        raise ParameterError(
            f"realtime: rate = {rate:.6g} Hz is beyond the limit of {MAX_RATE:g} Hz (a period "
            f"of {1e6 / MAX_RATE:g} us): the loop cannot be scheduled that fast"
        )
    check_work(f"realtime: {n / rate:.6g} s at {rate:.6g} Hz", samples=n,
               values=5 + (len(LOG_COLUMNS) if in_memory else 0),
               hint="give a shorter duration")  # fmt: skip


def default_max_late(period: float) -> float:
    """``DEFAULT_MAX_LATE_PERIODS`` periods [s] of ``period`` [s]."""
    return DEFAULT_MAX_LATE_PERIODS * period


def check_max_late(value, name: str = "max_late") -> float:
    """``value`` [s] as a float if it is a number >= 0 (``inf``: never trip); else an error
    naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
        raise ParameterError(
            f"realtime: {name} = {value!r}: must be a number >= 0 s (the longest the command "
            "may be held beyond one period; inf: never trip)"
        )
    return float(value)


def check_choice(value: str, allowed: tuple[str, ...], name: str) -> str:
    """``value`` if it is one of ``allowed``; else an error naming ``name``."""
    if value not in allowed:
        raise ParameterError(f"realtime: {name} = {value!r}: must be one of {', '.join(allowed)}")
    return value


def overrun_message(hold: float, period: float, max_late: float, stale_run: int) -> str:
    """Why ``OVERRUN`` tripped, with the numbers: the hold reached [s], the budget
    ``period + max_late`` [s], and what caused it (``stale_run`` periods without a new sample:
    the hardware's sample stream; none: the platform ran the loop late)."""
    ms = 1e3
    cause = (
        f"the hardware's sample stream: {stale_run} period(s) in a row without a new sample"
        if stale_run
        else "the platform: the loop ran late (the OS did not run it in time)"
    )
    return (
        f"the command was held {hold * ms:.3f} ms ({hold / period:.1f} periods), beyond the "
        f"budget of one period plus max_late = {period * ms:.3f} + {max_late * ms:.3f} ms; "
        f"caused by {cause}"
    )


def platform_figures(check: dict) -> str:
    """The platform pre-check's figures (``p50``, ``p99``, ``max`` latency and ``extra_hold``
    [s], as ``servogantry realtime`` records them) in one clause."""
    us = 1e6
    return (
        f"the platform pre-check measured wake-up latency p50 {check['p50'] * us:.0f} µs, p99 "
        f"{check['p99'] * us:.0f} µs, max {check['max'] * us:.0f} µs and a longest hold beyond "
        f"one period of {check['extra_hold'] * us:.0f} µs"
    )


class SampleSync:
    """The releases of a loop clocked by the hardware's samples (``sync="hardware"``).

    The period a sample belongs to comes from its sample time (the hardware's
    clock): ``k = floor((t_sample - t_0) / T + 1/4)``, with ``t_0`` the earliest
    ``t_sample - k T`` seen (a sample latched up to a quarter period early or
    three quarters late is its period's). A sample of a period already run
    (hardware that streams faster than the loop, or a frozen sensor) does not
    release one. The expected
    arrival of period ``k`` is the previous fresh release plus ``T`` per period
    since (so the loop follows the hardware's phase), and its deadline is the
    expected arrival plus ``T``.

    Parameters
    ----------
    hardware : HardwareInterface
        Its ``read_position``, ``await_packet`` and ``clock``.
    period : float
        ``T`` [s].
    start : float
        The expected arrival of period 0 [s] on the hardware's clock.
    """

    def __init__(self, hardware, period: float, start: float) -> None:
        self.read = hardware.read_position
        self.await_packet = hardware.await_packet
        self.clock = hardware.clock
        self.period = period
        self.used = hardware.read_position().seq
        self.anchor = start  # the last fresh release [s] ...
        self.anchor_tick = 0  # ... and its period
        self.first = math.nan  # sample time of period 0 [s]

    def wait(self, after_seq: int, deadline: float):
        """The newest sample once one newer than ``after_seq`` arrived, or at ``deadline``
        [s] on the hardware's clock (polling ``read_position``, blocking in
        ``await_packet`` between polls)."""
        while True:
            m = self.read()
            if m.seq > after_seq:
                return m
            now = self.clock()
            if now >= deadline:
                return m
            self.await_packet(deadline - now)

    def release(self, tick: int):
        """Wait for the sample of period ``tick`` or later: ``(measurement, its period,
        expected arrival [s], now [s], True)``; at the deadline without one, the newest
        measurement, ``tick`` and False (a stale period)."""
        T = self.period
        expected = self.anchor + (tick - self.anchor_tick) * T
        while True:
            m = self.wait(self.used, expected + T)
            if m.seq <= self.used:  # the deadline passed: stale (m may be a sample of an
                return m, tick, expected, self.clock(), False  # earlier period)
            self.used = m.seq
            ty = m.sample_time
            if self.first != self.first:
                self.first = ty - tick * T
            k = math.floor((ty - self.first) / T + 0.25) if math.isfinite(ty) else tick
            if k >= tick:
                if math.isfinite(ty):
                    self.first = min(self.first, ty - k * T)
                now = self.clock()
                expected += (k - tick) * T
                self.anchor, self.anchor_tick = now, k
                return m, k, expected, now, True
