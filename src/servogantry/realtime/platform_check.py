"""How well this machine holds a fixed rate: the wake-up latency of a bare periodic loop.

A real-time loop sleeps until each period's deadline (``clock_nanosleep``
with ``TIMER_ABSTIME`` on ``CLOCK_MONOTONIC``, as the C runner and the Python
loop do) and then works. How late it wakes is the platform's floor: no
controller runs better than its loop wakes. :func:`measure_wakeups` runs that
loop with no work at all, compiled (numba, outside the GIL) and calling libc
directly, and reports per wake-up

- the latency ``wake_i - deadline_i`` [s] (p50, p99, p99.9, max);
- the *late* periods: latency above one period, so that even a loop of zero
  cost misses its next deadline; their count and the longest run of them;
- the longest *hold*: the largest time between two consecutive wake-ups [s],
  which is how long a command written at each wake-up stays unchanged.

The schedule is absolute (deadline ``i`` is ``start + i / rate``): a late
wake-up is followed by immediate ones until the loop has caught up, as in a
loop that does not skip periods.

:func:`check_platform` measures once at normal priority and once at
``SCHED_FIFO`` (when the OS allows it), describes the kernel (``PREEMPT_RT``
or not, isolated CPUs, load) and, given a budget ``max_late`` [s] (the extra
hold beyond one period that the controller tolerates), says whether the
platform holds the rate and what would help where it does not.
``servogantry rt-check`` is its command line.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from servogantry.errors import ParameterError

__all__ = [
    "PlatformCheck",
    "PlatformCheckError",
    "WakeupStatistics",
    "check_platform",
    "measure_wakeups",
    "platform_description",
    "wakeup_statistics",
]

#: Highest rate the check accepts [Hz].
MAX_RATE = 1e6
#: Most periods one measurement records (8 bytes each).
MAX_PERIODS = 50_000_000
#: Fewest periods one measurement needs for its statistics.
MIN_PERIODS = 10
#: Linux's clock ids and flag (``<time.h>``).
_CLOCK_MONOTONIC = 1
_TIMER_ABSTIME = 1

REMEDIES = (
    "a PREEMPT_RT kernel (wake-up latency of tens of microseconds instead of milliseconds)",
    "CPUs reserved for the loop (isolcpus=, nohz_full= and rcu_nocbs= on the kernel command "
    "line, then --cpu to pin the loop there)",
    "SCHED_FIFO priority with memory locked (--priority, --lock-memory: needs CAP_SYS_NICE and "
    "CAP_IPC_LOCK)",
    "a lower rate, where the controller's design allows it",
)


class PlatformCheckError(ParameterError):
    """The wake-up check cannot run here (no ``clock_nanosleep``) or was asked for nonsense."""


def _libc_clock():
    """``(clock_gettime, clock_nanosleep)`` of libc as ctypes functions, or an error."""
    if not sys.platform.startswith("linux"):
        raise PlatformCheckError(
            f"rt-check measures clock_nanosleep wake-ups on Linux; this is {sys.platform}"
        )
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    gettime = libc.clock_gettime
    gettime.argtypes = [ctypes.c_int, ctypes.c_void_p]
    gettime.restype = ctypes.c_int
    sleep = libc.clock_nanosleep
    sleep.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    sleep.restype = ctypes.c_int
    return gettime, sleep


_KERNEL = None


def _kernel():
    """The compiled loop; built once per process (it holds libc's addresses, so it is not
    cached on disk)."""
    global _KERNEL
    if _KERNEL is None:
        import numba as nb

        gettime, sleep = _libc_clock()

        @nb.njit(nogil=True)
        def wakeup_loop(period_ns, spec, wake_ns):
            """Sleep to each absolute deadline, record the wake-up times [ns]; returns the
            start [ns]. ``spec`` is a two-entry int64 buffer used as ``struct timespec``."""
            gettime(_CLOCK_MONOTONIC, spec.ctypes)
            start = spec[0] * 1_000_000_000 + spec[1]
            deadline = start
            for i in range(wake_ns.shape[0]):
                deadline += period_ns
                spec[0] = deadline // 1_000_000_000
                spec[1] = deadline % 1_000_000_000
                sleep(_CLOCK_MONOTONIC, _TIMER_ABSTIME, spec.ctypes, 0)
                gettime(_CLOCK_MONOTONIC, spec.ctypes)
                wake_ns[i] = spec[0] * 1_000_000_000 + spec[1]
            return start

        _KERNEL = wakeup_loop
    return _KERNEL


@dataclass(frozen=True)
class WakeupStatistics:
    """One measurement of a bare periodic loop; times in seconds.

    Parameters
    ----------
    rate : float
        Requested rate [Hz].
    periods : int
        Wake-ups measured.
    latency_p50, latency_p99, latency_p999, latency_max : float
        Quantiles of ``wake_i - deadline_i`` [s].
    late_periods : int
        Wake-ups later than one period (a zero-cost loop misses its next deadline).
    longest_late_run : int
        Most late wake-ups in a row.
    longest_hold : float
        Largest time between two consecutive wake-ups [s].
    setup : list of str
        What was applied for this measurement (priority, affinity, locked memory).
    refused : list of str
        What the OS refused, with the reason.
    """

    rate: float
    periods: int
    latency_p50: float
    latency_p99: float
    latency_p999: float
    latency_max: float
    late_periods: int
    longest_late_run: int
    longest_hold: float
    setup: list[str] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)

    @property
    def period(self) -> float:
        """``1 / rate`` [s]."""
        return 1.0 / self.rate

    @property
    def extra_hold(self) -> float:
        """``longest_hold - period`` [s]: the longest time a command is held beyond its period."""
        return max(self.longest_hold - self.period, 0.0)

    def line(self) -> str:
        """One human line: the quantiles in µs, the late periods and the longest hold."""
        us = 1e6
        return (
            f"latency p50 {self.latency_p50 * us:.0f} µs, p99 {self.latency_p99 * us:.0f} µs, "
            f"max {self.latency_max * us:.0f} µs; {self.late_periods} of {self.periods} periods "
            f"late, at most {self.longest_late_run} in a row; longest hold "
            f"{self.longest_hold * us:.0f} µs"
        )


def _longest_run(mask: np.ndarray) -> int:
    """Most consecutive True entries of a boolean array."""
    if not mask.any():
        return 0
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int((stops - starts).max())


def wakeup_statistics(
    start: float, wake: np.ndarray, rate: float, setup=(), refused=()
) -> WakeupStatistics:
    """Statistics of wake-up times ``wake`` [s] of a loop started at ``start`` [s] at ``rate``.

    Deadline ``i`` (from 0) is ``start + (i + 1) / rate``; see the module docstring for
    what each figure means.
    """
    wake = np.asarray(wake, dtype=np.float64)
    n = wake.shape[0]
    if n < MIN_PERIODS:
        raise PlatformCheckError(f"{n} wake-ups: at least {MIN_PERIODS} are needed")
    period = 1.0 / rate
    latency = wake - (start + period * np.arange(1, n + 1))
    late = latency > period
    gaps = np.diff(np.concatenate(([start], wake)))
    p50, p99, p999 = np.quantile(latency, [0.5, 0.99, 0.999])
    return WakeupStatistics(
        rate=float(rate),
        periods=int(n),
        latency_p50=float(p50),
        latency_p99=float(p99),
        latency_p999=float(p999),
        latency_max=float(latency.max()),
        late_periods=int(late.sum()),
        longest_late_run=_longest_run(late),
        longest_hold=float(gaps.max()),
        setup=list(setup),
        refused=list(refused),
    )


def _check_request(rate: float, duration: float) -> int:
    if not (isinstance(rate, int | float) and math.isfinite(rate) and 0 < rate <= MAX_RATE):
        raise PlatformCheckError(f"rate = {rate!r}: must be a number in (0, {MAX_RATE:g}] Hz")
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        raise PlatformCheckError(f"duration = {duration!r}: must be a finite number > 0 s")
    periods = int(round(rate * duration))
    if not MIN_PERIODS <= periods <= MAX_PERIODS:
        raise PlatformCheckError(
            f"rate x duration = {rate:g} Hz x {duration:g} s = {periods} periods: must be "
            f"{MIN_PERIODS}-{MAX_PERIODS}"
        )
    return periods


def measure_wakeups(
    rate: float,
    duration: float,
    *,
    priority: int | None = None,
    cpus: set[int] | None = None,
    lock_memory: bool = False,
) -> WakeupStatistics:
    """Run a bare periodic loop for ``duration`` [s] at ``rate`` [Hz] and measure its wake-ups.

    Parameters
    ----------
    rate : float
        Loop rate [Hz]; in (0, 1e6].
    duration : float
        Measured time [s]; ``rate * duration`` in 10-5e7 periods.
    priority : int, optional
        ``SCHED_FIFO`` priority (1-99) for the measurement; restored afterwards.
        A refusal by the OS is recorded in ``refused`` and the loop runs without it.
    cpus : set of int, optional
        CPUs to pin the loop to, likewise.
    lock_memory : bool
        Lock the process's memory (``mlockall``) for the measurement, likewise.
    """
    from servogantry.realtime.scheduling import apply_realtime_setup

    periods = _check_request(rate, duration)
    period_ns = int(round(1e9 / rate))
    loop = _kernel()
    spec = np.zeros(2, dtype=np.int64)
    loop(period_ns, spec, np.zeros(1, dtype=np.int64))  # compiled before the clock starts
    wake_ns = np.zeros(periods, dtype=np.int64)
    wake_ns[:] = 0  # every page touched before the measurement
    setup = apply_realtime_setup(priority, cpus, lock_memory, strict=False)
    try:
        start_ns = loop(period_ns, spec, wake_ns)
    finally:
        setup.restore()
    # times relative to the start, in float64 seconds: exact to well under a nanosecond
    wake = (wake_ns - start_ns).astype(np.float64) * 1e-9
    return wakeup_statistics(0.0, wake, 1e9 / period_ns, setup.applied, setup.warnings)


def _read(path: str) -> str | None:
    try:
        return Path(path).read_text().strip()
    except OSError:
        return None


def platform_description() -> dict:
    """The kernel and CPUs as they bear on wake-up latency: release, ``PREEMPT_RT``, CPU count,
    isolated CPUs, load average."""
    uname = os.uname()
    realtime_flag = _read("/sys/kernel/realtime")
    preempt_rt = realtime_flag == "1" or "PREEMPT_RT" in uname.version
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    return {
        "kernel": f"{uname.sysname} {uname.release}",
        "kernel_version": uname.version,
        "preempt_rt": bool(preempt_rt),
        "cpus": os.cpu_count(),
        "isolated_cpus": _read("/sys/devices/system/cpu/isolated") or "",
        "load_average": load,
    }


@dataclass(frozen=True)
class PlatformCheck:
    """:func:`check_platform`'s result: the platform, each measurement, the verdict.

    ``measurements`` maps ``"normal"`` and, when asked for, ``"priority"`` to their
    :class:`WakeupStatistics` (the priority one is absent when the OS refused it).
    ``max_late`` [s] is the budget of extra hold checked (None: none given).
    """

    rate: float
    duration: float
    platform: dict
    measurements: dict[str, WakeupStatistics]
    max_late: float | None = None
    priority: int | None = None
    priority_refused: str = ""

    @property
    def best(self) -> WakeupStatistics:
        """The measurement a run would get: with priority when it was granted."""
        return self.measurements.get("priority", self.measurements["normal"])

    @property
    def holds(self) -> bool | None:
        """Whether the best measurement's extra hold stays within ``max_late``
        (None without a budget)."""
        if self.max_late is None:
            return None
        return self.best.extra_hold <= self.max_late

    def verdict(self) -> str:
        """One paragraph: what the platform does at this rate, against the budget, and the
        remedies where it falls short."""
        best = self.best
        granted = "priority" in self.measurements
        where = "at SCHED_FIFO priority" if granted else "at normal priority"
        text = f"At {self.rate:g} Hz {where}: {best.line()}."
        if self.max_late is None:
            return text
        us = 1e6
        if self.holds:
            return (
                text + f" The longest hold beyond one period, {best.extra_hold * us:.0f} µs, "
                f"is within the budget of {self.max_late * us:.0f} µs."
            )
        remedies = "; ".join(REMEDIES)
        return (
            text + f" The platform does not hold {self.rate:g} Hz: the longest hold beyond one "
            f"period, {best.extra_hold * us:.0f} µs, exceeds the budget of "
            f"{self.max_late * us:.0f} µs"
            + ("" if self.platform["preempt_rt"] else " (the kernel is not PREEMPT_RT)")
            + f". What helps: {remedies}."
        )

    def record(self) -> dict:
        """Plain mapping (seconds throughout) for ``--json``."""
        out = {
            "rate": self.rate,
            "duration": self.duration,
            "platform": self.platform,
            "priority_requested": self.priority,
            "priority_refused": self.priority_refused or None,
            "max_late": self.max_late,
            "holds": self.holds,
            "measurements": {
                name: {**asdict(stats), "extra_hold": stats.extra_hold}
                for name, stats in self.measurements.items()
            },
        }
        return out


def check_platform(
    rate: float,
    duration: float = 5.0,
    *,
    priority: int | None = 50,
    cpus: set[int] | None = None,
    lock_memory: bool = False,
    max_late: float | None = None,
) -> PlatformCheck:
    """Measure the wake-ups at ``rate`` [Hz] for ``duration`` [s] each, at normal priority and
    (``priority`` not None) at ``SCHED_FIFO`` ``priority``; check the budget ``max_late`` [s].

    Raises
    ------
    PlatformCheckError
        A rate, duration or budget out of range (before anything is measured), or no
        ``clock_nanosleep`` on this OS.
    """
    _check_request(rate, duration)
    if max_late is not None and not (math.isfinite(max_late) and max_late >= 0):
        raise PlatformCheckError(f"max_late = {max_late!r}: must be a finite number >= 0 s")
    measurements = {"normal": measure_wakeups(rate, duration, cpus=cpus, lock_memory=lock_memory)}
    refused = ""
    if priority is not None:
        stats = measure_wakeups(
            rate, duration, priority=priority, cpus=cpus, lock_memory=lock_memory
        )
        priority_refusals = [r for r in stats.refused if "priority" in r.lower()]
        if priority_refusals:
            refused = priority_refusals[0]
        else:
            measurements["priority"] = stats
    return PlatformCheck(
        rate=float(rate),
        duration=float(duration),
        platform=platform_description(),
        measurements=measurements,
        max_late=max_late,
        priority=priority,
        priority_refused=refused,
    )
