"""What a loop run did: its status, timing and tracking figures."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from servogantry.realtime.supervisor import SupervisorStatus


class LoopStatus(enum.Enum):
    """How a loop run ended."""

    FINISHED = "finished"
    TRIPPED = "tripped"
    INTERRUPTED = "interrupted"


@dataclass
class LoopResult:
    """What one loop run did.

    Attributes
    ----------
    status : LoopStatus
        ``FINISHED``, ``TRIPPED`` or ``INTERRUPTED``.
    supervisor : SupervisorStatus
        Trip reason and time.
    rate : float
        Requested rate [Hz].
    samples : int
        Samples run (rows logged plus ``log_dropped``).
    ticks : int
        Releases elapsed (samples plus skipped releases).
    rate_achieved : float
        Samples per second between the first and the last wake-up [Hz].
    jitter_p50, jitter_p99, jitter_max : float
        Wake-up lateness ``t_wake - r_k`` [s]: median, 99th percentile, maximum.
    compute_p50, compute_p99, compute_max : float
        Wake-up to command sent [s].
    deadline_misses : int
        Samples whose command left after the next release.
    skipped_ticks : int
        Releases skipped because the loop was more than a period late.
    longest_miss_streak : int
        Most consecutive missed releases (late samples and skipped releases).
    max_consecutive_misses : int
        The overrun limit: consecutive missed releases that trip ``OVERRUN``
        (0: never).
    log_dropped : int
        Rows lost to a full ring (0 unless the writer starved).
    rms_error, max_error : float
        Tracking error ``position - reference`` [m] over the samples before a trip.

    A figure that cannot be computed (no sample before a trip, a single
    sample) is NaN here and None (JSON ``null``) in :meth:`summary`.
    hardware : dict
        The hardware's counters (``HardwareInterface.stats``).
    log : pandas.DataFrame or None
        The rows (``LOG_COLUMNS``) when logged to memory.
    log_path : Path or None
        The log file.
    truth : pandas.DataFrame or None
        True stage state of a simulated run (``SimulatedHardware.truth``).
    """

    status: LoopStatus
    supervisor: SupervisorStatus
    rate: float
    samples: int
    ticks: int
    rate_achieved: float
    jitter_p50: float
    jitter_p99: float
    jitter_max: float
    compute_p50: float
    compute_p99: float
    compute_max: float
    deadline_misses: int
    skipped_ticks: int
    log_dropped: int
    rms_error: float
    max_error: float
    hardware: dict = field(default_factory=dict)
    longest_miss_streak: int = 0
    max_consecutive_misses: int = 0
    log: pd.DataFrame | None = None
    log_path: Path | None = None
    truth: pd.DataFrame | None = None

    def summary(self) -> dict:
        """The figures as a JSON-ready dict (times in seconds, SI).

        Never NaN nor infinite: a figure that cannot be computed is None.
        """
        sup = self.supervisor
        return _finite(
            {
                "status": self.status.value,
                "tripped": sup.tripped,
                "trip_reason": sup.reason.name if sup.tripped else None,
                "trip_time": sup.time if sup.tripped else None,
                "trip_message": sup.message,
                "rate": self.rate,
                "samples": self.samples,
                "ticks": self.ticks,
                "rate_achieved": self.rate_achieved,
                "jitter_p50": self.jitter_p50,
                "jitter_p99": self.jitter_p99,
                "jitter_max": self.jitter_max,
                "compute_p50": self.compute_p50,
                "compute_p99": self.compute_p99,
                "compute_max": self.compute_max,
                "deadline_misses": self.deadline_misses,
                "skipped_ticks": self.skipped_ticks,
                "longest_miss_streak": self.longest_miss_streak,
                "max_consecutive_misses": self.max_consecutive_misses,
                "log_dropped": self.log_dropped,
                "rms_error": self.rms_error,
                "max_error": self.max_error,
                "log_path": str(self.log_path) if self.log_path else None,
                "hardware": self.hardware,
            }
        )


def _finite(value):
    """``value`` with every NaN or infinite float (in dicts and lists too) replaced by None."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
