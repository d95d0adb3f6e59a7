"""What a loop run did: its status, timing and tracking figures."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.realtime.loop.log import MemorySink
from servogantry.realtime.loop.logfile import FileSink
from servogantry.realtime.supervisor import SupervisorStatus, TripReason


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
    stale_samples : int
        Periods without a fresh sample (the controller not stepped, the last
        command held); ``stale_share`` in :meth:`summary` is their share of ``samples``.
    longest_hold : float
        Longest time the command of a fresh sample was held, measured at the
        releases [s].
    max_late : float
        The hold budget [s]: ``OVERRUN`` when a hold exceeds ``1 / rate + max_late``.
    sync, stale_policy : str
        What released the periods (``"hardware"``, ``"clock"``) and the stale policy.
    overrun_message : str or None
        Why ``OVERRUN`` tripped, with the numbers (the summary's ``trip_message``).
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
    stale_samples: int = 0
    longest_hold: float = math.nan
    max_late: float = math.inf
    sync: str = "clock"
    stale_policy: str = "hold"
    overrun_message: str | None = None
    log: pd.DataFrame | None = None
    log_path: Path | None = None
    truth: pd.DataFrame | None = None

    def trip_message(self) -> str:
        """The supervisor's message; for ``OVERRUN`` the loop's, with its numbers."""
        sup = self.supervisor
        if self.overrun_message:
            return f"OVERRUN at t = {sup.time:.6f} s: {self.overrun_message}"
        return sup.message

    def summary(self) -> dict:
        """The figures as a JSON-ready dict (times in seconds, SI).

        Never NaN nor infinite: a figure that cannot be computed is None.
        """
        sup = self.supervisor
        return json_ready(
            {
                "status": self.status.value,
                "tripped": sup.tripped,
                "trip_reason": sup.reason.name if sup.tripped else None,
                "trip_time": sup.time if sup.tripped else None,
                "trip_message": self.trip_message(),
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
                "stale_samples": self.stale_samples,
                "stale_share": self.stale_samples / self.samples if self.samples else math.nan,
                "longest_hold": self.longest_hold,
                "max_late": self.max_late,
                "sync": self.sync,
                "stale_policy": self.stale_policy,
                "log_dropped": self.log_dropped,
                "rms_error": self.rms_error,
                "max_error": self.max_error,
                "log_path": str(self.log_path) if self.log_path else None,
                "hardware": self.hardware,
            }
        )


def json_ready(value):
    """``value`` with every NaN or infinite float (in dicts and lists too) replaced by None."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def percentiles(x: np.ndarray) -> tuple[float, float, float]:
    """Median, 99th percentile and maximum of ``x`` (NaN for none)."""
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    p50, p99 = np.percentile(x, [50.0, 99.0])
    return float(p50), float(p99), float(np.max(x))


def build_result(loop, st: dict) -> LoopResult:
    """The :class:`LoopResult` of a finished run of ``loop`` (a ``RealtimeLoop``) from the
    figures ``st`` its run collected."""
    status_sup = loop.supervisor.status()
    if status_sup.tripped:
        stop = status_sup.reason == TripReason.STOP_REQUESTED
        status = LoopStatus.INTERRUPTED if stop else LoopStatus.TRIPPED
    else:
        status = LoopStatus.INTERRUPTED if loop._abort else LoopStatus.FINISHED
    jitter = st["jitter"]
    j50, j99, jmax = percentiles(jitter[np.isfinite(jitter)])
    c50, c99, cmax = percentiles(st["compute"])
    sink = loop.sink
    return LoopResult(
        status=status, supervisor=status_sup, rate=loop.rate, samples=st["samples"],
        ticks=st["ticks"], rate_achieved=float(st["rate_achieved"]), jitter_p50=j50,
        jitter_p99=j99, jitter_max=jmax, compute_p50=c50, compute_p99=c99, compute_max=cmax,
        deadline_misses=st["misses"], skipped_ticks=st["skipped"], stale_samples=st["stale"],
        longest_hold=float(st["longest_hold"]), max_late=loop.max_late, sync=loop.sync,
        stale_policy=loop.stale,
        overrun_message=loop.overrun if status_sup.reason == TripReason.OVERRUN else None,
        log_dropped=loop.ring.dropped, rms_error=st["rms"], max_error=st["e_max"],
        hardware=loop.hardware.stats(),
        log=sink.frame() if isinstance(sink, MemorySink) else None,
        log_path=sink.path if isinstance(sink, FileSink) else None,
    )  # fmt: skip
