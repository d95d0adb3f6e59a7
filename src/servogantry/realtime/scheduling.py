"""Operating-system help for the real-time loop: priority, CPU affinity, locked memory.

Three independent requests, each applied to the calling thread (and so to
the threads it starts afterwards: the loop's log writer):

- :func:`set_priority`: the real-time policy ``SCHED_FIFO`` at a priority
  of 1-99 (``os.sched_setscheduler``): the thread runs before every normal
  process as soon as it is runnable;
- :func:`set_affinity`: pin to a set of CPUs (``os.sched_setaffinity``);
- :func:`lock_memory`: ``mlockall(MCL_CURRENT | MCL_FUTURE)`` through libc:
  no page of the process is swapped out or faulted in from disk mid-run.

The OS may refuse each one (``EPERM``: no ``CAP_SYS_NICE`` /
``CAP_IPC_LOCK``, e.g. an unprivileged user or a container without them;
``ENOMEM``: ``RLIMIT_MEMLOCK`` too small). Each function then raises
:class:`RealtimeSetupError` whose message says what was refused, why and
what to do; :func:`apply_realtime_setup` either fails with it
(``strict=True``) or turns it into a warning and carries on.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import os
import sys
from dataclasses import dataclass, field

from servogantry.models.base import ParameterError

#: ``mlockall`` flags (Linux).
MCL_CURRENT = 1
MCL_FUTURE = 2


class RealtimeSetupError(ParameterError):
    """The OS refused a real-time request (priority, affinity, locked memory)."""


def _why(err: OSError, capability: str) -> str:
    code = errno.errorcode.get(err.errno, str(err.errno))
    if err.errno == errno.EPERM:
        return (f"{code}: not permitted (needs root or {capability}; a container must be "
                f"started with --cap-add {capability.removeprefix('CAP_')})")  # fmt: skip
    return f"{code}: {err.strerror}"


def priority_range() -> tuple[int, int]:
    """``(min, max)`` priority of ``SCHED_FIFO`` on this OS (1, 99 on Linux)."""
    if not hasattr(os, "SCHED_FIFO"):
        return (1, 99)
    return (os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO))


def set_priority(priority: int, option: str = "--priority") -> tuple[int, int]:
    """Switch the calling thread to ``SCHED_FIFO`` at ``priority``.

    Parameters
    ----------
    priority : int
        Real-time priority, in :func:`priority_range` (1-99 on Linux).
    option : str
        Name of the option, for messages.

    Returns
    -------
    (int, int)
        The previous policy and priority (for :func:`restore_priority`).

    Raises
    ------
    ParameterError
        Priority out of range.
    RealtimeSetupError
        The OS has no ``SCHED_FIFO`` or refuses it.
    """
    if not hasattr(os, "sched_setscheduler"):
        raise RealtimeSetupError(f"{option}: this OS ({sys.platform}) has no SCHED_FIFO")
    lo, hi = priority_range()
    if isinstance(priority, bool) or not isinstance(priority, int) or not lo <= priority <= hi:
        raise ParameterError(f"{option} = {priority!r}: must be an integer in {lo}-{hi}")
    old = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as err:
        raise RealtimeSetupError(
            f"{option} {priority}: the OS refused real-time priority SCHED_FIFO "
            f"({_why(err, 'CAP_SYS_NICE')}; or raise RLIMIT_RTPRIO, `ulimit -r`)"
        ) from None
    return old


def restore_priority(old: tuple[int, int]) -> None:
    """Back to the policy and priority :func:`set_priority` returned.

    Parameters
    ----------
    old : (int, int)
        Policy and priority.
    """
    with contextlib.suppress(OSError):
        os.sched_setscheduler(0, old[0], os.sched_param(old[1]))


def parse_cpus(text: str, option: str = "--cpu") -> set[int]:
    """CPU numbers from ``"1"``, ``"0,2"`` or ``"0-3"`` (the CPUs this process may use).

    Parameters
    ----------
    text : str
        Comma-separated CPU numbers or ranges.
    option : str
        Name of the option, for messages.

    Raises
    ------
    ParameterError
        Not a CPU list, or a CPU this process may not run on.
    """
    allowed = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    shown = ",".join(map(str, allowed)) or "none"
    cpus: set[int] = set()
    try:
        for part in text.split(","):
            lo, _, hi = part.strip().partition("-")
            first, last = int(lo), int(hi) if hi else int(lo)
            if first < 0 or last < first:
                raise ValueError
            if last > max(allowed, default=-1):  # checked before the range is built
                raise ParameterError(f"{option} {text!r}: CPU {last} is not available: this "
                                     f"process may use CPUs {shown}")  # fmt: skip
            cpus.update(range(first, last + 1))
    except ParameterError:
        raise
    except ValueError:
        raise ParameterError(
            f"{option} {text!r}: give CPU numbers or ranges, e.g. 1 or 0,1 or 0-1 "
            f"(this process may use CPUs {shown})"
        ) from None
    bad = sorted(cpus - set(allowed))
    if bad:
        raise ParameterError(f"{option} {text!r}: CPU {bad[0]} is not available: this process "
                             f"may use CPUs {shown}")  # fmt: skip
    return cpus


def set_affinity(cpus: set[int], option: str = "--cpu") -> set[int]:
    """Pin the calling thread to ``cpus``; returns the previous set.

    Parameters
    ----------
    cpus : set of int
        CPU numbers (see :func:`parse_cpus`).
    option : str
        Name of the option, for messages.

    Raises
    ------
    RealtimeSetupError
        The OS has no affinity call or refuses it.
    """
    if not hasattr(os, "sched_setaffinity"):
        raise RealtimeSetupError(f"{option}: this OS ({sys.platform}) cannot pin a thread")
    old = os.sched_getaffinity(0)
    try:
        os.sched_setaffinity(0, cpus)
    except OSError as err:
        shown = ",".join(map(str, sorted(cpus)))
        raise RealtimeSetupError(
            f"{option} {shown}: the OS refused the CPU affinity ({_why(err, 'CAP_SYS_NICE')})"
        ) from None
    return old


def _libc():
    name = ctypes.util.find_library("c")
    return ctypes.CDLL(name, use_errno=True) if name else ctypes.CDLL(None, use_errno=True)


def lock_memory(option: str = "--lock-memory") -> None:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)``: keep every page of the process in RAM.

    Parameters
    ----------
    option : str
        Name of the option, for messages.

    Raises
    ------
    RealtimeSetupError
        No ``mlockall`` (not Linux) or the OS refuses it.
    """
    if not sys.platform.startswith("linux"):
        raise RealtimeSetupError(f"{option}: mlockall is only used on Linux (not {sys.platform})")
    libc = _libc()
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        code = ctypes.get_errno()
        err = OSError(code, os.strerror(code))
        hint = ("; raise RLIMIT_MEMLOCK (`ulimit -l`)" if code in (errno.ENOMEM, errno.EPERM)
                else "")  # fmt: skip
        raise RealtimeSetupError(
            f"{option}: the OS refused to lock the memory ({_why(err, 'CAP_IPC_LOCK')}{hint})"
        )


def unlock_memory() -> None:
    """``munlockall()`` (Linux; no-op elsewhere)."""
    if sys.platform.startswith("linux"):
        _libc().munlockall()


@dataclass
class RealtimeSetup:
    """What :func:`apply_realtime_setup` did: applied requests, warnings, how to undo them."""

    applied: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    _old_priority: tuple[int, int] | None = None
    _old_cpus: set[int] | None = None
    _locked: bool = False

    def restore(self) -> None:
        """Undo what was applied (priority, affinity, locked memory)."""
        if self._old_priority is not None:
            restore_priority(self._old_priority)
            self._old_priority = None
        if self._old_cpus is not None:
            with contextlib.suppress(OSError):
                os.sched_setaffinity(0, self._old_cpus)
            self._old_cpus = None
        if self._locked:
            unlock_memory()
            self._locked = False


def apply_realtime_setup(
    priority: int | None = None,
    cpus: set[int] | None = None,
    lock: bool = False,
    strict: bool = True,
) -> RealtimeSetup:
    """Apply the requested priority, affinity and memory lock to the calling thread.

    Parameters
    ----------
    priority : int, optional
        ``SCHED_FIFO`` priority (1-99).
    cpus : set of int, optional
        CPUs to pin to.
    lock : bool
        Lock the process's memory.
    strict : bool
        True: a refusal raises (what was applied before is undone); False: it
        is recorded in ``warnings`` and the rest is still applied.

    Raises
    ------
    RealtimeSetupError
        A refusal with ``strict``.
    """
    setup = RealtimeSetup()
    steps = []
    if cpus:
        steps.append(("cpu", lambda: set_affinity(cpus)))
    if lock:
        steps.append(("lock", lock_memory))
    if priority is not None:
        steps.append(("priority", lambda: set_priority(priority)))
    for name, step in steps:
        try:
            old = step()
        except RealtimeSetupError as err:
            if strict:
                setup.restore()
                raise
            setup.warnings.append(str(err))
            continue
        if name == "cpu":
            setup._old_cpus = old
            setup.applied.append(f"pinned to CPU {','.join(map(str, sorted(cpus)))}")
        elif name == "lock":
            setup._locked = True
            setup.applied.append("memory locked (mlockall MCL_CURRENT|MCL_FUTURE)")
        else:
            setup._old_priority = old
            setup.applied.append(f"SCHED_FIFO priority {priority}")
    return setup
