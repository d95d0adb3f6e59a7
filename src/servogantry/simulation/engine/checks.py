"""Checks of a run's timing, command limit and size (memory and time, :func:`check_work`)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

from servogantry.models.base import ParameterError


def check_timing(duration: float, Ts: float, position_limit: float) -> int:
    """Validate the run's timing; returns the number of samples ``N``."""
    for name, value in (("duration", duration), ("Ts", Ts), ("position_limit", position_limit)):
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if not (number and math.isfinite(value) and value > 0):
            raise ParameterError(f"simulate: {name} = {value!r}: must be a finite number > 0")
    ratio = duration / Ts
    if not ratio < 1e15:  # also inf: int(round(inf)) would raise OverflowError
        raise ParameterError(
            f"simulate: duration / Ts = {duration!r} / {Ts!r} = {ratio:.4g} samples, beyond "
            "the limit of 1e15 samples"
        )
    n = int(round(ratio))
    if n < 1:
        raise ParameterError(f"simulate: duration = {duration!r} is shorter than one period Ts")
    if abs(n * Ts - duration) > 1e-9 * duration:
        raise ParameterError(
            f"simulate: duration = {duration!r} must be a whole number of periods Ts = {Ts!r}"
        )
    return n


def check_command_limit(command_limit: float | None) -> float:
    """``command_limit`` [V] as the compiled loop's bound (``inf``: none)."""
    if command_limit is None:
        return math.inf
    number = isinstance(command_limit, int | float) and not isinstance(command_limit, bool)
    if not (number and command_limit > 0 and not math.isnan(command_limit)):
        raise ParameterError(f"simulate: command_limit = {command_limit!r}: must be a number > 0 V")
    return float(command_limit)


#: Default ceiling of the memory a run or loop may allocate up front for its
#: samples (logs, references, noise) [bytes]: 2 GiB.
MAX_MEMORY = 2 * 1024**3
#: Default ceiling of a run's time proxy, in plant slope evaluations (right-
#: hand-side evaluations, each weighted by ``1 + sines`` of the disturbance):
#: 1e10, minutes of compiled time. The default 10-s run needs about 2e6 (RK4 x 10: 1e7).
MAX_EVALUATIONS = 1e10
#: Default ceiling of the runs of one sweep.
MAX_RUNS = 100_000
#: Bytes per logged float64 value.
_BYTES = 8

_LIMITS: ContextVar[dict[str, float] | None] = ContextVar("servogantry_work_limits", default=None)


def work_limit(name: str) -> float:
    """The work limit in force: ``"memory"`` [bytes], ``"evaluations"`` or ``"runs"``
    (:data:`MAX_MEMORY`, :data:`MAX_EVALUATIONS`, :data:`MAX_RUNS`, unless raised
    with :func:`work_limits`)."""
    default = {"memory": MAX_MEMORY, "evaluations": MAX_EVALUATIONS, "runs": MAX_RUNS}[name]
    return (_LIMITS.get() or {}).get(name, default)


@contextmanager
def work_limits(
    *, memory: float | None = None, evaluations: float | None = None, runs: int | None = None
) -> Iterator[None]:
    """Raise (or lower) the work limits of :func:`check_work` inside a ``with`` block.

    Parameters
    ----------
    memory : float, optional
        Bytes a run may allocate for its samples (default :data:`MAX_MEMORY`, 2 GiB).
    evaluations : float, optional
        Weighted slope evaluations of one run (default :data:`MAX_EVALUATIONS`, 1e10).
    runs : int, optional
        Runs of one sweep (default :data:`MAX_RUNS`, 100 000).

    Examples
    --------
    >>> from servogantry.simulation.engine import work_limits
    >>> with work_limits(memory=8 * 1024**3):
    ...     pass  # simulate(..., duration=3000.0) may allocate up to 8 GiB here
    """
    given = {"memory": memory, "evaluations": evaluations, "runs": runs}
    new = dict(_LIMITS.get() or {})
    for name, value in given.items():
        if value is None:
            continue
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if not (number and math.isfinite(value) and value > 0):
            raise ParameterError(f"work_limits: {name} = {value!r}: must be a finite number > 0")
        new[name] = float(value)
    token = _LIMITS.set(new)
    try:
        yield
    finally:
        _LIMITS.reset(token)


def _size(nbytes: float) -> str:
    for unit, scale in (("GiB", 1024**3), ("MiB", 1024**2), ("KiB", 1024)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes:.0f} B"


def check_work(
    what: str,
    *,
    samples: float,
    values: float,
    substeps: float = 0,
    evaluations_per_substep: float = 4,
    sines: int = 0,
    hint: str = "",
    error: type[Exception] = ParameterError,
) -> None:
    """Refuse work beyond the limits, before anything is allocated or run.

    Raises :class:`ParameterError` naming the figure and the limit when

    - the memory ``8 bytes x values x samples`` exceeds :func:`work_limit`
      ``("memory")`` (default :data:`MAX_MEMORY`, 2 GiB), or
    - the time proxy ``samples x substeps x evaluations_per_substep x
      (1 + sines)`` exceeds ``work_limit("evaluations")`` (default
      :data:`MAX_EVALUATIONS`, 1e10 weighted slope evaluations).

    Parameters
    ----------
    what : str
        What is asked for, first words of the message (``"simulate"``).
    samples : float
        Samples of the run (or loop, or record).
    values : float
        float64 values held per sample (all arrays of that length together).
    substeps : float
        Plant sub-steps per sample (0: no plant integration, no time check).
    evaluations_per_substep : float
        Right-hand-side evaluations per sub-step (RK4: 4).
    sines : int
        Sine terms of the disturbance (each evaluation computes them all).
    hint : str
        What the user may change, appended to the message.
    error : exception class
        Raised instead of :class:`ParameterError` (e.g. ``DataError`` for data).
    """
    more = f"; {hint}" if hint else ""
    memory = float(_BYTES * values * samples)
    limit = work_limit("memory")
    if memory > limit:
        raise error(
            f"{what}: {samples:.4g} samples x {values:g} values need {_size(memory)} of memory, "
            f"beyond the limit of {_size(limit)} (raise it with --max-memory or "
            f"servogantry.simulation.work_limits(memory=...)){more}"
        )
    evaluations = float(samples) * substeps * evaluations_per_substep * (1 + sines)
    limit = work_limit("evaluations")
    if evaluations > limit:
        raise error(
            f"{what}: {samples:.4g} samples x {substeps:.4g} sub-steps x "
            f"{evaluations_per_substep:g} evaluations x (1 + {sines} sines) = "
            f"{evaluations:.3g} slope evaluations, beyond the limit of {limit:.3g} "
            f"(minutes of computing; raise it with --max-evaluations or "
            f"servogantry.simulation.work_limits(evaluations=...)){more}"
        )
