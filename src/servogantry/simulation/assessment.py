"""Whether a run that finished did its job: ``OK``, ``SATURATED`` or ``UNSTABLE``.

A simulation that ran to the end can still have failed: a loop that sits at the
command clip, or whose error is of the size of the motion, tracks nothing, and its
small-looking numbers mean nothing. Every comparison (``run``, ``sweep``,
``frontier``, ``tune``) judges each run with :func:`assess` over the steady window
``t >= steady_after``:

- ``UNSTABLE``: the largest steady error exceeds :data:`ERROR_MULTIPLE` times the
  reference's amplitude (half its range; :data:`REGULATION_AMPLITUDE` for a constant
  reference), or the RMS error of the window's last third exceeds
  :data:`GROWTH_RATIO` times that of its first third while being above
  :data:`GROWTH_FLOOR` times the amplitude (an error that grows);
- ``SATURATED``: the command sits at the clip ``|u| >= u_max`` in more than
  :data:`SATURATION_SHARE` of the steady samples;
- ``OK`` otherwise. A run the simulator stopped keeps the simulator's status
  (``NON_FINITE_STATE``, ``POSITION_LIMIT``, ...).

Both tests may hold; the status is the worse (``UNSTABLE``) and the reasons name both,
with the numbers. A run that is not ``OK`` is never a comparison's winner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from servogantry.simulation.metrics import clip_level, steady_start_index, steady_thirds

#: Share of the steady window at the command clip above which a run is ``SATURATED``.
SATURATION_SHARE = 0.05
#: Largest steady |e| above this multiple of the reference's amplitude: ``UNSTABLE``.
ERROR_MULTIPLE = 0.5
#: RMS e of the steady window's last third over its first third above this: growing.
GROWTH_RATIO = 2.0
#: A growing error counts only above this multiple of the amplitude (RMS, last third).
GROWTH_FLOOR = 0.01
#: Amplitude that stands for a constant reference (a regulation task) [m].
REGULATION_AMPLITUDE = 1e-3
#: Statuses of a finished run, best first (the simulator's failures come after).
ASSESSED = ("OK", "SATURATED", "UNSTABLE")
#: Exit code of a command whose runs include one not ``OK`` (documented in docs/protocols.md).
EXIT_NOT_OK = 3


@dataclass(frozen=True)
class SteadyStats:
    """What :func:`assess` needs of a run's steady window (from a log or accumulated).

    Attributes
    ----------
    samples : int
        Steady samples that ran.
    clipped : int
        Steady samples with the command at the clip.
    max_error : float
        Largest steady |e| [m].
    rms_first, rms_last : float
        RMS e of the steady window's first and last thirds [m] (NaN: too short).
    amplitude : float
        The reference's amplitude, half its range over the run [m].
    """

    samples: int
    clipped: int
    max_error: float
    rms_first: float
    rms_last: float
    amplitude: float


@dataclass(frozen=True)
class Assessment:
    """Verdict on one run: ``status`` (``OK``, ``SATURATED``, ``UNSTABLE`` or the
    simulator's failure), the ``reasons`` with their numbers, and the measured
    ``clip_share`` [-], ``error_ratio`` (largest steady |e| over the amplitude) [-] and
    ``growth`` (RMS e last third over first third) [-]."""

    status: str
    reasons: tuple[str, ...]
    clip_share: float
    error_ratio: float
    growth: float

    @property
    def ok(self) -> bool:
        """Whether the status is ``OK``."""
        return self.status == "OK"

    @property
    def message(self) -> str:
        """The reasons in one line ("finished" for an ``OK`` run)."""
        return "; ".join(self.reasons) if self.reasons else "finished"

    def to_dict(self) -> dict:
        """The numbers for ``metrics.json`` (``null`` where not measured)."""
        clean = {k: (None if not math.isfinite(v) else v) for k, v in
                 (("clip_share", self.clip_share), ("error_ratio", self.error_ratio),
                  ("growth", self.growth))}  # fmt: skip
        return {**clean, "thresholds": thresholds()}


def thresholds() -> dict[str, float]:
    """The thresholds in force (recorded beside every assessment)."""
    return {"saturation_share": SATURATION_SHARE, "error_multiple": ERROR_MULTIPLE,
            "growth_ratio": GROWTH_RATIO, "growth_floor": GROWTH_FLOOR}  # fmt: skip


def reference_amplitude(reference: np.ndarray) -> float:
    """Half the range of the reference position [m]; :data:`REGULATION_AMPLITUDE` for a
    constant (or empty) reference."""
    if reference.size == 0:
        return REGULATION_AMPLITUDE
    half = 0.5 * float(np.nanmax(reference) - np.nanmin(reference))
    return half if half > 0.0 and math.isfinite(half) else REGULATION_AMPLITUDE


def steady_stats(error, command, u_max: float, steady_start: int, amplitude: float) -> SteadyStats:
    """:class:`SteadyStats` of a logged run: ``error`` [m] and applied ``command`` [V] at
    the samples, the clip ``u_max`` [V], the first steady sample, the amplitude [m]."""
    e = np.asarray(error, dtype=float)[steady_start:]
    u = np.asarray(command, dtype=float)[steady_start:]
    n = e.size
    if n == 0:
        return SteadyStats(0, 0, math.nan, math.nan, math.nan, amplitude)
    first_end, last_start = (
        k - steady_start for k in steady_thirds(steady_start, steady_start + n)
    )

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x * x))) if x.size else math.nan

    return SteadyStats(
        samples=n,
        clipped=int(np.count_nonzero(np.abs(u) >= clip_level(u_max))),
        max_error=float(np.max(np.abs(e))),
        rms_first=rms(e[:first_end]),
        rms_last=rms(e[last_start:]),
        amplitude=amplitude,
    )


def accumulated_stats(acc: np.ndarray, amplitude: float) -> SteadyStats:
    """:class:`SteadyStats` from an accumulator of :func:`~.metrics.new_accumulator` (the
    batch loop's, without a log)."""

    def rms(total: float, count: float) -> float:
        return math.sqrt(total / count) if count > 0 else math.nan

    n = int(acc[4])
    return SteadyStats(n, int(acc[11]), float(acc[7]) if n else math.nan,
                       rms(acc[12], acc[13]), rms(acc[14], acc[15]), amplitude)  # fmt: skip


def _um(x: float) -> str:
    return f"{x * 1e6:.4g} µm"


def assess(stats: SteadyStats, simulator_status: str = "OK") -> Assessment:
    """The verdict on a run from its :class:`SteadyStats`; a run the simulator stopped
    (``simulator_status`` not ``OK``) keeps that status, with the numbers of what ran."""
    n = stats.samples
    share = stats.clipped / n if n else math.nan
    ratio = stats.max_error / stats.amplitude if n else math.nan
    # a stopped run's steady window did not complete: its thirds are not measured
    growth = (stats.rms_last / stats.rms_first
              if n and stats.rms_first > 0 and simulator_status == "OK" else math.nan)  # fmt: skip
    unstable, saturated = [], []
    if n and ratio > ERROR_MULTIPLE:
        unstable.append(
            f"steady max|e| {_um(stats.max_error)} is {ratio:.3g} x the reference's amplitude "
            f"{_um(stats.amplitude)} (limit {ERROR_MULTIPLE:g} x)"
        )
    if (n and math.isfinite(growth) and growth > GROWTH_RATIO
            and stats.rms_last > GROWTH_FLOOR * stats.amplitude):  # fmt: skip
        unstable.append(
            f"the error grows: RMS e {_um(stats.rms_first)} in the steady window's first "
            f"third, {_um(stats.rms_last)} in its last ({growth:.3g} x, limit {GROWTH_RATIO:g} x)"
        )
    if n and share > SATURATION_SHARE:
        saturated.append(
            f"command at the clip in {100 * share:.3g} % of the steady window "
            f"(limit {100 * SATURATION_SHARE:g} %)"
        )
    if simulator_status != "OK":
        status = simulator_status
    else:
        status = "UNSTABLE" if unstable else "SATURATED" if saturated else "OK"
    return Assessment(status, tuple(unstable + saturated), share, ratio, growth)


def assess_result(result, steady_after: float) -> Assessment:
    """:func:`assess` of a logged run.

    Parameters
    ----------
    result : SimulationResult
        The run (its error, command, reference and the axis's ``u_max``).
    steady_after : float
        Start of the steady window [s].

    Returns
    -------
    Assessment
    """
    stats = steady_stats(
        result["error"],
        result["command"],
        float(result.params["axis"]["u_max"]),
        steady_start_index(result.time, steady_after),
        reference_amplitude(result["reference"]),
    )
    return assess(stats, result.status.name)
